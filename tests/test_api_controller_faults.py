"""A controller of the user's own that misbehaves: raising inside execute, answering with the wrong
shapes, a clock that goes back or stands still, joints beyond the limits or not finite. Each is a
`ControllerFault` naming the controller and its fault, located at the statement that met it when
a program runs, never a Python error from deep inside rclang nor a run that never ends."""

import numpy as np
import pytest

import rclang
from rclang.controller import ControllerFault, Execution
from tests.api_support import IdealArm

PROGRAM = (
    "move trsl(600 mm, 100 mm, 400 mm) * rotx(180 deg)\nwaitfor completed\nwaitfor 200 ms\n"
    "print (T6 * PEG).p"
)


class Raises(IdealArm):
    def execute(self, trajectory, *, until_t=None):
        raise RuntimeError("servo amplifier fault")


class ReturnsTuple(IdealArm):
    def execute(self, trajectory, *, until_t=None):
        ran = super().execute(trajectory, until_t=until_t)
        return ran.t_s, ran.q


class ThreeColumns(IdealArm):
    def execute(self, trajectory, *, until_t=None):
        ran = super().execute(trajectory, until_t=until_t)
        return Execution(ran.t_s, ran.q[:, :3], complete=ran.complete)


class NaNSamples(IdealArm):
    def execute(self, trajectory, *, until_t=None):
        ran = super().execute(trajectory, until_t=until_t)
        return Execution(ran.t_s, np.full_like(ran.q, np.nan), complete=ran.complete)


class ClockBack(IdealArm):
    def now(self):
        return -self._t


class ClockStill(IdealArm):
    """Runs nothing and lets no time pass: the host would wait for it for ever."""

    def execute(self, trajectory, *, until_t=None):
        return Execution(trajectory.t_s[:0], trajectory.q[:0], complete=False)


def test_the_documented_custom_controller_runs_a_program():
    arm = IdealArm()
    result = rclang.run(PROGRAM, controller=arm)
    assert result.ok and result.output == ("(600.000, 100.000, 400.000) mm",)


@pytest.mark.parametrize(
    "arm, fault",
    [
        (Raises, "the controller Raises failed in execute(): RuntimeError: servo amplifier fault"),
        (ReturnsTuple, "the controller ReturnsTuple returned tuple from execute(), not an Execution"),
        (ThreeColumns, "the controller ThreeColumns returned an Execution with q of shape (230, 3) for 230 samples; expected (230, 6)"),
        (NaNSamples, "the controller NaNSamples returned an Execution with times or joints that are not finite"),
        (ClockBack, "the controller ClockBack reported the time -0.920000 s after -0.000000 s: its clock went back"),
        (ClockStill, "the controller ClockStill ran no sample of the trajectory and its clock stood still"),
    ],
)  # fmt: skip
def test_a_controller_that_misbehaves_while_the_program_runs_is_a_located_fault(arm, fault):
    with pytest.raises(ControllerFault) as info:
        rclang.run(PROGRAM, controller=arm())
    error = info.value
    assert isinstance(error, rclang.RclError) and error.kind == "MotionError"
    assert fault in error.message
    assert error.span is not None and error.span.line in (2, 3)


def test_a_program_catches_a_controller_fault_as_a_motion_error():
    program = 'try\n  move trsl(600 mm, 100 mm, 400 mm) * rotx(180 deg)\n  waitfor completed\nexcept MotionError as e\n  print "caught"\nend'
    assert rclang.run(program, controller=Raises()).output == ("caught",)


class Beyond(IdealArm):
    def joints(self):
        return self._q + np.array([0, 0, 0, 0, 0, 20.0])


class NaNJoints(IdealArm):
    def joints(self):
        return np.full(6, np.nan)


class FiveJoints(IdealArm):
    def joints(self):
        return self._q[:5]


class NaNClock(IdealArm):
    def now(self):
        return float("nan")


@pytest.mark.parametrize(
    "arm, fault",
    [
        (Beyond, "the controller Beyond reported joint 6 at 1160.92 deg, beyond its model's limits (-86.00 to 446.00 deg)"),
        (NaNJoints, "the controller NaNJoints reported joints that are not finite: (nan, nan, nan, nan, nan, nan) deg"),
        (FiveJoints, "the controller FiveJoints reported joints of shape (5,); its model has 6 joints"),
        (NaNClock, "the controller NaNClock reported a time that is not finite: nan"),
    ],
)  # fmt: skip
def test_a_controller_whose_state_is_impossible_is_a_fault_before_anything_moves(arm, fault):
    with pytest.raises(ControllerFault) as info:
        rclang.run(PROGRAM, controller=arm())
    assert info.value.message.startswith(fault)


def test_a_controller_without_a_model_or_identity_is_refused_when_given():
    arm = IdealArm()
    arm.model = "puma560"
    with pytest.raises(TypeError, match=r"controller\.model must be a RobotModel, got str"):
        rclang.Session(controller=arm)
    arm = IdealArm()
    arm.identity = None
    with pytest.raises(TypeError, match=r"controller\.identity must be a non-empty string"):
        rclang.Session(controller=arm)
