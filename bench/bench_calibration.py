"""Identification timing (50 and 5,000 measurements) beside pybotics, a Monte Carlo over seeds on
synthetic sets, the whole `rclang calibrate` command, and a Monte Carlo end to end through the
simulated probe (touches, seating, the instrument).

    python bench/bench_calibration.py [--seeds 20] [--no-peer] [--no-monte-carlo]
        [--e2e-seeds 10] [--no-e2e]

Targets (2-core machine, H batched): 50 measurements <= 30 ms, 5,000 <= 2 s; the command <= 3 s
wall. The end-to-end figures are scored against the simulator's hidden truth (`true_model`, the
test-only entry point: this bench is a measurement, like the tests).
pybotics (if installed) fits the same kind of problem, its own way: scipy's Levenberg-Marquardt
over a masked parameter vector with per-pose Python forward kinematics, on Table 1's PUMA with a
comparable set of 25 free parameters. Like the `rclang` command, the bench runs OpenBLAS on one
thread unless OPENBLAS_NUM_THREADS says otherwise (docs/performance.md says why); both libraries
are timed that way.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

# Before numpy loads, as the command does.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from timing import best_of

from rclang.calibration import identify
from rclang.calibration.synthetic import (
    random_errors,
    random_joints,
    synthetic_measurements,
)
from rclang.kinematics import puma560
from rclang.kinematics.puma import PUMA560_BASE, PUMA560_PEG, PUMA560_ROWS

TARGETS_S = {50: 0.030, 5000: 2.0}
COMMAND_TARGET_S = 3.0


def bench_identify(sizes=(50, 500, 5000)) -> dict[int, float]:
    nominal = puma560()
    rng = np.random.default_rng(0)
    true = nominal.perturb(random_errors(nominal, rng))
    out = {}
    for n in sizes:
        meas = synthetic_measurements(true, random_joints(nominal, n, rng), rng)
        identify(nominal, meas)  # warm: scipy.stats import, caches
        out[n] = best_of(lambda m=meas: identify(nominal, m), 5 if n <= 500 else 2)
    return out


def bench_pybotics(sizes=(50, 500)) -> dict[int, tuple[float, int, float]] | None:
    try:
        from pybotics.optimization import OptimizationHandler, optimize_accuracy
        from pybotics.robot import Robot
        from pybotics.tool import Tool
    except ImportError:
        return None
    from scipy.optimize import least_squares

    mdh = np.array(
        [[np.radians(r["alpha"]), r["a"], np.radians(r["theta"]), r["d"]] for r in PUMA560_ROWS]
    )
    rng = np.random.default_rng(0)
    out = {}
    for n in sizes:
        true = Robot.from_parameters(mdh + rng.normal(0, [1e-3, 0.5, 1e-3, 0.5], mdh.shape))
        true.world_frame = PUMA560_BASE.copy()
        true.tool = Tool(matrix=PUMA560_PEG.copy())
        q = random_joints(puma560(), n, rng)
        tips = np.array([true.fk(qi)[:3, 3] for qi in q]) + rng.normal(0, 0.1, (n, 3))
        nominal = Robot.from_parameters(mdh.copy())
        nominal.world_frame = PUMA560_BASE.copy()
        nominal.tool = Tool(matrix=PUMA560_PEG.copy())
        # 25 free: links 2-6 without d3, theta5, alpha5, theta6, d6; tool xyz; world all six.
        kc = np.ones((6, 4), dtype=bool)
        kc[0] = False
        kc[2, 3] = kc[4, 2] = kc[5, 0] = kc[5, 2] = kc[5, 3] = False
        handler = OptimizationHandler(
            robot=nominal,
            kinematic_chain_mask=kc.ravel().tolist(),
            tool_mask=[True, True, True, False, False, False],
            world_mask=[True] * 6,
        )
        x0 = handler.generate_optimization_vector()
        t = time.perf_counter()
        res = least_squares(optimize_accuracy, x0, args=(handler, q, tips), method="lm")
        out[n] = (time.perf_counter() - t, res.nfev, float(np.sqrt(np.mean(res.fun**2))))
    return out


def monte_carlo(seeds: int, truth: str) -> list | None:
    """Plate designs over all 8 configurations with tilted pegs, one synthetic calibration a seed."""
    import rclang.kinematics as kin

    if not hasattr(kin, "ik_nominal"):
        return None
    from rclang.calibration.design import plan_design
    from rclang.calibration.synthetic import calibration_trial, plate_mark_frames
    from rclang.calibration.validate import workspace_joints

    nominal = puma560()
    frames, ids = plate_mark_frames()
    W = workspace_joints(nominal)
    out = []
    for seed in range(seeds):
        truth_seed = seed if truth == "per-seed" else 0
        true = nominal.perturb(random_errors(nominal, np.random.default_rng(truth_seed)))
        design = plan_design(nominal, frames, ids, 50, seed=seed)
        out.append(calibration_trial(nominal, true, design, W, np.random.default_rng(1000 + seed)))
    return out


def _report_monte_carlo(trials, label: str) -> None:
    def col(name):
        return np.array([getattr(t, name) for t in trials])

    ratio = col("heldout_rms_mm") / col("heldout_predicted_rms_mm")
    ws = col("workspace_rms_mm")
    print(f"Monte Carlo, {len(trials)} seeds, {label} (50 points, 0.1 mm noise):")
    for name, values in [
        ("condition number", col("condition_number")),
        ("nominal held-out RMS mm", col("nominal_heldout_rms_mm")),
        ("nominal held-out max mm", col("nominal_heldout_max_mm")),
        ("held-out RMS mm", col("heldout_rms_mm")),
        ("held-out max mm", col("heldout_max_mm")),
        ("held-out predicted RMS mm", col("heldout_predicted_rms_mm")),
        ("held-out actual/predicted", ratio),
        ("workspace RMS mm", ws),
        ("workspace predicted RMS mm", col("workspace_predicted_rms_mm")),
    ]:
        q = np.percentile(values, [0, 50, 95, 100])
        print(f"  {name:28s} min {q[0]:7.3f}  median {q[1]:7.3f}  p95 {q[2]:7.3f}  max {q[3]:7.3f}")
    print(
        f"  seeds with held-out RMS <= 0.10 and max <= 0.30 mm: "
        f"{np.mean((col('heldout_rms_mm') <= 0.1) & (col('heldout_max_mm') <= 0.3)):.0%}; "
        f"workspace RMS <= 0.8 mm: {np.mean(ws <= 0.8):.0%}; ratio within 2x: "
        f"{np.mean(ratio <= 2.0):.0%}"
    )


def bench_command(repeat: int = 3) -> list[float]:
    """Wall time of `python -m rclang calibrate --json` (a fresh process, a fresh store)."""
    import subprocess
    import tempfile

    root = Path(__file__).resolve().parent.parent
    times = []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as store:
            t = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "rclang", "calibrate", "--store", store, "--json"],
                cwd=root,
                check=True,
                capture_output=True,
            )
            times.append(time.perf_counter() - t)
    return times


def end_to_end(seeds: int, truth: str) -> list[dict]:
    """`calibrate_cell` on the simulated cell per seed (truth random: truth seed = seed), scored
    against the hidden truth over CELL.md's workspace set."""
    from rclang.api.calibrate import calibrate_cell
    from rclang.calibration.validate import workspace_joints
    from rclang.kinematics import fk
    from rclang.params import InMemoryStore
    from rclang.sim import SimulatedCell, true_model

    nominal = puma560()
    W = workspace_joints(nominal)
    out = []
    for seed in range(seeds):
        truth_seed = seed if truth == "random" else None
        cell = SimulatedCell(truth, truth_seed, seed=seed)
        t = time.perf_counter()
        run = calibrate_cell(cell, InMemoryStore(), seed=seed)
        wall = time.perf_counter() - t
        r = run.report
        if not r.ok:
            out.append({"ok": False, "error": r.error})
            continue
        true = true_model(truth, truth_seed)
        e = fk(run.calibration.model, W)[:, :3, 3] - fk(true, W)[:, :3, 3]
        v = r.validation
        out.append(
            {
                "ok": True,
                "points used": r.points_used,
                "condition number": r.condition_number,
                "nominal RMS mm": v.nominal_rms_mm,
                "nominal max mm": v.nominal_max_mm,
                "precise RMS mm": v.precise_rms_mm,
                "precise max mm": v.precise_max_mm,
                "precise / predicted": v.precise_rms_mm / v.predicted_rms_mm,
                "workspace RMS mm": float(np.sqrt(np.mean(np.sum(e**2, axis=1)))),
                "workspace predicted mm": v.predicted_workspace_rms_mm,
                "seconds": wall,
            }
        )
    return out


def _report_end_to_end(rows: list[dict], label: str) -> None:
    good = [r for r in rows if r["ok"]]
    print(f"end to end through the simulated probe, {len(rows)} seeds, {label}:")
    for r in rows:
        if not r["ok"]:
            print(f"  refused: {r['error']}")
    for name in good[0]:
        if name == "ok":
            continue
        q = np.percentile([r[name] for r in good], [0, 50, 95, 100])
        print(f"  {name:24s} min {q[0]:7.3f}  median {q[1]:7.3f}  p95 {q[2]:7.3f}  max {q[3]:7.3f}")

    def share(test):
        return np.mean([test(r) for r in good])

    print(
        f"  seeds with precise RMS <= 0.10 and max <= 0.30 mm: "
        f"{share(lambda r: r['precise RMS mm'] <= 0.1 and r['precise max mm'] <= 0.3):.0%}; "
        f"workspace RMS <= 0.8 mm: {share(lambda r: r['workspace RMS mm'] <= 0.8):.0%}; "
        f"within 2x of predicted: {share(lambda r: r['precise / predicted'] <= 2.0):.0%}"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--no-monte-carlo", action="store_true")
    ap.add_argument("--e2e-seeds", type=int, default=10)
    ap.add_argument("--no-e2e", action="store_true")
    args = ap.parse_args(argv)
    ours = bench_identify()
    print("identification (Gauss-Newton to convergence, 25 identifiable of 37, batched H)")
    for n, s in ours.items():
        target = TARGETS_S.get(n)
        note = ""
        if target is not None:
            verdict = "ok" if s <= target else "OVER TARGET"
            note = f"  (target <= {1000 * target:.0f} ms, {verdict})"
        print(f"  rclang     {n:5d} measurements: {1000 * s:8.1f} ms{note}")
    peer = None if args.no_peer else bench_pybotics()
    if peer is None:
        print("  pybotics   not installed: absolute figures only")
    else:
        for n, (s, nfev, rms) in peer.items():
            print(
                f"  pybotics   {n:5d} measurements: {1000 * s:8.1f} ms  (scipy LM, 25 free, "
                f"{nfev} evaluations, fit RMS {rms:.3f} mm, {s / ours[n]:.0f}x rclang's)"
            )
    if not args.no_monte_carlo:
        for truth, label in [("per-seed", "random truth per seed"), ("fixed", "one random truth")]:
            trials = monte_carlo(args.seeds, truth)
            if trials is None:
                print("Monte Carlo: needs kinematics.ik_nominal (the closed-form IK)")
                break
            _report_monte_carlo(trials, label)
    times = bench_command()
    verdict = "ok" if np.median(times) <= COMMAND_TARGET_S else "OVER TARGET"
    print(
        f"rclang calibrate (whole command, fresh process, default truth, 50 points): "
        f"best {min(times):.2f} s, median {np.median(times):.2f} s "
        f"(target <= {COMMAND_TARGET_S:g} s, {verdict})"
    )
    if not args.no_e2e:
        for truth, label in [("random", "random truth per seed"), ("hayati1988", "default truth")]:
            _report_end_to_end(end_to_end(args.e2e_seeds, truth), label)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
