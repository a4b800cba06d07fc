"""Shared pieces for the language tests: a cell's predeclared names and a recording host.

The host records what the interpreter asks of it and answers from a scripted state; it stands in
for the planner and controller that `api` wires in, so the interpreter's side of the protocol can
be tested alone.
"""

from __future__ import annotations

import numpy as np
import pytest

from rclang.kinematics import transforms as tf
from rclang.lang import check as check_mod
from rclang.lang import parser
from rclang.lang.errors import RclError
from rclang.lang.host import MotionHandle, MotionResult
from rclang.lang.interpreter import Interpreter
from rclang.lang.library import POSE, Builtin
from rclang.lang.values import Joints, Pose

PLATE_M = tf.trans(500.0, -225.0, 200.0)


def predeclared():
    return {
        "PLATE": Pose(PLATE_M),
        "mark": Builtin(
            "mark", (("int", "int"),), POSE, lambda i, j: Pose(tf.trans(75.0 * i, 75.0 * j, 12.0))
        ),
        "PEG": Pose(tf.trans(0.0, 0.0, 175.0)),
        "HOME": Joints(np.radians([0.0, -90.0, 180.0, 0.0, 0.0, 0.0])),
        "BASE": Pose(tf.trans(0.0, 0.0, 660.0) @ tf.rotx(np.pi / 2)),
    }


class RecordingHost:
    def __init__(self, fail=None):
        self.requests = []
        self.waits = []
        self.changed = []
        self.clock = 0.0
        self.t6_pose = np.eye(4)
        self.fail = fail  # a MotionError to raise from submit
        self.results = {}
        self.calibrations = []

    def now(self):
        return self.clock

    def joints(self):
        return np.zeros(6)

    def t6(self):
        return self.t6_pose

    def submit(self, request):
        if self.fail is not None:
            raise self.fail
        self.requests.append(request)
        handle = MotionHandle(len(self.requests), request.verb, request.span)
        end = request.goal.t6(self.clock) if request.goal is not None else self.t6_pose
        self.results[handle.id] = MotionResult(
            ok=True,
            reason="force" if request.guard else "done",
            t6=end,
            q=np.zeros(6),
            config=request.settings.config_text,
            config_changed=False,
            duration_s=1.0,
            verb=request.verb,
            triggered=str(request.guard[0]) if request.guard else None,
        )
        return handle

    def wait(self, until):
        self.waits.append(until)
        if until.kind == "time":
            self.clock += until.duration_s

    def result(self, handle):
        self.waits.append(("result", handle.id))
        return self.results[handle.id]

    def var_changed(self, name):
        self.changed.append(name)

    def measure_tip(self):
        return self.t6_pose[:3, 3] + np.array([0.0, 0.0, 175.0])

    def calibrate(self, request):
        self.calibrations.append(request)
        return {"ok": True, "version": 3, "validation": {"precise_rms_mm": 0.05}}


def run(text, host=None, **kw):
    """Parse and run; returns (printed lines, interpreter)."""
    out = []
    interp = Interpreter(host, predeclared=predeclared(), output=out.append, **kw)
    interp.execute(parser.parse(text, "test.rcl"))
    return out, interp


def check(text, motion_check=None):
    return check_mod.check(
        parser.parse(text, "test.rcl"), predeclared=predeclared(), motion_check=motion_check
    )


def diagnostics_text(text, name):
    """What a user sees for a program: syntax error, else the checker's findings, else the run's
    output and runtime error (without an arm)."""
    try:
        program = parser.parse(text, name)
    except RclError as e:
        return e.format()
    result = check_mod.check(program, predeclared=predeclared())
    if result.diagnostics:
        return result.format()
    out = []
    try:
        Interpreter(None, predeclared=predeclared(), output=out.append).execute(program)
    except RclError as e:
        out.append(e.format())
    return "\n".join(out)


def run_stop(text) -> RclError:
    """The error the run of `text` stops at, unchecked."""
    import rclang

    session = rclang.Session(seed=0)
    with pytest.raises(RclError) as stopped:
        session.execute(text, filename="t.rcl", check=False)
        session.wait()
    return stopped.value


def found_where_the_run_stops(text, severity="error"):
    """The check's one finding, asserted to be at the place, of the kind and with the notes (of
    the calls and loop passes) of the error the run stops at."""
    import rclang

    (found,) = rclang.check(text, filename="t.rcl").diagnostics
    stopped = run_stop(text)
    assert (found.severity, found.span, found.code) == (severity, stopped.span, stopped.kind)
    assert found.notes[-len(stopped.frames) :] == tuple(str(f) for f in stopped.frames)
    return found
