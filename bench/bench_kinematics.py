"""Kinematics timings: rclang beside roboticstoolbox-python in the same run, as ratios.

    python bench/bench_kinematics.py [--quick] [--cpu]

Prints per-call and batched figures for fk, the Jacobian, `ik_solutions`, `ik_nominal` and
`ik_precise`, with the targets of docs/performance.md. roboticstoolbox columns are left empty when
it is not installed (`pip install .[bench]`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from rclang.kinematics import (
    fk,
    ik_nominal,
    ik_precise,
    ik_solutions,
    jacobian,
    puma560,
    singularity_margins,
)
from rclang.kinematics.puma import PUMA560_HOME_RAD
from rclang.kinematics.transforms import rotz, slerp_rotation

TABLE1 = Path(__file__).resolve().parent.parent / "tests" / "data" / "table1-puma560.json"


def best_seconds(fn, number: int, repeat: int, timer=time.perf_counter) -> float:
    """Best of `repeat` runs of `number` calls, per call (the least disturbed by other load)."""
    return min(timeit.Timer(fn, timer=timer).repeat(number=number, repeat=repeat)) / number


def table1_perturbed(model):
    """Table 1's estimated link errors plus base errors of 1-2 mm / 0.1° and a tip error."""
    names = model.parameter_names()
    x = np.zeros(model.n_parameters)
    for row in json.loads(TABLE1.read_text())["links"]:
        i = row["link"]
        for k, v in row["estimated"].items():
            name = f"{k}{i - 1 if k in ('alpha', 'a', 'beta') else i}"
            x[names.index(name)] = np.radians(v) if k in ("alpha", "beta", "theta") else v
    x[:6] = [1.5, -1.0, 2.0, *np.radians([0.1, -0.08, 0.05])]
    x[-6:] = [0.4, -0.3, 0.2, *np.radians([0.05, 0.02, 0.0])]
    return model.perturb(x)


def random_joints(model, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = model.joint_limits.T
    q = rng.uniform(lo + 0.05, hi - 0.05, size=(3 * n, 6))
    m = singularity_margins(model, q)
    away = (m.wrist >= 0.1) & (m.elbow_rad >= np.radians(5.0)) & (m.shoulder_mm >= 50.0)
    return q[away][:n]


def straight_path(model, n: int) -> np.ndarray:
    """n poses along a 300 mm line over the plate, the peg turning 20° about the world's z."""
    start = fk(model, PUMA560_HOME_RAD)
    s = np.linspace(0.0, 1.0, n)
    p = start[:3, 3] + s[:, None] * np.array([-150.0, 200.0, -150.0])
    R = slerp_rotation(start, start @ rotz(np.radians(20.0)), s)
    T = np.zeros((n, 4, 4))
    T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = R, p, 1.0
    return T


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument(
        "--cpu",
        action="store_true",
        help="time by the process's CPU time (every thread's) instead of the wall clock: on a "
        "shared machine it leaves out the time other processes hold the cores",
    )
    args = parser.parse_args(argv)
    repeat = 3 if args.quick else 7
    timer = time.process_time if args.cpu else time.perf_counter

    puma = puma560()
    cal = table1_perturbed(puma)
    q = random_joints(puma, 10_000, seed=0)
    q1 = q[0]
    T = fk(puma, q)
    Tc = fk(cal, q)
    path = straight_path(cal, 10_000)
    cfg = "righty,above,noflip"
    assert np.all(ik_precise(cal, path, nominal=puma, config=cfg).ok), "the path must be reachable"

    rows = []  # (name, seconds, rtb seconds or None, target text)

    def add(name, fn, number, target, rtb_fn=None, rtb_number=None):
        ours = best_seconds(fn, number, repeat, timer)
        theirs = (
            None if rtb_fn is None else best_seconds(rtb_fn, rtb_number or number, repeat, timer)
        )
        rows.append((name, ours, theirs, target))

    try:
        import roboticstoolbox as rtb

        robot = rtb.models.DH.Puma560()
        q_rtb = np.radians([10.0, 30.0, -150.0, 20.0, -50.0, 30.0])
        T_rtb = robot.fkine(q_rtb)
        Q_rtb = np.tile(q_rtb, (10_000, 1))
    except ImportError:
        robot = None
        print("roboticstoolbox-python is not installed: its columns stay empty", file=sys.stderr)

    def rtb_or_none(make):
        return None if robot is None else make()

    add(
        "fk, one configuration",
        lambda: fk(puma, q1),
        2000,
        "<= 25 us",
        rtb_or_none(lambda: lambda: robot.fkine(q_rtb)),
    )
    add(
        "fk, 10,000 configurations",
        lambda: fk(puma, q),
        10,
        "<= 5 ms",
        rtb_or_none(lambda: lambda: robot.fkine(Q_rtb)),
        2,
    )
    add(
        "jacobian (world), one configuration",
        lambda: jacobian(puma, q1),
        2000,
        "",
        rtb_or_none(lambda: lambda: robot.jacob0(q_rtb)),
    )
    add("jacobian (world), 10,000", lambda: jacobian(puma, q), 10, "")
    add(
        "ik_solutions, one pose, all 8 branches",
        lambda: ik_solutions(puma, T[0]),
        500,
        "<= 0.2 x rtb ikine_a (one branch)",
        rtb_or_none(lambda: lambda: robot.ikine_a(T_rtb, "lun")),
        200,
    )
    add("ik_nominal, one pose, by config", lambda: ik_nominal(puma, T[0], cfg), 500, "")
    add("ik_nominal, 10,000 poses, by config", lambda: ik_nominal(puma, T, cfg), 5, "<= 20 ms")
    add("ik_nominal, 10,000 poses, nearest to near", lambda: ik_nominal(puma, T, near=q), 3, "")
    add(
        "ik_precise, one pose",
        lambda: ik_precise(cal, Tc[0], nominal=puma, near=q1),
        100,
        "<= 0.15 x rtb ikine_LM",
        rtb_or_none(lambda: lambda: robot.ikine_LM(T_rtb, q0=q_rtb + 0.01)),
        50,
    )
    add(
        "ik_precise, 10,000 poses along a path",
        lambda: ik_precise(cal, path, nominal=puma, config=cfg),
        3,
        "<= 50 ms",
    )
    add(
        "ik_precise, 10,000 random poses, near",
        lambda: ik_precise(cal, Tc, nominal=puma, near=q),
        2,
        "",
    )

    print(f"{'wall clock' if not args.cpu else 'CPU time'}, best of {repeat}")
    print(f"{'operation':44} {'rclang':>11} {'rtb':>11} {'ratio':>7}  target")
    for name, ours, theirs, target in rows:
        ratio = "" if theirs is None else f"{ours / theirs:.2f}"
        print(f"{name:44} {_fmt(ours):>11} {_fmt(theirs):>11} {ratio:>7}  {target}")
    return 0


def _fmt(seconds) -> str:
    if seconds is None:
        return ""
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} us"
    return f"{seconds * 1e3:.2f} ms"


if __name__ == "__main__":
    raise SystemExit(main())
