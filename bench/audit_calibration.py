"""Are the calibration's uncertainties honest? Figures pooled over truths, point counts and noise.

    python bench/audit_calibration.py [--truths 25] [--robust-trials 300] [--cell-runs 16]

1. Identification against the truth, on designed poses (the plate's marks, `plan_design`) for
   20, 30, 50, 100 and 300 points, noise 0.02, 0.1 and 0.3 mm (assumed as it is), truths
   `hayati1988`, `nominal` and `random` 0.. : the estimate minus the truth in the identifiable
   parameterization (the noise-free fit on the same poses, as the tests compare) in reported
   standard deviations, which should be N(0, 1); each fit's chi-square against its degrees of
   freedom (the probability of a chi-square that large, which should be uniform); the calibrated
   model's tip error over the 1,000 workspace poses against the covariance-predicted one.
2. The robust fit: 0, 1 or 3 touches off by 1 to 5 mm in a random direction; false rejections
   per clean point (the threshold's nominal rate is 6.3e-5) and bad touches beyond 10 sigma not
   rejected, where no more than a fifth of the points are bad.
3. End to end on the simulated cell (`calibrate_cell`): the tracker-measured precise moves at the
   validation visits against the report's predicted RMS there, and precise moves to 20 random
   workspace goals (CELL.md's workspace set, another seed) against the report's
   `predicted_workspace_rms_mm`.

The truth comes from `true_model` and the cell's hidden model: like the tests, this is a
measurement against what only the simulator knows.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from rclang.calibration import identify
from rclang.calibration.design import plan_design
from rclang.calibration.synthetic import plate_mark_frames, random_errors, synthetic_measurements
from rclang.calibration.validate import predicted_error, workspace_joints
from rclang.kinematics import Measurements, fk, puma560
from rclang.sim.truth import true_model

POINTS = (20, 30, 50, 100, 300)
NOISE_MM = (0.02, 0.1, 0.3)
#: The 3D studentized residual's tail the robust fit rejects: 4 sigma on one axis.
NOMINAL_FALSE_RATE = 6.3e-5


def _truths(count: int):
    yield "hayati1988", true_model("hayati1988")
    yield "nominal", true_model("nominal")
    for seed in range(count):
        yield f"random {seed}", true_model("random", seed)


def _designs(nominal):
    frames, ids = plate_mark_frames()
    return {n: plan_design(nominal, frames, ids, n, seed=0) for n in POINTS}


def _tip(model, q):
    return fk(model, q)[:, :3, 3]


def audit_identification(nominal, designs, truths: int) -> dict:
    from scipy.special import chdtr, stdtr

    z, tails, pit, ratio_sq, ws_actual, ws_predicted = [], [], [], [], [], []
    ws = workspace_joints(nominal)
    for k, (_, true) in enumerate(_truths(truths)):
        for n, design in designs.items():
            for j, noise in enumerate(NOISE_MM):
                rng = np.random.default_rng([k, n, j])
                meas = synthetic_measurements(true, design.q, rng, sigma_mm=noise)
                fit = identify(nominal, meas, sigma_mm=noise)
                clean = Measurements(design.q, _tip(true, design.q))
                ref = identify(nominal, clean, identifiable=fit.identifiable, sigma_mm=noise)
                free = fit.identifiable
                z.append((fit.estimate - ref.estimate)[free] / fit.std[free])
                # the deviations scale with the noise found: Student's t with the fit's dof
                tails.append(np.tile(2 * stdtr(fit.dof, [-2.0, -3.0]), (int(free.sum()), 1)))
                chi2 = float(np.sum(fit.residuals_mm**2)) / noise**2
                pit.append(chdtr(fit.dof, chi2))
                ratio_sq.append(chi2 / fit.dof)
                ws_actual.append(np.mean(np.sum((_tip(fit.model, ws) - _tip(true, ws)) ** 2, 1)))
                pred = predicted_error(nominal, fit.estimate, fit.covariance, ws).rms_mm
                ws_predicted.append(pred**2)
    z = np.concatenate(z)
    return {
        "fits": len(pit),
        "z": z,
        "tails": np.concatenate(tails).mean(axis=0),
        "pit": np.array(pit),
        "chi2_per_dof": np.array(ratio_sq),
        "workspace_actual_over_predicted": float(np.sqrt(np.sum(ws_actual) / np.sum(ws_predicted))),
        "workspace_per_fit": np.sqrt(np.array(ws_actual) / np.array(ws_predicted)),
    }


def audit_robust(nominal, designs, trials: int) -> dict:
    clean_points = false = beyond_10 = missed = 0
    for trial in range(trials):
        n = POINTS[trial % len(POINTS)]
        noise = NOISE_MM[(trial // len(POINTS)) % len(NOISE_MM)]
        k = (0, 1, 3)[(trial // (len(POINTS) * len(NOISE_MM))) % 3]
        rng = np.random.default_rng([7, trial])
        true = nominal.perturb(random_errors(nominal, rng))
        design = designs[n]
        meas = synthetic_measurements(true, design.q, rng, sigma_mm=noise, marks=design.marks)
        tip = np.array(meas.tip_mm)
        bad = rng.choice(n, size=k, replace=False)
        offsets = rng.normal(size=(k, 3))
        offsets *= (rng.uniform(1.0, 5.0, size=k) / np.linalg.norm(offsets, axis=1))[:, None]
        tip[bad] += offsets
        fit = identify(
            nominal, Measurements(design.q, tip, design.marks), sigma_mm=noise, robust=True
        )
        rejected = {r.index for r in fit.rejected}
        clean_points += n - k
        false += len(rejected - set(bad.tolist()))
        if k <= n // 5:
            gross = bad[np.linalg.norm(offsets, axis=1) > 10 * noise]
            beyond_10 += len(gross)
            missed += len(set(gross.tolist()) - rejected)
    return {
        "trials": trials,
        "clean_points": clean_points,
        "false": false,
        "gross": beyond_10,
        "missed": missed,
    }


def audit_cell(runs: int, goals: int = 20) -> dict:
    from rclang.api.calibrate import calibrate_cell
    from rclang.api.probe_robot import CellProbe, PlateZone
    from rclang.controller import MotionError
    from rclang.kinematics.config import Config
    from rclang.kinematics.puma import PUMA560_HOME_RAD
    from rclang.params import InMemoryStore
    from rclang.sim.cell import SimulatedCell
    from rclang.sim.plate import PLATE_HALF_SIZE_MM, plate_frame

    visits, visits_pred, ws_measured, ws_reported = [], [], [], []
    zone = PlateZone(plate_frame(), PLATE_HALF_SIZE_MM, PLATE_HALF_SIZE_MM)
    for run_index in range(runs):
        noise = (0.1, 0.3)[run_index % 2]
        points = (30, 50, 100)[run_index % 3]
        seed = 400 + run_index
        cell = SimulatedCell("random", seed, seed=seed, noise_mm=noise)
        run = calibrate_cell(cell, InMemoryStore(), points=points, seed=seed, sigma_mm=noise)
        v = run.report.validation
        visits.append(v.precise_rms_mm**2)
        visits_pred.append(v.predicted_rms_mm**2)
        arm = CellProbe(cell, zone, PUMA560_HOME_RAD)
        errors = []
        for q in workspace_joints(cell.model, goals, seed=1000 + seed):
            T = fk(cell.model, q)
            try:
                reached = arm.reach(T, Config.of(cell.model, q), calibrated=run.calibration.model)
            except MotionError:
                continue
            if not reached.triggered:
                errors.append(np.linalg.norm(arm.measure_tip() - T[:3, 3]))
        ws_measured.append(np.mean(np.square(errors)))
        ws_reported.append(v.predicted_workspace_rms_mm**2)
    return {
        "runs": runs,
        "visits": float(np.sqrt(np.sum(visits) / np.sum(visits_pred))),
        "workspace": float(np.sqrt(np.sum(ws_measured) / np.sum(ws_reported))),
        "workspace_per_run": np.sqrt(np.array(ws_measured) / np.array(ws_reported)),
        "visits_per_run": np.sqrt(np.array(visits) / np.array(visits_pred)),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--truths", type=int, default=25, help="random truths (besides two)")
    parser.add_argument("--robust-trials", type=int, default=300)
    parser.add_argument("--cell-runs", type=int, default=16)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    nominal = puma560()
    designs = _designs(nominal)

    ident = audit_identification(nominal, designs, args.truths)
    z = ident["z"]
    print(
        f"identification: {ident['fits']} fits ({args.truths + 2} truths x {len(POINTS)} point "
        f"counts x {len(NOISE_MM)} noise levels), {len(z)} normalised errors"
    )
    print(f"  mean {z.mean():+.3f}, sd {z.std():.3f} (0, 1)")
    t2, t3 = ident["tails"]
    print(
        f"  beyond 2 sd {np.mean(np.abs(z) > 2):.4f} ({t2:.4f}), beyond 3 sd "
        f"{np.mean(np.abs(z) > 3):.4f} ({t3:.4f}; Student's t with each fit's dof)"
    )
    pit = ident["pit"]
    print(
        f"  chi-square / dof: mean {ident['chi2_per_dof'].mean():.3f}; its probability: mean "
        f"{pit.mean():.3f} (0.5), below 0.05 {np.mean(pit < 0.05):.3f} and above 0.95 "
        f"{np.mean(pit > 0.95):.3f} (0.05 each)"
    )
    per = ident["workspace_per_fit"]
    print(
        f"  workspace tip error / predicted, RMS over the 1,000 poses: pooled "
        f"{ident['workspace_actual_over_predicted']:.3f}, per fit median {np.median(per):.3f}, "
        f"5-95% {np.percentile(per, 5):.3f} to {np.percentile(per, 95):.3f}"
    )

    rob = audit_robust(nominal, designs, args.robust_trials)
    print(
        f"robust: {rob['trials']} fits, {rob['false']} false rejections of "
        f"{rob['clean_points']} clean points ({rob['false'] / rob['clean_points']:.1e}; nominal "
        f"{NOMINAL_FALSE_RATE:.1e}), {rob['missed']} of {rob['gross']} touches off by more than "
        "10 sigma kept"
    )

    if args.cell_runs:
        cell = audit_cell(args.cell_runs)
        ws, vis = cell["workspace_per_run"], cell["visits_per_run"]
        print(
            f"cell: {cell['runs']} calibrations of 30, 50 and 100 points (0.1 and 0.3 mm), "
            "tracker-measured precise moves / predicted RMS, pooled (per run median, range):"
        )
        print(
            f"  validation visits {cell['visits']:.3f} ({np.median(vis):.2f}, {vis.min():.2f} to "
            f"{vis.max():.2f}); workspace goals {cell['workspace']:.3f} ({np.median(ws):.2f}, "
            f"{ws.min():.2f} to {ws.max():.2f})"
        )
    print(f"{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
