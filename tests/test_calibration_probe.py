"""The probe routine against a tiny fake of its motion protocol: kept, skipped, reported."""

from dataclasses import dataclass, field

import numpy as np
import pytest

from rclang.calibration.design import Design, Spares, replacements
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
    """Touch k (planned, or spare from N on) behaves as scripted; joints read back are k's planned
    ones, nudged by 1e-3."""

    def __init__(self, design, script):
        self.design, self.script, self.calls, self.k = design, script, [], -1
        self._q = np.zeros(6)
        self._hovers = np.concatenate([design.hover, design.spares.hover])[:, :3, 3]
        self._joints = np.concatenate([design.q, design.spares.q])

    def move_to(self, T, config):
        self.calls.append(("move_to", config))
        k = int(np.argmin(np.linalg.norm(self._hovers - T[:3, 3], axis=1)))
        if self.script.get(k) == "unreachable":
            raise FakeMotionError("out of reach")
        self.k = k

    def guarded_move(self, T, guard):
        self.calls.append(("guarded_move", tuple(guard)))
        what = self.script.get(self.k)
        self._q = self._joints[self.k] + 1e-3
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


# ----- replacements ------------------------------------------------------------------------------

P = 4
SPARES = 5


def _design_with_spares() -> Design:
    """N planned touches at marks (k, 0) and 5 spares at marks (k, 1), the last one at (0, 0) in
    the planned touches' configuration; information blocks such that spare 2 adds most, then 4."""
    d = _design()
    rng = np.random.default_rng(0)
    info = rng.normal(size=(N, 3, P))
    spare_info = rng.normal(size=(SPARES, 3, P)) * np.array([1, 1, 3, 1, 2])[:, None, None]
    seat = np.array([trans(400 + 20 * k, 75, 188) @ rotx(np.pi) for k in range(SPARES)])
    marks = np.column_stack([np.arange(SPARES), np.ones(SPARES, dtype=int)])
    marks[-1] = (0, 0)
    spares = Spares(
        q=np.tile(np.linspace(0.2, 0.7, 6), (SPARES, 1)) + np.arange(SPARES)[:, None] * 0.01,
        seat=seat,
        hover=seat @ trans(0, 0, -42),
        config=("righty,above,noflip",) * SPARES,
        marks=marks,
        tilt_rad=np.zeros(SPARES),
        info=spare_info,
    )
    return Design(**{**d.__dict__, "info": info, "spares": spares})


def test_spares_are_ranked_by_the_d_optimal_gain_given_the_touches_kept():
    d = _design_with_spares()
    kept = [1, 2, 3, 4, 5]
    ranked = replacements(d, kept)
    M = 1e-6 * np.einsum("kip,kip->", d.spares.info, d.spares.info) / SPARES * np.eye(P)
    M += np.einsum("kip,kiq->pq", d.info[kept], d.info[kept])
    gains = [np.linalg.det(np.eye(3) + A @ np.linalg.solve(M, A.T)) for A in d.spares.info]
    np.testing.assert_array_equal(ranked, N + np.argsort(gains)[::-1])
    # a spare already kept is not offered again
    assert ranked[0] not in replacements(d, [*kept, int(ranked[0])])


def test_spares_at_a_failed_touch_s_mark_and_configuration_are_not_offered():
    d = _design_with_spares()
    ranked = replacements(d, [1, 2, 3, 4, 5], failed=[0])
    assert N + SPARES - 1 not in ranked and len(ranked) == SPARES - 1


def test_a_touch_that_fails_for_its_pose_is_replaced_and_the_plan_s_count_reached():
    d = _design_with_spares()
    robot = FakeRobot(d, {1: "no seat", 3: "unreachable"})
    progress = []
    run = probe(robot, d, on_progress=lambda i, n, s: progress.append((i, n)), max_replacements=2)
    assert len(run.measurements) == N
    assert [(s.index, s.replacement >= N) for s in run.skipped] == [(1, True), (3, True)]
    first = run.skipped[0].replacement
    assert first == replacements(d, [0, 2, 3, 4, 5], failed=[1])[0]
    assert sorted(run.planned) == sorted({0, 2, 4, 5, first, run.skipped[1].replacement})
    k = list(run.planned).index(first)
    np.testing.assert_allclose(run.measurements.tip_mm[k], d.spares.seat[first - N][:3, 3])
    np.testing.assert_array_equal(run.measurements.marks[k], d.spares.marks[first - N])
    assert run.skipped[0].config == "righty,above,noflip"
    assert progress[-1] == (N + 2, N + 2) and progress[0] == (0, N)


def test_a_failure_that_is_not_the_pose_s_gets_no_replacement():
    d = _design_with_spares()
    run = probe(FakeRobot(d, {2: "no contact", 4: "spike"}), d, max_replacements=2)
    assert [s.replacement for s in run.skipped] == [-1, -1]
    assert len(run.measurements) == N - 2


def test_replacements_stop_at_their_budget():
    d = _design_with_spares()
    script = {k: "no seat" for k in range(N + SPARES)}
    run = probe(FakeRobot(d, script), d, max_replacements=3)
    assert len(run.measurements) == 0 and not run.ok
    assert len(run.skipped) == N + 3
    assert sum(s.replacement >= 0 for s in run.skipped) == 3
    by_default = probe(FakeRobot(d, script), d)  # a fifth of the plan
    assert sum(s.replacement >= 0 for s in by_default.skipped) == N // 5
