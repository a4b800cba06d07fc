"""Identification timing (50 and 5,000 measurements) beside pybotics, and a Monte Carlo over seeds.

    /work/venv/bin/python bench/bench_calibration.py [--seeds 20] [--no-peer] [--no-monte-carlo]

Targets (2-core machine, H batched): 50 measurements <= 30 ms, 5,000 <= 2 s.
pybotics (if installed) fits the same kind of problem, its own way: scipy's Levenberg-Marquardt
over a masked parameter vector with per-pose Python forward kinematics, on Table 1's PUMA with a
comparable set of 25 free parameters.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from rclang.calibration import identify
from rclang.calibration.synthetic import (
    random_errors,
    random_joints,
    synthetic_measurements,
)
from rclang.kinematics import puma560
from rclang.kinematics.puma import PUMA560_BASE, PUMA560_PEG, PUMA560_ROWS

TARGETS_S = {50: 0.030, 5000: 2.0}


def _best_of(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def bench_identify(sizes=(50, 500, 5000)) -> dict[int, float]:
    nominal = puma560()
    rng = np.random.default_rng(0)
    true = nominal.perturb(random_errors(nominal, rng))
    out = {}
    for n in sizes:
        meas = synthetic_measurements(true, random_joints(nominal, n, rng), rng)
        identify(nominal, meas)  # warm: scipy.stats import, caches
        out[n] = _best_of(lambda m=meas: identify(nominal, m), 5 if n <= 500 else 2)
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--no-monte-carlo", action="store_true")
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
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
