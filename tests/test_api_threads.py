"""A session driven from another thread: a cancel in the middle of a motion, and the state a host
reads while a calibration comes into the store."""

import threading
from dataclasses import replace

import numpy as np
import pytest

import rclang
from rclang.kinematics import fk
from rclang.sim import SimulatedCell
from tests.api_support import calibrated, errors_with

HOVER = "PLATE * mark(4, 2) * trsl(0, 0, -30 mm)"
OTHER = "PLATE * mark(2, 4) * trsl(0, 0, -30 mm)"
TIMEOUT_S = 10.0


class CancelledMidMotion:
    """An on_sample that, past `t_s`, lets another thread set the session's cancel event and
    waits until it has: the cancel lands at a known point of the first motion."""

    def __init__(self, t_s: float) -> None:
        self.t_s = t_s
        self.cancel = threading.Event()
        self.moving = threading.Event()
        self.set_by_other = threading.Event()

    def on_sample(self, t, q, pose) -> None:
        if t > self.t_s and not self.moving.is_set():
            self.moving.set()
            assert self.set_by_other.wait(TIMEOUT_S)

    def other_thread(self) -> None:
        if self.moving.wait(TIMEOUT_S):
            self.cancel.set()
            self.set_by_other.set()


def test_a_cancel_after_the_last_statement_is_located_at_the_motion_it_stopped():
    hook = CancelledMidMotion(t_s=0.5)
    other = threading.Thread(target=hook.other_thread)
    other.start()
    with pytest.raises(rclang.RclError) as info:
        rclang.run(
            f'move {HOVER}\nmove {OTHER}\nprint "queued both"',
            filename="cell.rcl",
            cancel=hook.cancel,
            on_sample=hook.on_sample,
        )
    other.join(TIMEOUT_S)
    assert not other.is_alive()
    e = info.value
    assert e.kind == "Cancelled"
    assert (e.span.file, e.span.line) == ("cell.rcl", 1), "the move running, not the print"
    assert e.result.output == ("queued both",)
    assert 0.5 < e.result.state.time_s < 0.6 and e.result.state.queued == 0


def test_after_a_cancel_mid_motion_the_arm_and_clock_go_on_from_where_it_stopped():
    hook = CancelledMidMotion(t_s=0.5)
    cell = SimulatedCell()
    session = rclang.Session(controller=cell, cancel=hook.cancel, on_sample=hook.on_sample)
    other = threading.Thread(target=hook.other_thread)
    other.start()
    with pytest.raises(rclang.RclError, match="cancelled while the arm was moving"):
        session.execute(f"move {HOVER}\nmove {OTHER}", wait=True)
    other.join(TIMEOUT_S)
    assert not other.is_alive()
    stopped = session.state()
    np.testing.assert_array_equal(stopped.joints_rad, cell.joints())
    assert stopped.time_s == cell.now() and stopped.queued == 0
    hook.cancel.clear()
    session.execute(f"move {OTHER}", wait=True)
    log = cell.sample_log()
    assert np.all(np.diff(log.t_s) > 0), "the clock never went back"
    assert np.max(np.abs(np.diff(log.q, axis=0))) < 0.01, "the arm never jumped"
    np.testing.assert_allclose(session.state().tip_mm, [425.0, 75.0, 218.0], atol=1e-6)


class ArrivingCalibration:
    """A calibration source into which a new calibration comes right after the next reading, as
    when another process saves one while this one reads the arm's state."""

    def __init__(self, old, new) -> None:
        self.old, self.new = old, new
        self.old_readings_left = None  # None: the new one has not been announced

    def arrive_after_next_reading(self) -> None:
        self.old_readings_left = 1

    def current(self, identity):
        if self.old_readings_left is None or self.old_readings_left > 0:
            if self.old_readings_left:
                self.old_readings_left -= 1
            return self.old
        return self.new


def test_the_state_reports_its_pose_through_the_calibration_version_it_names():
    old = replace(calibrated(errors_with(a2=0.5)), version=1)
    new = replace(calibrated(errors_with(a2=-0.5)), version=2)
    source = ArrivingCalibration(old, new)
    session = rclang.Session(store=source)
    source.arrive_after_next_reading()
    state = session.state()
    through = {1: old, 2: new}[state.calibration_version]
    flange = through.model.with_base_tool(tool=np.eye(4))
    np.testing.assert_allclose(state.t6, fk(flange, state.joints_rad), atol=1e-9)


def test_a_cancel_left_set_refuses_the_next_statement_saying_to_clear_it():
    cancel = threading.Event()
    cancel.set()
    session = rclang.Session(cancel=cancel)
    with pytest.raises(rclang.Cancelled) as info:
        session.execute("print 1")
    assert "before its first statement ran" in info.value.message
    assert "event.clear()" in info.value.hint
    cancel.clear()
    session.execute("print 2")
    assert session.output == ["2"]
