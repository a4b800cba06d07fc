"""`rclang repl`'s wiring: the simulated cell with its truth, the parameter store, a `Session` that
reports to the foreground (output, warnings, calibration progress, cancel), the history file and
the loop."""

from __future__ import annotations

import sys

from .app import Repl, run_repl
from .jobs import Foreground
from .prompt import history_path, open_history

__all__ = ["build_session", "start"]


def _echo(line: str) -> None:
    print(line, flush=True)


def _diagnose(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def build_session(
    foreground: Foreground,
    *,
    store,
    truth: str = "hayati1988",
    truth_seed: int | None = None,
    seed: int = 0,
    pace: float = 1.0,
    on_sample=None,
):
    """A `Session` on a simulated cell with that truth, reporting to the foreground: printed lines,
    warnings (a repeat counted, not printed) and calibration progress, and stopping when the
    foreground's cancel is set."""
    from ..api import Session
    from ..sim import SimulatedCell

    return Session(
        filename="<repl>",
        controller=SimulatedCell(truth=truth, truth_seed=truth_seed, seed=seed),
        store=store,
        seed=seed,
        output=foreground.output,
        pace=pace,
        cancel=foreground.cancel,
        on_warning=foreground.repeats,
        on_progress=foreground.progress,
        on_sample=on_sample,
    )


def start(
    *,
    store_dir: str | None,
    truth: str,
    truth_seed: int | None,
    seed: int,
    pace: float,
    history_file: str | None,
) -> int:
    """Run the REPL on a simulated cell until the user leaves (`store_dir` None: the default
    store); the exit status."""
    from ..params import ParameterStore

    interactive = sys.stdin.isatty()
    # piped, stdout carries the results alone (`rclang repl < s.rcl > out`), as `rclang run`'s
    diagnose = None if interactive else _diagnose
    foreground = Foreground(_echo, interactive=interactive, diagnose=diagnose)
    store = ParameterStore(store_dir)
    session = build_session(
        foreground, store=store, truth=truth, truth_seed=truth_seed, seed=seed, pace=pace
    )
    if not interactive:
        return run_repl(Repl(session, foreground, echo=_echo, lines=sys.stdin))
    history = open_history(history_path(history_file), lambda m: print(m, file=sys.stderr))
    return run_repl(Repl(session, foreground, echo=_echo, history=history))
