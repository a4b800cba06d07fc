"""The host's own callbacks, streams and functions (on_sample, output, the trace, a predeclared
Builtin, ...): an exception they raise is the host's, raised as it is once the arm has stopped,
never a program error."""

import io
import threading

import numpy as np
import pytest

import rclang
from rclang.lang.errors import RclError
from rclang.sim import SimulatedCell

HOVER = "PLATE * mark(4, 2) * trsl(0, 0, -30 mm)"
OTHER = "PLATE * mark(2, 4) * trsl(0, 0, -30 mm)"


class VisualiserDied(Exception):
    pass


def failing_once_after(t_fail_s: float):
    """An on_sample that raises the first time it sees a sample later than `t_fail_s`."""
    failed = []

    def on_sample(t, q, pose):
        if t > t_fail_s and not failed:
            failed.append(t)
            raise VisualiserDied("the window was closed")

    return on_sample


class FailingStream(io.StringIO):
    """A text stream that takes `good` writes, then raises as a closed pipe would."""

    def __init__(self, good: int) -> None:
        super().__init__()
        self.good = good

    def write(self, text: str) -> int:
        if self.good <= 0:
            raise VisualiserDied("the reader went away")
        self.good -= 1
        return super().write(text)


@pytest.mark.parametrize(
    "program",
    [
        f"move {HOVER}\nwaitfor completed\nprint 1",
        f"r = move {HOVER}\nprint r.reason",
        f'try\n    move {HOVER}\n    waitfor completed\nexcept\n    print "caught"\nend',
    ],
    ids=["waitfor", "result read", "inside try"],
)
def test_an_on_sample_error_met_by_a_waiting_statement_is_raised_as_the_hosts_own(program):
    with pytest.raises(VisualiserDied, match="the window was closed") as info:
        rclang.run(program, on_sample=failing_once_after(0.3))
    assert not isinstance(info.value, RclError)


@pytest.mark.parametrize(
    "callbacks",
    [
        lambda: {"output": FailingStream(good=0)},
        lambda: {"trace": FailingStream(good=1)},  # the header, then the first rows fail
        lambda: {"on_sample": failing_once_after(0.0)},
    ],
    ids=["output", "trace", "on_sample"],
)
def test_a_failing_callback_or_stream_of_the_host_is_raised_as_the_hosts_own(callbacks):
    program = f"move {HOVER}\nwaitfor completed\nprint T6.p\nmove {OTHER}"
    with pytest.raises(VisualiserDied) as info:
        rclang.run(program, **callbacks())
    assert not isinstance(info.value, RclError)


def test_an_on_sample_error_stops_the_arm_and_drops_the_queue():
    cell = SimulatedCell()
    session = rclang.Session(
        controller=cell, on_sample=failing_once_after(0.3), cancel=threading.Event()
    )
    session.execute(f"r = move {HOVER}\nmove {OTHER}")
    with pytest.raises(VisualiserDied):
        session.wait()
    state = session.state()
    assert state.queued == 0
    assert 0.3 < state.time_s < 0.5, "stopped where the callback failed, mid-motion"
    with pytest.raises(RclError, match="stopped part-way: the host's on_sample raised"):
        session.execute("print r.reason")
    # The next motion starts at rest where the arm stands, not in the dropped one's stride.
    stopped_at = cell.joints()
    session.execute(f"move {OTHER}", wait=True)
    log = cell.sample_log()
    after = log.t_s > state.time_s
    assert np.allclose(log.q[after][0], stopped_at, atol=1e-3)
    assert np.allclose(session.state().tip_mm, [425.0, 75.0, 218.0], atol=1e-6)


def test_an_on_sample_error_stops_the_arm_mid_motion_without_pacing_or_a_cancel_hook():
    # Nothing else watching makes the host run a whole segment per controller call; the
    # callback alone must still see the samples in time for its error to stop the arm.
    session = rclang.Session(on_sample=failing_once_after(0.3))
    session.execute(f"move {HOVER}\nmove {OTHER}")
    with pytest.raises(VisualiserDied):
        session.wait()
    assert session.state().queued == 0
    assert 0.3 < session.state().time_s < 0.5, "stopped where the callback failed, mid-motion"


def _sensor(fail_after: int):
    """A host's function `sensor()` (a length) that raises after `fail_after` good calls."""
    from rclang.lang.library import LENGTH_TY, Builtin
    from rclang.lang.values import LENGTH, Quantity

    calls = []

    def read():
        calls.append(1)
        if len(calls) > fail_after:
            raise VisualiserDied("the sensor is unplugged")
        return Quantity(10.0, LENGTH)

    return {"sensor": Builtin("sensor", ((),), LENGTH_TY, read, "a length")}


@pytest.mark.parametrize(
    "program",
    [
        "let h = sensor()\nprint h",
        'try\n    let h = sensor()\nexcept\n    print "caught"\nend',
    ],
    ids=["statement", "inside try"],
)
def test_a_hosts_function_that_raises_is_the_hosts_error_not_an_internal_one(program):
    with pytest.raises(VisualiserDied, match="unplugged") as info:
        rclang.run(program, predeclared=_sensor(fail_after=0))
    assert not isinstance(info.value, RclError)


def test_a_hosts_function_that_raises_drops_the_motions_queued_before_it():
    session = rclang.Session(predeclared=_sensor(fail_after=0))
    session.execute(f"r = move {HOVER}")
    with pytest.raises(VisualiserDied):
        session.execute("print sensor()")
    assert session.state().queued == 0 and session.state().time_s == 0.0
    with pytest.raises(RclError, match="did not run: the host's function `sensor` raised"):
        session.execute("print r.reason")
    session.execute(f"move {HOVER}", wait=True)  # the session goes on
    assert np.allclose(session.state().tip_mm, [575.0, -75.0, 218.0], atol=1e-6)


@pytest.mark.parametrize(
    "program",
    [
        "move trsl(500 mm, 0, sensor()) * rotx(180 deg)",
        "move trsl(500 mm, 0, 300 mm) * rotx(180 deg) approach sensor()",
        "speed sensor() / 1 s\nmove trsl(500 mm, 0, 300 mm) * rotx(180 deg)",
    ],
    ids=["goal", "approach", "speed"],
)
def test_a_hosts_function_raising_in_a_motion_during_the_static_pass_is_left_to_the_run(program):
    names = _sensor(fail_after=0)
    result = rclang.check(program, predeclared=names)
    assert result.ok, result.format()
    with pytest.raises(VisualiserDied):
        rclang.run(program, predeclared=names)


def test_a_hosts_function_raising_during_the_static_pass_leaves_the_value_unknown():
    names = _sensor(fail_after=0)
    result = rclang.check("const H = sensor()\nprint H", predeclared=names)
    assert result.ok, result.format()
    with pytest.raises(VisualiserDied):
        rclang.run("const H = sensor()\nprint H", predeclared=names)


CALIBRATE = "cal = calibrate using PEG on PLATE points 20\nprint now()\n"


def test_a_calibrate_statement_shows_its_probe_motions_to_on_sample_and_the_trace():
    seen = []
    trace = io.StringIO()
    result = rclang.run(CALIBRATE, on_sample=lambda t, q, pose: seen.append(t), trace=trace)
    end_s = float(result.output[0].split()[0])
    t = np.array(seen)
    assert len(t) > 10_000 and np.all(np.diff(t) > 0)
    assert t[0] < 0.1 and t[-1] == pytest.approx(end_s, abs=1e-6)
    rows = trace.getvalue().splitlines()[1:]
    assert len(rows) == len(t)


def test_a_cancel_stops_a_calibrate_statement_at_once_rather_than_skipping_a_touch(tmp_path):
    from rclang.params import ParameterStore

    cancel = threading.Event()
    touches = []

    def on_progress(i, n, status):
        touches.append(status)
        if i == 3:
            cancel.set()

    store = ParameterStore(tmp_path)
    with pytest.raises(rclang.Cancelled) as e:
        rclang.run(CALIBRATE, store=store, cancel=cancel, on_progress=on_progress)
    assert e.value.span.line == 1
    assert len(touches) == 4  # the touch under way when the cancel came is the last
    assert store.history("sim-hayati1988") == ()
