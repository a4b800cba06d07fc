"""Ctrl-C while the arm moves: the host stays in step with its controller, and the REPL turns
every Ctrl-C into the session's cancel path."""

import asyncio
import contextlib
import io
import json
import threading

import numpy as np
import pytest

import rclang
from rclang.cli.main import main
from rclang.kinematics.puma import PUMA560_HOME_RAD
from rclang.lang.errors import RclError
from rclang.repl.jobs import Foreground
from rclang.sim import SimulatedCell

LONG_MOVE = "movej (250, -80, 20, 60, -30, 90)"


class InterruptedCell(SimulatedCell):
    """A simulated cell whose `execute` is interrupted (as by Ctrl-C) right after it has run its
    `at`-th chunk, before the host hears what ran; it counts the stops it is asked for."""

    def __init__(self, at: int) -> None:
        super().__init__()
        self.at, self.calls, self.stops = at, 0, 0

    def execute(self, trajectory, guard=None, *, until_t=None):
        ran = super().execute(trajectory, guard, until_t=until_t)
        self.calls += 1
        if self.calls == self.at:
            raise KeyboardInterrupt
        return ran

    def stop(self) -> None:
        self.stops += 1
        super().stop()


def test_an_interrupt_inside_the_controller_stops_the_arm_and_keeps_the_host_in_step():
    cell = InterruptedCell(at=3)
    session = rclang.Session(controller=cell, cancel=threading.Event())  # run in chunks
    session.execute(f"r = {LONG_MOVE}\nmovej HOME")
    with pytest.raises(KeyboardInterrupt):
        session.wait()
    assert cell.stops == 1 and session.state().queued == 0
    stopped_at = cell.joints()
    assert not np.allclose(stopped_at, PUMA560_HOME_RAD)
    with pytest.raises(RclError, match="was stopped part-way: the program was interrupted"):
        session.execute("print r.reason")
    # The next motion starts where the arm really is, on the controller's clock.
    session.execute("movej HOME", wait=True)
    assert np.allclose(cell.joints(), PUMA560_HOME_RAD)
    log = cell.sample_log()
    assert np.all(np.diff(log.t_s) > 0), "no sample was run twice"
    steps = np.max(np.abs(np.diff(log.q, axis=0)), axis=1)
    assert np.max(steps) < 0.01, "the arm never jumped between samples"


def test_an_interrupt_between_chunks_stops_the_arm_too():
    calls = []

    def on_sample(t, q, pose):
        calls.append(t)
        if len(calls) == 40:
            raise KeyboardInterrupt

    cell = InterruptedCell(at=0)
    session = rclang.Session(controller=cell, on_sample=on_sample, cancel=threading.Event())
    with pytest.raises(KeyboardInterrupt):
        session.execute(LONG_MOVE, wait=True)
    assert cell.stops == 1 and session.state().queued == 0
    session.execute("movej HOME", wait=True)
    assert np.allclose(cell.joints(), PUMA560_HOME_RAD)


def test_ctrl_c_reaching_the_repls_loop_cancels_the_statement_and_waits_for_it():
    """asyncio's own SIGINT handling cancels the loop's task: the foreground takes that as Ctrl-C,
    sets the session's cancel event and waits for the statement to stop through it."""
    printed = []
    foreground = Foreground(printed.append, interactive=False)
    session = rclang.Session(controller=SimulatedCell(), pace=1.0, cancel=foreground.cancel)
    moving = threading.Event()
    session._sink_args["on_sample"] = lambda t, q, pose: moving.set()
    session.reset()

    async def main():
        job = asyncio.ensure_future(
            foreground.run(lambda: session.execute(LONG_MOVE, wait=True), "movej")
        )
        await asyncio.to_thread(moving.wait, 10.0)
        job.cancel()  # what asyncio does with the first Ctrl-C
        with pytest.raises(RclError) as info:
            await job
        return info.value

    error = asyncio.run(main())
    assert error.kind == "Cancelled"
    assert foreground.cancel.is_set()
    assert session.state().queued == 0
    assert not np.allclose(session.state().joints_rad, PUMA560_HOME_RAD), "stopped on its way"
    home = lambda: session.execute("movej HOME", wait=True)  # noqa: E731
    asyncio.run(foreground.run(home, "movej"))  # the next statement clears the cancel event
    assert np.allclose(session.state().joints_rad, PUMA560_HOME_RAD)


def _rclang(*argv):
    """The command in-process: (exit code, stderr)."""
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, err.getvalue()


def test_ctrl_c_during_rclang_calibrate_exits_130_saying_the_store_is_unchanged(
    tmp_path, monkeypatch
):
    store = tmp_path / "store"
    assert _rclang("calibrate", "--points", "12", "--store", str(store))[0] == 0
    before = (store / "sim-hayati1988.json").read_bytes()

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("rclang.api.calibrate.probe", interrupted)
    code, err = _rclang("calibrate", "--store", str(store))
    assert code == 130
    assert err.strip() == "rclang calibrate: interrupted; the parameter store is unchanged"
    assert (store / "sim-hayati1988.json").read_bytes() == before


def test_ctrl_c_just_after_the_save_names_the_version_saved(tmp_path, monkeypatch):
    from rclang.params import ParameterStore

    save = ParameterStore.save

    def save_then_interrupt(self, calibrated):
        save(self, calibrated)
        raise KeyboardInterrupt

    monkeypatch.setattr(ParameterStore, "save", save_then_interrupt)
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main(["calibrate", "--points", "12", "--store", str(tmp_path), "--json"])
    assert code == 130
    assert json.loads(out.getvalue()) == {
        "ok": False,
        "error": "interrupted after saving version 1 of sim-hayati1988",
        "robot": "sim-hayati1988",
    }
    assert ParameterStore(tmp_path).current("sim-hayati1988").version == 1


def test_ctrl_c_in_any_command_is_one_line_and_exit_130(tmp_path, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("rclang.sim.SimulatedCell.execute", interrupted)
    code, err = _rclang("demo")
    assert (code, err) == (130, "rclang: interrupted\n")
