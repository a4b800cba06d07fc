"""The robust fit among few points: how often it finds every bad touch, how often it rejects a
good one, and what a fit costs, on the pose design's touches with 0.1 mm of noise.

    python bench/bench_robust.py [--seeds 30] [--clean-seeds 300] [--sizes 20 50]
        [--poses design|random]

For each design size N and k bad touches (each off by 1 to 5 mm in a random direction, as a
mis-seated peg is), over the seeds (a random truth, noise and choice of bad touches each):
`all found` is the share of fits that rejected every bad touch, `good rejected` the share that
rejected at least one good touch (and the good touches rejected per good touch fitted), `refused`
the share the misfit rule still refuses, and `ms` the mean time of one `identify(robust=True)`.
k = 0 runs over `--clean-seeds`, so its rate can be set beside the 6.3e-5 a point the outlier
test's 4 sigma on one axis allows.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from rclang.api.calibrate import judge
from rclang.calibration import CalibrationRefused, identify
from rclang.calibration.design import plan_design
from rclang.calibration.synthetic import (
    plate_mark_frames,
    random_errors,
    random_joints,
    synthetic_measurements,
)
from rclang.kinematics import Measurements, puma560

NOMINAL = puma560()


@dataclass(frozen=True)
class Poses:
    """Joints drawn uniformly within the limits, with no marks: the fit's hardest leverage."""

    q: np.ndarray
    marks: None = None


def mis_seated(meas: Measurements, k: int, rng: np.random.Generator) -> tuple[Measurements, set]:
    """`k` touches of `meas` moved 1 to 5 mm in random directions, and which they are."""
    bad = rng.choice(len(meas), size=k, replace=False)
    way = rng.normal(size=(k, 3))
    way /= np.linalg.norm(way, axis=1, keepdims=True)
    tip = np.array(meas.tip_mm)
    tip[bad] += way * rng.uniform(1.0, 5.0, size=(k, 1))
    return Measurements(meas.q, tip, meas.marks), {int(b) for b in bad}


def run_case(design, k: int, seeds: int) -> dict:
    found = good_fits = good_points = good_total = refused = failed = 0
    seconds = 0.0
    for seed in range(seeds):
        rng = np.random.default_rng(1000 * k + seed)
        true = NOMINAL.perturb(random_errors(NOMINAL, rng))
        clean = synthetic_measurements(true, design.q, rng, marks=design.marks)
        meas, bad = mis_seated(clean, k, rng)
        t = time.perf_counter()
        try:
            fit = identify(NOMINAL, meas, robust=True)
        except CalibrationRefused:
            failed += 1
            continue
        seconds += time.perf_counter() - t
        out = {r.index for r in fit.rejected}
        found += bad <= out
        good_fits += bool(out - bad)
        good_points += len(out - bad)
        good_total += len(meas) - k
        refused += not judge(fit, meas).ok
    done = seeds - failed
    return {
        "found": found / done,
        "good_fits": good_fits / done,
        "good_per_point": good_points / max(good_total, 1),
        "refused": refused / done,
        "failed": failed,
        "ms": 1000.0 * seconds / max(done, 1),
        "seeds": seeds,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--clean-seeds", type=int, default=300)
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 50])
    ap.add_argument("--poses", choices=["design", "random"], default="design")
    args = ap.parse_args(argv)
    frames, ids = plate_mark_frames()
    identify(
        NOMINAL,
        synthetic_measurements(
            NOMINAL, plan_design(NOMINAL, frames, ids, 20).q, np.random.default_rng(0)
        ),
        robust=True,
    )  # warm
    print(
        "| N | k | seeds | all found | good rejected (fits) | good rejected (a point) "
        "| refused | ms a fit |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for n in args.sizes:
        design = (
            plan_design(NOMINAL, frames, ids, n, seed=0)
            if args.poses == "design"
            else Poses(random_joints(NOMINAL, n, np.random.default_rng(n)))
        )
        for k in range(5):
            c = run_case(design, k, args.clean_seeds if k == 0 else args.seeds)
            fail = f" ({c['failed']} refused by identify)" if c["failed"] else ""
            print(
                f"| {n} | {k} | {c['seeds']}{fail} | {c['found']:.0%} | {c['good_fits']:.1%} "
                f"| {c['good_per_point']:.1e} | {c['refused']:.0%} | {c['ms']:.1f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
