"""The REPL's `:` helpers: `:help`, `:where`, `:show`, `:explain`, `:params`, `:load`, `:reset`,
`:quit`. Each takes the REPL and the rest of the line and returns whether the REPL goes on."""

from __future__ import annotations

import textwrap
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from ..kinematics import CalibrationSourceError
from ..lang.errors import MotionFailed, RclError, did_you_mean
from ..lang.interpreter import RESULT_FIELDS, PosValue
from ..lang.library import BUILTINS
from ..lang.parser import UNITS_HINT
from ..lang.values import Pose, plural, show
from ..params.store import fit_rms_mm
from .complete import language_words
from .describe import explain_text, failure_text, solutions_text, value_text, where_text
from .lookup import evaluate_name, goal_t6, last_result, name_values
from .protocol import ReplSession

__all__ = ["HELPERS", "HELP_TOPICS", "Helper", "run_helper"]


class ReplContext(Protocol):
    """What a helper uses of the REPL."""

    session: ReplSession
    echo: Callable[[str], None]
    motion_failure: MotionFailed | None
    refused: RclError | None

    def report_error(self, text: str) -> None: ...

    async def run_source(self, text: str, filename: str, label: str) -> None: ...


@dataclass(frozen=True)
class Helper:
    usage: str
    summary: str
    run: Callable[[ReplContext, str], Awaitable[bool]]
    #: What its argument completes from: "names", "topics", "path" or "" (no argument).
    argument: str = ""


async def _help(repl: ReplContext, arg: str) -> bool:
    topic = arg.strip().lstrip(":")
    if not topic:
        repl.echo(_overview())
    elif topic in HELP_TOPICS:
        repl.echo(HELP_TOPICS[topic]())
    elif f":{topic}" in HELPERS:
        helper = HELPERS[f":{topic}"]
        repl.echo(f"{helper.usage}\n    {helper.summary}")
    else:
        near = did_you_mean(topic, [*HELP_TOPICS, *(h[1:] for h in HELPERS)])
        hint = f" ({near})" if near else ""
        repl.report_error(f"no help on `{topic}`{hint}; topics: {', '.join(HELP_TOPICS)}")
    return True


async def _where(repl: ReplContext, arg: str) -> bool:
    repl.echo(where_text(repl.session.state()))
    return True


async def _show(repl: ReplContext, arg: str) -> bool:
    name = arg.strip()
    names = name_values(repl.session)
    if not name:
        repl.report_error("usage: :show NAME (a pose, a position or any other value)")
        return True
    if name not in names and not name.isidentifier():
        repl.report_error(f"`:show` takes a name; type `{name}` on its own to see its value")
        return True
    if name not in names:
        near = did_you_mean(name, names)
        repl.report_error(f"unknown name `{name}`" + (f"; {near}" if near else ""))
        return True
    try:
        value = names[name] if names[name] is not None else evaluate_name(repl.session, name)
        if isinstance(value, Pose | PosValue):
            t6 = goal_t6(repl.session, name)
            if isinstance(value, Pose) and name != "T6":
                repl.echo(f"{name} = {show(value)}")
            repl.echo(solutions_text(repl.session.model, t6, name))
        else:
            repl.echo(f"{name} = {value_text(value)}")
    except RclError as e:
        repl.report_error(e.format())
    return True


async def _explain(repl: ReplContext, arg: str) -> bool:
    if repl.refused is not None:
        repl.echo(
            f"the last input was refused before it ran, so nothing moved ({repl.refused.message});"
            " the last motion that ran:"
        )
    if repl.motion_failure is not None:
        repl.echo(failure_text(repl.motion_failure, repl.session.state()))
    else:
        repl.echo(explain_text(last_result(repl.session)))
    return True


async def _params(repl: ReplContext, arg: str) -> bool:
    repl.echo(params_text(repl.session.store, repl.session.controller.identity))
    return True


async def _load(repl: ReplContext, arg: str) -> bool:
    path = Path(arg.strip()).expanduser()
    if not arg.strip():
        repl.report_error("usage: :load FILE")
        return True
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte order mark is not the program's
    except (OSError, UnicodeDecodeError) as e:
        repl.report_error(f"cannot read {path}: {getattr(e, 'strerror', None) or e}")
        return True
    await repl.run_source(text, str(path), f"load {path.name}")
    return True


async def _reset(repl: ReplContext, arg: str) -> bool:
    repl.session.reset()
    repl.echo("reset: your names, settings and queued motions are gone; the arm stays where it is")
    return True


async def _quit(repl: ReplContext, arg: str) -> bool:
    return False


HELPERS: dict[str, Helper] = {
    ":help": Helper(
        ":help [TOPIC]", "this overview, or help on a topic or helper", _help, "topics"
    ),
    ":where": Helper(":where", "joints, T6, the tool tip, the configuration", _where),
    ":show": Helper(
        ":show NAME",
        "a value; for a goal its 8 IK solutions with joint-limit margins",
        _show,
        "names",
    ),
    ":explain": Helper(
        ":explain", "why the last motion ended, its configuration, nominal vs precise", _explain
    ),
    ":params": Helper(":params", "the parameter store's calibrations of this robot", _params),
    ":load": Helper(":load FILE", "run a file into this session", _load, "path"),
    ":reset": Helper(":reset", "forget your names, settings and queued motions", _reset),
    ":quit": Helper(":quit", "leave (as Ctrl-D does)", _quit),
}


async def run_helper(repl: ReplContext, line: str) -> bool:
    """Run one `:` line; False when the REPL should end."""
    command, _, arg = line.strip().partition(" ")
    helper = HELPERS.get(command)
    if helper is None:
        near = did_you_mean(command, HELPERS)
        hint = f"; {near}" if near else ""
        repl.report_error(f"unknown helper `{command}`{hint} (:help lists them)")
        return True
    if arg.strip() and not helper.argument:
        # `:reset x` must not forget every name when only `x` was meant
        repl.report_error(f"{command} takes no argument: {helper.usage} ({helper.summary})")
        return True
    return await helper.run(repl, arg)


# ---- texts ---------------------------------------------------------------------------------------

_KEYS = """\
Enter       run the input when it is complete; inside a block (proc, if, while, for, try)
            it opens the next line under the continuation prompt `...`
Tab         complete keywords, names in scope, fields after `name.` and helpers
Up / Down   history (kept between sessions); Ctrl-R searches it
Ctrl-C      at the prompt: clear the input; while a statement runs: stop it (the motion, the
            loop or the program) and keep the session
Ctrl-D      on an empty line: leave; inside an open block: abandon the block (Up brings it
            back)"""

_MOTION = """\
move P                nominal inverse kinematics to pose or position P (waits in the REPL)
pmove P [tol 0.01 mm] precision move through the current calibration
movej (180, -120, 0, 0, -45, 0)   joint target in degrees
depart 50 mm          back along the tool's z
move P until force z < -5 N, travel > 25 mm   guarded: the first condition ends it
settings (sticky, or on one statement): mode joint|cartesian, speed 50 mm/s, transition 100 ms,
config righty, above, noflip (or auto), tool NAME
r = move P            keeps the result; `last` is the last motion's result; :explain tells why
                      it ended"""


def _overview() -> str:
    width = max(len(h.usage) for h in HELPERS.values())
    lines = ["Type rclang statements; a block runs when its `end` is entered.", "", "helpers:"]
    lines += [f"  {h.usage:<{width}}  {h.summary}" for h in HELPERS.values()]
    lines += ["", "keys:", textwrap.indent(_KEYS, "  "), ""]
    lines.append(f"more: :help {' | '.join(HELP_TOPICS)} | :help HELPER")
    return "\n".join(lines)


def _functions() -> str:
    """The language's builtins, each with what its arguments take and what it gives."""
    rows = [
        (" | ".join(f"{b.name}({', '.join(sig)})" for sig in b.signatures), b.doc)
        for b in BUILTINS.values()
    ]
    width = max(len(usage) for usage, _ in rows)
    lines = [f"{usage:<{width}}  {doc}" for usage, doc in rows]
    # docs/ comes with the source, not with an installed wheel: say so, not only the path
    return "\n".join(
        [
            *lines,
            "and the cell's mark(i, j); the language reference (docs/language.md in the "
            "source) has them all",
        ]
    )


def _words() -> str:
    return textwrap.fill(" ".join(sorted(language_words())), 96)


HELP_TOPICS: dict[str, Callable[[], str]] = {
    "functions": _functions,
    "keys": lambda: _KEYS,
    "motion": lambda: _MOTION,
    "results": lambda: "a motion result's fields: " + ", ".join(RESULT_FIELDS),
    "units": lambda: (
        UNITS_HINT + "; a bare number is mm in a length slot, degrees in an angle slot, seconds"
        " in a time slot, mm/s (a second one deg/s) in `speed`, N and Nm in force and torque guards"
    ),
    "words": _words,
}


def params_text(store, identity: str) -> str:
    """`:params`: where the store is and the robot's calibrations, the current one marked."""
    try:
        history = store.history(identity)
        current = store.current(identity)
    except CalibrationSourceError as e:
        return f"parameter store: {e}"
    where = store.where(identity)
    if not history:
        return (
            f"robot {identity}: no calibration yet ({where})\n"
            "`calibrate using PEG on PLATE points 50` makes one; `pmove` needs it"
        )
    lines = [f"robot {identity}: {plural(len(history), 'calibration')} in {where}"]
    for cal in history:
        mark = "*" if current is not None and cal.version == current.version else " "
        count = 0 if cal.measurements is None else len(cal.measurements)
        rms = fit_rms_mm(cal)
        fit = "" if rms is None else f", fit RMS {rms:.4f} mm"
        lines.append(
            f" {mark} v{cal.version}  {cal.created}  {plural(count, 'point')}, "
            f"noise sigma {cal.sigma_mm:.4f} mm{fit}"
        )
    lines.append(" * current: `pmove` uses it; `rclang params` shows the parameters")
    return "\n".join(lines)
