"""`rclang params show | history | diff V1 V2 | use VERSION | export`: the parameter store.

Tables show lengths in mm and angles in degrees; `--json` prints one JSON document with the same
units (`std` null where a parameter was held). Exit 0 on success, 1 for a missing calibration or
version, a held lock or a bad store file (nothing changed), 2 for a usage error.
"""

from __future__ import annotations

import argparse
import sys

from .common import fail_usage, table
from .robot_args import UsageError, add_cell_arguments, given_name, resolve_robot

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    common = argparse.ArgumentParser(add_help=False)
    add_cell_arguments(common, robot=True, seed=False)
    common.add_argument("--json", action="store_true", help="print one JSON document")
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)

    show = sub.add_parser(
        "show", parents=[common], help="a calibration's parameters (default: the current one)"
    )
    show.add_argument(
        "version", nargs="?", type=int, metavar="VERSION", help="default: the current one"
    )
    sub.add_parser("history", parents=[common], help="every calibration of the robot")
    compare = sub.add_parser("diff", parents=[common], help="two calibrations side by side")
    for name in ("v1", "v2"):
        compare.add_argument(
            name,
            type=_version_ref,
            metavar=name.upper(),
            help="a version of the robot, or ROBOT:VERSION for another robot's",
        )
    use = sub.add_parser(
        "use", parents=[common], help="make an earlier calibration current (as a new version)"
    )
    use.add_argument("version", type=int, metavar="VERSION", help="the version to restore")
    export = sub.add_parser(
        "export", parents=[common], help="write a calibration as JSON (lossless) or CSV"
    )
    export.add_argument(
        "version", nargs="?", type=int, metavar="VERSION", help="default: the current one"
    )
    export.add_argument(
        "--format", choices=("json", "csv"), help="default: csv for an --output FILE.csv, else json"
    )
    export.add_argument(
        "--output",
        "-o",
        type=given_name,
        metavar="FILE",
        help="write here instead of stdout (- is stdout)",
    )


def run(args: argparse.Namespace) -> int:
    from ..params import ParameterStore, StoreError

    store = ParameterStore(args.store)
    robot = args.robot
    try:
        named = args.action == "diff" and args.robot is None and args.v1[0] and args.v2[0]
        # A diff of two named robots' versions needs no --robot.
        robot = args.v2[0] if named else resolve_robot(args, store.identities())
        return _ACTIONS[args.action](args, store, robot)
    except UsageError as e:
        return fail_usage(f"params {args.action}", e, json=args.json, robot=robot)
    except (StoreError, _OutputFailed) as e:
        message = str(e)
        if args.json:
            _print_json({"ok": False, "error": message, "robot": robot})
        else:
            print(f"rclang params {args.action}: {message}", file=sys.stderr)
        return 1


class _OutputFailed(Exception):
    """The output file cannot be written (nothing in the store changed)."""


# ----- the actions ------------------------------------------------------------------------------


def _calibration(store, robot: str, version: int | None):
    if version is not None:
        return store.get(robot, version)
    cal = store.current(robot)
    if cal is None:
        raise _no_calibration(store, robot)
    return cal


def _no_calibration(store, robot: str):
    """The error for a robot the store has no calibration of, saying what would give one."""
    from ..params import StoreError

    others = sorted(set(store.identities()) - {robot})
    if others:
        advice = (
            f"the store holds calibrations of {', '.join(others)} only: choose one with --robot"
        )
    else:
        advice = "`rclang calibrate` with the same --store makes one"
    return StoreError(f"{store.where(robot)}: no calibration of robot {robot!r} yet; {advice}")


def _show(args, store, robot: str) -> int:
    cal = _calibration(store, robot, args.version)
    current = store.current(robot)
    summary = _summary(cal, current.version)
    if args.json:
        _print_json(
            {
                "ok": True,
                **summary,
                "store": store.where(robot),
                "tool": cal.tool.tolist(),
                "parameters": _parameters(cal),
                "unidentifiable": cal.info.get("unidentifiable", []),
                "warnings": cal.info.get("warnings", []),
            }
        )
        return 0
    state = "current" if summary["current"] else f"current is {current.version}"
    lines = [
        f"robot {robot}, calibration version {cal.version} ({state}), {cal.created}",
        f"store {store.where(robot)}",
    ]
    if summary["restored_from"] is not None:
        lines.append(f"a copy of version {summary['restored_from']}")
    lines.append(_fit_line(summary))
    lines.append(f"probe tool {_pose_text(cal.tool)}")
    lines.extend(f"warning: {w}" for w in cal.info.get("warnings", []))
    lines.append("")
    rows = [
        (
            p["name"],
            _number(p["estimate"]),
            "held" if p["std"] is None else f"± {_number(p['std'], sign=False)}",
            p["unit"],
            _held_note(p),
        )
        for p in _parameters(cal)
    ]
    lines += table(("parameter", "estimate", "std", "unit", ""), rows, "<>><<")
    print("\n".join(lines))
    return 0


def _history(args, store, robot: str) -> int:
    from ..lang.values import plural

    history = store.history(robot)
    if not history:
        raise _no_calibration(store, robot)
    summaries = [_summary(c, history[-1].version) for c in history]
    if args.json:
        _print_json(
            {
                "ok": True,
                "robot": robot,
                "store": store.where(robot),
                "current": history[-1].version,
                "calibrations": summaries,
            }
        )
        return 0
    rows = [
        (
            ("* " if s["current"] else "") + str(s["version"]),
            s["created"],
            str(s["measurement_count"]),
            _optional(s["sigma_mm"]),
            _optional(s["fit_rms_mm"]),
            "" if s["restored_from"] is None else f"copy of {s['restored_from']}",
        )
        for s in summaries
    ]
    lines = [f"robot {robot}: {plural(len(history), 'calibration')} in {store.where(robot)}", ""]
    lines += table(("version", "created", "points", "sigma_mm", "fit_rms_mm", ""), rows, "><>>><")
    print("\n".join(lines))
    return 0


def _version_ref(text: str) -> tuple[str | None, int]:
    """`3` (the robot's version 3) or `sim-random-1:3` (another robot's)."""
    from ..params import StoreError
    from ..params.store import check_identity

    robot, _, version = text.rpartition(":")
    try:
        return (check_identity(robot) if robot else None), int(version)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected VERSION or ROBOT:VERSION, got {text!r}"
        ) from None
    except StoreError as e:  # it could never name a store file, as --robot's
        raise argparse.ArgumentTypeError(str(e)) from None


def _diff(args, store, robot: str) -> int:
    import numpy as np

    from ..params import diff

    (robot_a, v1), (robot_b, v2) = args.v1, args.v2
    robot_a, robot_b = robot_a or robot, robot_b or robot
    a, b = store.get(robot_a, v1), store.get(robot_b, v2)
    d = diff(a, b)
    scale = np.where(d.is_angle, 180.0 / np.pi, 1.0)
    params = [
        {
            "name": name,
            "unit": "deg" if angle else "mm",
            "a": _finite_or_none(d.a[k] * scale[k]),
            "b": _finite_or_none(d.b[k] * scale[k]),
            "delta": _finite_or_none(d.delta[k] * scale[k]),
            "std_a": _finite_or_none(d.std_a[k] * scale[k]),
            "std_b": _finite_or_none(d.std_b[k] * scale[k]),
            "changed": bool(d.changed[k]),
        }
        for k, (name, angle) in enumerate(zip(d.names, d.is_angle, strict=True))
    ]
    if args.json:
        _print_json(
            {
                "ok": True,
                "robot": robot_b,
                "a": v1,
                "b": v2,
                "robot_a": robot_a,
                "robot_b": robot_b,
                "nominal_changed": d.nominal_changed,
                "tool_changed": d.tool_changed,
                "sigma_a_mm": _finite_or_none(d.sigma_a_mm),
                "sigma_b_mm": _finite_or_none(d.sigma_b_mm),
                "parameters": params,
            }
        )
        return 0
    lines = [
        f"robot {robot_b}: version {v2} against version {v1}"
        if robot_a == robot_b
        else f"robot {robot_b} version {v2} against robot {robot_a} version {v1}"
    ]
    if d.nominal_changed:
        lines.append("the nominal models differ")
    if d.tool_changed:
        lines.append(f"the probe tool differs: {_pose_text(a.tool)} -> {_pose_text(b.tool)}")
    lines.append(f"noise sigma {_optional(d.sigma_a_mm)} -> {_optional(d.sigma_b_mm)} mm")
    lines.append(f"{int(d.changed.sum())} of {len(d.names)} parameters changed")
    lines.append("")
    rows = [
        (
            p["name"],
            _number(p["a"]),
            _number(p["b"]),
            _number(p["delta"]) if p["changed"] else "",
            p["unit"],
        )
        for p in params
    ]
    heads = (f"v{v1}", f"v{v2}") if robot_a == robot_b else (f"{robot_a}:{v1}", f"{robot_b}:{v2}")
    lines += table(("parameter", *heads, "change", "unit"), rows, "<>>><")
    print("\n".join(lines))
    return 0


def _use(args, store, robot: str) -> int:
    version = store.use(robot, args.version)
    if args.json:
        _print_json(
            {
                "ok": True,
                "robot": robot,
                "version": version,
                "restored_from": args.version,
                "store": store.where(robot),
            }
        )
    else:
        print(
            f"robot {robot}: version {args.version} is current again, as version {version} "
            f"({store.where(robot)})"
        )
    return 0


def _export(args, store, robot: str) -> int:
    """The calibration on stdout, or written to `--output`; then `--json` prints what was
    written as the one document on stdout."""
    to_stdout = args.output in (None, "-")
    if args.json and args.format == "csv" and to_stdout:
        raise UsageError("--json and --format csv contradict each other (without --output)")
    cal = _calibration(store, robot, args.version)
    form = args.format or (
        "csv" if not to_stdout and args.output.lower().endswith(".csv") else "json"
    )
    text = _csv(cal) if form == "csv" else _json_export(cal)
    if to_stdout:
        sys.stdout.write(text)
        return 0
    from ..calibration.files import replacing

    try:
        with replacing(args.output) as (f, _):
            f.write(text)
    except OSError as e:
        raise _OutputFailed(f"cannot write {args.output}: {e.strerror}") from None
    if args.json:
        _print_json(
            {
                "ok": True,
                "robot": robot,
                "version": cal.version,
                "format": form,
                "written": args.output,
                "store": store.where(robot),
            }
        )
    return 0


_ACTIONS = {"show": _show, "history": _history, "diff": _diff, "use": _use, "export": _export}


# ----- formats ----------------------------------------------------------------------------------


def _json_export(cal) -> str:
    from ..params.codec import encode_calibration
    from ..params.store import SCHEMA, SCHEMA_VERSION, UNITS, dumps_document

    return dumps_document(
        {
            "schema": SCHEMA,
            "schema_version": SCHEMA_VERSION,
            "units": UNITS,
            "robot": cal.robot,
            "calibration": encode_calibration(cal),
        }
    )


def _csv(cal) -> str:
    import csv
    import io

    out = io.StringIO()
    out.write(f"# robot: {cal.robot}\n# version: {cal.version}\n# created: {cal.created}\n")
    out.write("# lengths in mm, angles in deg; std empty where the parameter was held\n")
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["name", "unit", "estimate", "std", "identifiable", "dependent_on"])
    for p in _parameters(cal):
        writer.writerow(
            [
                p["name"],
                p["unit"],
                repr(p["estimate"]),
                "" if p["std"] is None else repr(p["std"]),
                "true" if p["identifiable"] else "false",
                " ".join(p.get("dependent_on", [])),
            ]
        )
    return out.getvalue()


def _parameters(cal) -> list[dict]:
    """Per parameter: estimate and std in mm or deg, std None when held, and what it depends on."""
    import numpy as np

    scale = np.where(cal.nominal.parameter_is_angle(), 180.0 / np.pi, 1.0)
    depends = {
        u["name"]: list(u.get("dependent_on", []))
        for u in cal.info.get("unidentifiable", [])
        if isinstance(u, dict) and "name" in u
    }
    rows = []
    for name, angle, e, s, ok in zip(
        cal.nominal.parameter_names(),
        cal.nominal.parameter_is_angle(),
        cal.errors * scale,
        cal.std * scale,
        cal.identifiable,
        strict=True,
    ):
        row = {
            "name": name,
            "estimate": float(e),
            "std": _finite_or_none(s) if ok else None,
            "unit": "deg" if angle else "mm",
            "identifiable": bool(ok),
        }
        if name in depends:
            row["dependent_on"] = depends[name]
        rows.append(row)
    return rows


def _summary(cal, current_version: int) -> dict:
    from ..params import fit_rms_mm

    rms_xyz = fit_rms_mm(cal, axis=0)
    return {
        "robot": cal.robot,
        "version": cal.version,
        "current": cal.version == current_version,
        "created": cal.created,
        "restored_from": cal.info.get("restored_from"),
        "measurement_count": 0 if cal.measurements is None else len(cal.measurements),
        "sigma_mm": _finite_or_none(cal.sigma_mm),
        "sigma_expected_mm": _assumed_noise(cal.info),
        "fit_rms_mm": fit_rms_mm(cal),
        "fit_rms_xyz_mm": None if rms_xyz is None else rms_xyz.tolist(),
    }


def _assumed_noise(info: dict) -> float | None:
    """The noise the fit assumed, mm, where the calibration recorded it (older ones did not)."""
    x = info.get("sigma_expected_mm")
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return None
    return _finite_or_none(x)


def _fit_line(s: dict) -> str:
    text = f"{s['measurement_count']} measurements, noise sigma {_optional(s['sigma_mm'])} mm"
    if s["sigma_expected_mm"] is not None:
        text += f" ({s['sigma_expected_mm']:.3g} assumed)"
    if s["fit_rms_mm"] is not None:
        x, y, z = s["fit_rms_xyz_mm"]
        text += f", fit RMS {s['fit_rms_mm']:.4f} mm (x {x:.4f}, y {y:.4f}, z {z:.4f})"
    return text


def _held_note(p: dict) -> str:
    if p["identifiable"] or not p.get("dependent_on"):
        return ""
    return "depends on " + ", ".join(p["dependent_on"])


def _pose_text(T) -> str:
    import numpy as np

    from ..kinematics.transforms import rpy_from_rotation
    from ..lang.values import fixed

    xyz = ", ".join(fixed(c) for c in T[:3, 3])
    rpy = ", ".join(fixed(a) for a in np.degrees(rpy_from_rotation(T)))
    return f"xyz ({xyz}) mm, rpy ({rpy}) deg"


def _finite_or_none(x) -> float | None:
    import math

    x = float(x)
    return x if math.isfinite(x) else None


def _number(x, *, sign: bool = True) -> str:
    from ..lang.values import fixed

    if x is None:
        return "-"
    return fixed(x, 4, sign=sign)


def _optional(x) -> str:
    return "-" if x is None else f"{x:.4f}"


def _print_json(doc: dict) -> None:
    from ..params.store import dumps_document

    sys.stdout.write(dumps_document(doc))
