"""`rclang calibrate --plot`: the validation errors per visit before and after calibration, and
the identified parameter errors with their standard deviations (matplotlib, imported here only)."""

from __future__ import annotations

import numpy as np

from ..calibration.files import replacing
from .common import plot_format

__all__ = ["plot_report"]


def plot_report(report, path: str) -> None:
    """Write a picture of `report` (a successful `CalibrationReport`) to `path`, whole or not at
    all, in the format its extension names."""
    from matplotlib.figure import Figure

    v = report.validation
    rows = 3 if v is not None else 2
    fig = Figure(figsize=(10, 3.4 * rows), layout="constrained")
    axes = fig.subplots(rows, 1)
    if v is not None:
        ax = axes[0]
        k = np.arange(len(v.visits))
        nominal = [x.nominal_error_mm for x in v.visits]
        precise = [x.precise_error_mm for x in v.visits]
        ax.bar(k - 0.2, nominal, 0.4, label=f"nominal move (RMS {v.nominal_rms_mm:.2f} mm)")
        ax.bar(k + 0.2, precise, 0.4, label=f"precise move (RMS {v.precise_rms_mm:.3f} mm)")
        ax.set_yscale("log")
        ax.set_ylabel("3D tip error (mm)")
        ax.set_xticks(k, [f"{m[0]},{m[1]}\n{m[2].replace(',', chr(10))}" for m in v.marks])
        ax.tick_params(axis="x", labelsize=6)
        ax.set_title(f"{report.robot}: held-out marks, 10 mm above the plate")
        ax.legend()
    kept = [p for p in report.parameters if p.identifiable]
    for ax, unit in zip(axes[-2:], ("mm", "deg"), strict=True):
        ps = [p for p in kept if p.unit == unit]
        x = np.arange(len(ps))
        ax.errorbar(x, [p.estimate for p in ps], yerr=[3 * p.std for p in ps], fmt="o", capsize=3)
        ax.axhline(0.0, color="grey", linewidth=0.5)
        ax.set_xticks(x, [p.name for p in ps], rotation=45)
        ax.set_ylabel(f"error ({unit})")
        ax.set_title(f"identified errors from nominal ({unit}), bars ±3 std")
    with replacing(path, binary=True) as (f, _):  # a failure midway leaves an earlier plot
        fig.savefig(f, dpi=110, format=plot_format(path))
