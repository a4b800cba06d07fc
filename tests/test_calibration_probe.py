"""The probe routine against a tiny fake of its motion protocol: kept, skipped, reported."""

from dataclasses import dataclass, field

import numpy as np
import pytest

from rclang.calibration.design import Design
from rclang.calibration.probe import GuardedOutcome, ProbeRobot, probe
from rclang.kinematics.transforms import rotx, trans

N = 6


def _design() -> Design:
    seat = np.array([trans(400 + 20 * i, 0, 188) @ rotx(np.pi) for i in range(N)])
    hover = seat @ trans(0, 0, -42)
    return Design(
        q=np.tile(np.linspace(0.1, 0.6, 6), (N, 1)) + np.arange(N)[:, None] * 0.01,
        seat=seat,
        hover=hover,
        config=("righty,above,noflip",) * N,
        marks=np.column_stack([np.arange(N), np.zeros(N, dtype=int)]),
        tilt_rad=np.zeros(N),
        validation_marks=np.zeros((0, 2), dtype=int),
        validation_poses=np.zeros((0, 4, 4)),
        validation_configs=(),
        rank=25,
        condition_number=50.0,
        candidates=N,
    )


@dataclass
class Outcome:
    triggered: bool = True
    seated: bool = True
    wrench: np.ndarray = field(default_factory=lambda: np.array([[0, 0, -6.0, 0, 0, 0]]))


class FakeMotionError(Exception):
    kind = "Unreachable"


class FakeRobot:
    """Touch k behaves as scripted; joints read back are k's planned ones, nudged by 1e-3."""

    def __init__(self, design, script):
        self.design, self.script, self.calls, self.k = design, script, [], -1
        self._q = np.zeros(6)

    def move_to(self, T, config):
        self.calls.append(("move_to", config))
        k = int(np.argmin(np.linalg.norm(self.design.hover[:, :3, 3] - T[:3, 3], axis=1)))
        if self.script.get(k) == "unreachable":
            raise FakeMotionError("out of reach")
        self.k = k

    def guarded_move(self, T, guard):
        self.calls.append(("guarded_move", tuple(guard)))
        what = self.script.get(self.k)
        self._q = self.design.q[self.k] + 1e-3
        return {
            "no contact": Outcome(triggered=False, wrench=np.zeros((0, 6))),
            "no seat": Outcome(seated=False),
            "spike": Outcome(wrench=np.array([[0, 0, -6.0, 0, 0, 0], [0, 0, -150.0, 0, 0, 0]])),
        }.get(what, Outcome())

    def joints(self):
        return self._q

    def measure_tip(self):
        return np.zeros(3)


def test_the_fake_satisfies_the_declared_protocols():
    d = _design()
    assert isinstance(FakeRobot(d, {}), ProbeRobot)
    assert isinstance(Outcome(), GuardedOutcome)


def test_failed_touches_are_skipped_with_reasons_and_the_rest_kept_with_their_marks():
    d = _design()
    robot = FakeRobot(d, {1: "no contact", 2: "no seat", 3: "spike", 4: "unreachable"})
    progress = []
    run = probe(robot, d, on_progress=lambda i, n, s: progress.append((i, n, s)))
    assert [s.index for s in run.skipped] == [1, 2, 3, 4]
    reasons = [s.reason for s in run.skipped]
    assert "no contact" in reasons[0] and "did not seat" in reasons[1]
    assert "force spike: 150 N" in reasons[2] and reasons[3].startswith("Unreachable")
    assert run.skipped[0].mark == (1, 0)
    np.testing.assert_array_equal(run.planned, [0, 5])
    np.testing.assert_allclose(run.measurements.q, d.q[[0, 5]] + 1e-3)
    np.testing.assert_allclose(run.measurements.tip_mm, d.seat[[0, 5], :3, 3])
    np.testing.assert_array_equal(run.measurements.marks, [[0, 0], [5, 0]])
    assert [p[0] for p in progress] == list(range(N + 1)) and progress[-1][1] == N
    assert progress[0][2] == "mark 0,0 (righty,above,noflip)"
    assert run.ok


def test_each_touch_hovers_descends_guarded_and_backs_off():
    d = _design()
    robot = FakeRobot(d, {})
    probe(robot, d, contact_force_n=4.0)
    assert [c[0] for c in robot.calls[:3]] == ["move_to", "guarded_move", "move_to"]
    assert robot.calls[1][1] == (("force_norm", ">", 4.0),)
    assert len(robot.calls) == 3 * N


def test_an_error_without_a_motion_kind_is_not_swallowed():
    d = _design()

    class Broken(FakeRobot):
        def joints(self):
            raise RuntimeError("driver bug")

    with pytest.raises(RuntimeError, match="driver bug"):
        probe(Broken(d, {}), d)
