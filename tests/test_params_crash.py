"""A writer killed mid-write or still writing, in another process: the store stays whole.

The child pauses inside `save` after its temporary file is written and synced, just before
`os.replace`, by replacing `os.replace` in the child only: the store itself has no test hook.
"""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from params_helpers import assert_same_calibration, make_calibration

from rclang.params import ParameterStore, StoreLocked

ROBOT = "sim-hayati1988"
ROOT = Path(__file__).resolve().parent.parent

CHILD = """
import os, sys, time
sys.path[:0] = [sys.argv[2], sys.argv[3]]
from params_helpers import make_calibration
from rclang.params import ParameterStore

def paused_replace(src, dst):
    print(os.path.basename(src), flush=True)
    time.sleep(120)

os.replace = paused_replace
ParameterStore(sys.argv[1]).save(make_calibration(7))
"""


@pytest.fixture
def paused_writer(tmp_path):
    """A store with version 1, and a child process paused in the middle of saving version 2."""
    store = ParameterStore(tmp_path)
    store.save(make_calibration(0))
    before = store.raw(ROBOT)
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(tmp_path), str(ROOT), str(ROOT / "tests")],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        temporary = child.stdout.readline().strip()
        assert temporary, "the writer did not reach os.replace"
        yield store, before, child, tmp_path / temporary
    finally:
        if child.poll() is None:
            child.kill()
        child.wait(timeout=30)
        child.stdout.close()


def test_a_second_writer_is_refused_naming_the_first(paused_writer):
    store, before, child, _ = paused_writer
    with pytest.raises(StoreLocked) as caught:
        store.save(make_calibration(1))
    assert caught.value.holder.startswith(f"pid {child.pid} on ")
    assert f"pid {child.pid}" in str(caught.value)
    with pytest.raises(StoreLocked):
        store.use(ROBOT, 1)
    assert store.raw(ROBOT) == before
    assert store.current(ROBOT).version == 1


def test_a_writer_killed_mid_write_leaves_the_old_store_and_no_lock(paused_writer):
    store, before, child, temporary = paused_writer
    assert temporary.stat().st_size > len(before)
    os.kill(child.pid, signal.SIGKILL)
    assert child.wait(timeout=30) == -signal.SIGKILL
    assert store.raw(ROBOT) == before
    version_1 = store.current(ROBOT)
    assert store.save(make_calibration(1)) == 2
    assert not temporary.exists()
    history = store.history(ROBOT)
    assert [c.version for c in history] == [1, 2]
    assert_same_calibration(history[0], version_1)
