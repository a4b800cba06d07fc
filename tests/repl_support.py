"""Driving the REPL headless: prompt_toolkit's pipe input and dummy output, the REPL on its own
thread, and waits with timeouts so that no test can hang."""

from __future__ import annotations

import asyncio
import threading
import time
from contextlib import contextmanager

from prompt_toolkit.history import InMemoryHistory
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput

from rclang.repl.app import Repl
from rclang.repl.jobs import Foreground

TIMEOUT_S = 20.0


class Driven:
    """A REPL running on a thread, fed through a pipe; `lines` is what it printed."""

    def __init__(self, make_session, pipe, history=None) -> None:
        self.lines: list[str] = []
        self.pipe = pipe
        self.foreground = Foreground(self.lines.append, input=pipe, output=DummyOutput())
        self.session = make_session(self.foreground)
        self.repl = Repl(
            self.session,
            self.foreground,
            history=history or InMemoryHistory(),
            echo=self.lines.append,
            input=pipe,
            output=DummyOutput(),
        )
        self.status: int | None = None
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._main, daemon=True)

    def _main(self) -> None:
        try:
            self.status = asyncio.run(self.repl.run())
        except BaseException as e:  # surfaced by finish()
            self.error = e

    @property
    def text(self) -> str:
        return "\n".join(self.lines)

    def send(self, text: str) -> None:
        self.pipe.send_text(text)

    def wait_for(self, predicate, what: str) -> None:
        deadline = time.monotonic() + TIMEOUT_S
        while not predicate():
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise AssertionError(f"timed out waiting for {what}; printed:\n{self.text}")
            time.sleep(0.01)

    def wait_printed(self, fragment: str) -> None:
        self.wait_for(lambda: fragment in self.text, repr(fragment))

    def wait_line(self, line: str) -> None:
        self.wait_for(lambda: line in self.lines, f"the line {line!r}")

    def wait_typed(self, text: str) -> None:
        """Until the prompt's input reads `text` (completion runs in the background)."""
        buffer = self.repl.prompt.default_buffer
        self.wait_for(lambda: buffer.text == text, f"the input to read {text!r}")

    def finish(self) -> int:
        """Leave with Ctrl-D and return the exit status."""
        self.send("\x04")
        self.thread.join(TIMEOUT_S)
        assert not self.thread.is_alive(), f"the REPL did not leave; printed:\n{self.text}"
        if self.error is not None:
            raise self.error
        return self.status


@contextmanager
def driven(make_session, history=None):
    """`make_session(foreground)` builds the session with the foreground's hooks."""
    with create_pipe_input() as pipe:
        d = Driven(make_session, pipe, history)
        d.thread.start()
        try:
            yield d
        finally:
            if d.thread.is_alive():
                d.foreground.interrupt()
                pipe.close()
                d.thread.join(TIMEOUT_S)


# ---- a stand-in for rclang.Session, over the interpreter and a paced toy arm ---------------------

import numpy as np  # noqa: E402

from rclang.controller import Unreachable  # noqa: E402
from rclang.kinematics import Config, fk, ik_nominal, puma560  # noqa: E402
from rclang.kinematics.puma import PUMA560_HOME_RAD  # noqa: E402
from rclang.lang.errors import Cancelled  # noqa: E402
from rclang.lang.host import MotionHandle, MotionResult  # noqa: E402
from rclang.lang.interpreter import Interpreter  # noqa: E402
from rclang.lang.parser import parse  # noqa: E402
from rclang.lang.scope import RESERVED  # noqa: E402
from rclang.lang.values import Joints, Pose  # noqa: E402
from rclang.params import InMemoryStore  # noqa: E402


class ToyArm:
    """A `MotionHost` (and the controller's identity) whose motions each take `duration_s`, paced by sleeping `pace` wall seconds
    per virtual second in small slices, checking `cancel` between them (as the real host does)."""

    identity = "sim-toy"

    def __init__(self, cancel: threading.Event, pace: float, duration_s: float = 1.0) -> None:
        self.model = puma560()
        self.flange = self.model.with_base_tool(tool=np.eye(4))
        self.cancel, self.pace, self.duration_s = cancel, pace, duration_s
        self.q = PUMA560_HOME_RAD.copy()
        self.t = 0.0
        self.queue: list[tuple[MotionHandle, np.ndarray, str]] = []
        self.results: dict[int, MotionResult] = {}
        self.moving = threading.Event()

    def now(self):
        return self.t

    def joints(self):
        return self.q.copy()

    def t6(self):
        return fk(self.flange, self.q)

    def submit(self, request):
        if request.verb == "movej":
            q = np.asarray(request.joints_rad, dtype=float)
        else:
            sol = ik_nominal(self.flange, request.goal.t6(self.t), request.settings.config_text)
            if not sol.ok:
                raise Unreachable(f"the goal is out of reach ({sol.reason})")
            q = sol.q
        handle = MotionHandle(len(self.results) + len(self.queue) + 1, request.verb, request.span)
        self.queue.append((handle, q, request.verb))
        return handle

    def wait(self, until):
        while self.queue:
            handle, q, verb = self.queue[0]
            self.moving.set()
            end = time.monotonic() + self.pace * self.duration_s
            while time.monotonic() < end:
                if self.cancel.is_set():
                    self.queue.clear()
                    raise Cancelled("the motion was stopped")
                time.sleep(0.005)
            self.queue.pop(0)
            self.moving.clear()
            before = str(Config.of(self.flange, self.q))
            self.q, self.t = q, self.t + self.duration_s
            config = str(Config.of(self.flange, q))
            self.results[handle.id] = MotionResult(
                True, "done", self.t6(), q, config, config != before, self.duration_s, verb
            )

    def result(self, handle):
        self.wait(None)
        return self.results[handle.id]

    def var_changed(self, name):
        return None


class StandInSession:
    """What the REPL needs of a session, over the real interpreter and a `ToyArm`."""

    def __init__(self, foreground, pace: float = 0.0) -> None:
        self.foreground = foreground
        self.pace = pace
        self.store = InMemoryStore()
        self.reset()

    def reset(self):
        self.arm = self.controller = ToyArm(self.foreground.cancel, self.pace)
        self.model = self.arm.model
        self.interpreter = Interpreter(
            self.arm,
            predeclared={"PEG": Pose(self.model.tool), "HOME": Joints(PUMA560_HOME_RAD)},
            output=self.foreground.output,
            cancel=self.foreground.cancel,
        )

    def execute(self, text, *, filename=None, wait=False):
        self.interpreter.execute(parse(text, filename or "<session>"))
        if wait:
            self.wait()

    def wait(self):
        self.arm.wait(None)

    def motion_results(self):
        return tuple(self.arm.results[k] for k in sorted(self.arm.results))

    def names(self):
        return sorted(self.interpreter.globals.visible() | set(RESERVED))

    def state(self):
        from types import SimpleNamespace

        return SimpleNamespace(
            joints_rad=self.arm.q,
            t6=self.arm.t6(),
            tip_mm=fk(self.model, self.arm.q)[:3, 3],
            config=str(Config.of(self.arm.flange, self.arm.q)),
            calibration_version=None,
        )
