"""The motion queue is finite: a motion queued when it is full first lets the arm run until the
oldest queued motion has ended, so a long loop keeps a bounded number of planned trajectories,
and what the program prints, and where the arm ends, do not depend on the limit."""

import threading
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import rclang
from rclang.api import DEFAULT_QUEUE_LIMIT, ArmHost
from rclang.params import InMemoryStore
from rclang.sim import SimulatedCell
from tests.api_support import IdealArm, perfect_store
from tests.program_strategy import Program, queue_programs

ROOT = Path(__file__).resolve().parent.parent

LOOP = """
for i in 1 .. {n}
    move PLATE * mark(3, 3) * trsl(0, 0, -100 mm)
    move PLATE * mark(6, 0) * trsl(0, 0, -100 mm)
end
print "queued"
"""


def _probed_session(**options):
    """A session whose on_sample records the host's queue length at every sample run."""
    seen: list[int] = []
    box = {}
    session = rclang.Session(on_sample=lambda t, q, pose: seen.append(box["s"].host.queued()),
                             **options)  # fmt: skip
    box["s"] = session
    return session, seen


@pytest.mark.parametrize("limit", [3, DEFAULT_QUEUE_LIMIT])
def test_a_long_loop_never_queues_more_motions_than_the_limit(limit):
    session, seen = _probed_session(queue_limit=limit)
    n = limit  # twice as many motions as the queue holds
    session.execute(LOOP.format(n=n))
    # The loop has ended with the queue full, its first motions run while it queued the others.
    assert session.host.queued() == limit
    assert session.motion_count() == 2 * n - limit
    assert seen and max(seen) == limit
    session.wait()
    assert max(seen) == limit and session.motion_count() == 2 * n


def test_a_queue_limit_is_a_whole_number_of_one_or_more():
    with pytest.raises(ValueError, match="queue_limit must be a whole number >= 1, got 0"):
        rclang.Session(queue_limit=0)
    with pytest.raises(ValueError, match="queue_limit must be a whole number >= 1, got -3"):
        rclang.run("print 1", queue_limit=-3)
    with pytest.raises(TypeError, match="queue_limit must be a whole number"):
        rclang.run("print 1", queue_limit=2.5)
    with pytest.raises(ValueError, match="queue_limit must be a whole number >= 1, got 0"):
        ArmHost(IdealArm(), calibration=InMemoryStore(), queue_limit=0)


def test_an_arm_host_blocks_a_submit_to_its_full_queue_too():
    from rclang.lang.host import MotionRequest, Settings, Wait

    arm = IdealArm()
    host = ArmHost(arm, calibration=InMemoryStore(), queue_limit=2)
    goals = [np.radians([180, -110, -10, 0, -60, 15 + 10 * k]) for k in range(4)]
    handles = [host.submit(MotionRequest("movej", Settings(), joints_rad=q)) for q in goals]
    assert host.queued() == 2 and len(host.results()) == 2
    assert np.allclose(arm.joints(), goals[1]), "the second motion ended to make room"
    host.wait(Wait("completed"))
    assert [host.result(h).reason for h in handles] == ["done"] * 4
    assert np.allclose(arm.joints(), goals[-1])


#: The example programs with golden transcripts, and the smallest limit each is run with: 1,
#: but for the tour, which reads T6 after queueing two motions (where the arm stands then is
#: what a limit below two changes: docs/language.md, "A full queue waits").
PROGRAMS = {
    "tour": 2,
    "pick_place": 1,
    "probing": 1,
    "conveyor": 1,
    "palletize": 1,
    "fallback": 1,
    "via_points": 1,
    "teach": 1,
    "toolchange": 1,
}


def _run(name: str, limit: int):
    """The program's run on the default cell with the queue limit, and the most motions it had
    queued at once."""
    session, seen = _probed_session(filename=f"programs/{name}.rcl", queue_limit=limit)
    text = (ROOT / "programs" / f"{name}.rcl").read_text(encoding="utf-8")
    try:
        return session.run_program(text), None, max(seen, default=0)
    except rclang.RclError as e:
        return e.result, e.format(), max(seen, default=0)


@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_an_example_program_prints_and_ends_the_same_with_a_small_queue_limit(name):
    limit = PROGRAMS[name]
    small, small_error, small_depth = _run(name, limit)
    default, default_error, depth = _run(name, DEFAULT_QUEUE_LIMIT)
    if name != "fallback":  # it waits after each motion: no limit can make it wait earlier
        assert depth > limit, "the program queues more motions than the small limit holds"
    assert small_depth <= limit
    assert small.output == default.output and small_error == default_error
    assert np.array_equal(small.state.joints_rad, default.state.joints_rad)
    assert small.state.time_s == default.state.time_s
    assert [(r.reason, r.config) for r in small.motions] == [
        (r.reason, r.config) for r in default.motions
    ]
    for a, b in zip(small.motions, default.motions, strict=True):
        assert np.array_equal(a.q, b.q) and np.array_equal(a.t6, b.t6)


def test_the_tour_reads_t6_mid_queue_where_a_limit_of_one_has_run_the_first_motion():
    one, _, _ = _run("tour", 1)
    default, _, _ = _run("tour", DEFAULT_QUEUE_LIMIT)
    differ = [(a, b) for a, b in zip(one.output, default.output, strict=True) if a != b]
    assert differ == [
        (
            "queued two motions; the arm is still at (500.000, 0.000, 288.000) mm",
            "queued two motions; the arm is still at (533.696, -11.346, 656.627) mm",
        )
    ]


#: The third pass of the first move goes 20 mm into the plate (unknown before the run: the
#: check cannot follow `height` through the loop).
COLLIDING = """let height = 100 mm
while height > -30 mm
    move PLATE * mark(3, 3) * trsl(0, 0, -height)
    move PLATE * mark(6, 0) * trsl(0, 0, -100 mm)
    height = height - 40 mm
end
print "never printed"
"""


def test_a_collision_met_while_a_motion_waits_for_room_is_reported_at_the_colliding_motion():
    with pytest.raises(rclang.Collision) as caught:
        rclang.run(COLLIDING, filename="lower.rcl", queue_limit=1)
    e = caught.value
    assert (e.span.line, e.span.col) == (3, 5)
    text = e.format()
    assert "move PLATE * mark(3, 3) * trsl(0, 0, -height)\n" in text
    assert (
        "note: the arm ran it while the motion at lower.rcl:4:5 waited for room in the full "
        "motion queue: move PLATE * mark(6, 0) * trsl(0, 0, -100 mm)"
    ) in text
    assert e.result.output == () and e.result.state.queued == 0
    # The same collision, met by the final wait with the default limit, is at the same line.
    with pytest.raises(rclang.Collision) as unbounded:
        rclang.run(COLLIDING, filename="lower.rcl")
    assert unbounded.value.span.line == 3 and unbounded.value.message == e.message
    assert np.array_equal(unbounded.value.result.state.joints_rad, e.result.state.joints_rad)


def test_the_motions_dropped_by_a_failure_met_while_making_room_say_why_when_read():
    program = """move PLATE * mark(3, 3) * trsl(0, 0, -100 mm)
try
    move PLATE * mark(3, 3) * trsl(0, 0, 5 mm) mode cartesian
    b = move PLATE * mark(6, 0) * trsl(0, 0, -100 mm)
    move PLATE * mark(6, 6) * trsl(0, 0, -100 mm)
    print "never printed"
except Collision as e
    print "collision at line", e.line
end
try
    print b.reason
except MotionError as e
    print e.message
end
"""
    result = rclang.run(program, queue_limit=2)
    assert result.output == (
        "collision at line 3",
        "`move` to `PLATE * mark(6, 0) * trsl(0, 0, -100 mm)` did not run: a motion before it "
        "failed",
    )
    assert result.state.queued == 0 and len(result.motions) == 1


def test_a_guarded_stop_met_while_making_room_replans_the_motion_waiting_for_it():
    program = """const HOVER = PLATE * mark(4, 2) * trsl(0, 0, -30 mm)
move HOVER
d = move HOVER * trsl(0, 0, 40 mm) mode cartesian speed 20 mm/s until force z < -5 N
u = move HOVER mode cartesian
print d.reason, u.reason, u.duration
"""
    one = rclang.run(program, queue_limit=1)
    default = rclang.run(program)
    assert one.output == default.output and one.output[0].startswith("force done")
    assert np.array_equal(one.state.joints_rad, default.state.joints_rad)


def test_a_cancel_while_a_motion_waits_for_room_stops_the_arm_and_drops_the_queue():
    cancel = threading.Event()
    samples = []

    def on_sample(t, q, pose):
        samples.append(t)
        if len(samples) == 300:
            cancel.set()

    cell = SimulatedCell()
    session = rclang.Session(controller=cell, on_sample=on_sample, cancel=cancel, queue_limit=2)
    with pytest.raises(rclang.Cancelled) as caught:
        session.execute(LOOP.format(n=50), filename="loop.rcl")
    assert caught.value.span.line in (3, 4)
    assert session.host.queued() == 0 and 300 <= len(samples) < 2 * 300
    cancel.clear()
    session.execute("movej HOME", wait=True)
    assert np.all(np.diff(cell.sample_log().t_s) > 0), "the clock went on from where it stopped"


def _failed_line(error: rclang.RclError) -> int | None:
    """The line of the statement whose motion failed: a failure met while the arm ran to make
    room is located there, one met by a wait at the wait, with a note naming where the motion
    was queued (docs/language.md, "A full queue waits")."""
    for note in error.notes:
        if note.startswith("the motion was queued at "):
            return int(note.removeprefix("the motion was queued at ").split(":")[1])
    return error.span.line if error.span else None


def _outcome(text: str, limit: int):
    """What a program observes of its run with the queue limit: its printed lines and warnings,
    the error it stopped on (kind, the failed statement's line, message), and once the motions it
    had queued when it stopped have run too, their results and the final joints and clock. A
    program that stops on an error mid-queue stops where the motions that ran to make room left
    the arm (docs/language.md, "A full queue waits"): what it had asked for, run, is the same."""
    session = rclang.Session(store=perfect_store(), seed=0, queue_limit=limit)
    errors = []
    try:
        output = session.run_program(text, filename="queue.rcl").output
    except rclang.CheckFailed:
        return None
    except rclang.RclError as e:
        output = e.result.output
        errors.append((e.kind, _failed_line(e), e.message))
        try:
            session.wait()
        except rclang.RclError as after:
            errors.append((after.kind, _failed_line(after), after.message))
    motions = [
        ((r.ok, r.reason, r.triggered, r.verb, r.config, r.config_changed), r.q, r.t6, r.duration_s)
        for r in session.motion_results_since(0)
    ]
    warnings = [(d.message, d.span.line if d.span else None) for d in session.warnings]
    state = session.state()
    return output, warnings, motions, errors, state.joints_rad, state.time_s


def _agree(a, b, program: Program) -> None:
    if a is None or b is None:
        assert a is b, program.text
        return
    (*seen_a, motions_a, error_a, q_a, t_a), (*seen_b, motions_b, error_b, q_b, t_b) = a, b
    assert seen_a == seen_b, program.text
    assert error_a == error_b, program.text
    assert len(motions_a) == len(motions_b), program.text
    for (how_a, *xs_a), (how_b, *xs_b) in zip(motions_a, motions_b, strict=True):
        assert how_a == how_b, program.text
        for x, y in zip(xs_a, xs_b, strict=True):
            assert np.allclose(x, y, rtol=0, atol=1e-9), program.text
    assert np.allclose(q_a, q_b, rtol=0, atol=1e-9), program.text
    assert abs(t_a - t_b) <= 1e-9, program.text


def observed_with_limits(program: Program) -> None:
    """The program observes the same with a queue of one motion, of two and of the default."""
    default = _outcome(program.text, DEFAULT_QUEUE_LIMIT)
    for limit in (1, 2):
        _agree(_outcome(program.text, limit), default, program)


@settings(
    max_examples=40,
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(queue_programs(max_chunks=6))
def test_a_motion_program_observes_the_same_whatever_the_queue_limit(program):
    observed_with_limits(program)


def test_a_timed_wait_after_more_motions_than_the_limit_waits_from_the_clock_they_moved_on():
    program = """move PLATE * mark(3, 3) * trsl(0, 0, -100 mm)
move PLATE * mark(6, 0) * trsl(0, 0, -100 mm)
waitfor 5 s
move PLATE * mark(3, 3) * trsl(0, 0, -100 mm)
"""
    one = rclang.run(program, queue_limit=1)
    default = rclang.run(program)
    first = default.motions[0]
    # With a limit of 1 the first motion ran to make room for the second, so the wait began
    # when it had ended: everything after the wait is that much later.
    assert one.state.time_s - default.state.time_s == pytest.approx(first.duration_s, abs=1e-9)
    assert np.array_equal(one.state.joints_rad, default.state.joints_rad)
