"""`rclang run --plot`: the joints over time and the tool path in 3D with the arm drawn at a few
instants (matplotlib, imported only in `plot_run`).

`SampleRecorder` is the run's `on_sample` callback: it keeps the virtual time, the joints and the
commanded tool point of every sample, thinning itself by half whenever it holds `capacity`
samples, so a long program keeps a bounded, evenly spaced record (a picture needs no more).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..calibration.files import replacing
from ..kinematics import fk_frames
from .common import plot_format

__all__ = ["RecordedRun", "SampleRecorder", "plot_run"]

#: At most how many instants the arm is drawn at (evenly spread, the first and last included).
ARM_INSTANTS = 6

#: Two instants whose joints all differ by less than this show the same arm: one is drawn (rad).
SAME_ARM_RAD = np.radians(0.5)


@dataclass(frozen=True, eq=False)
class RecordedRun:
    """Samples of a run, oldest first: `t_s` (K,), `q_rad` (K, n), `tool_mm` (K, 3) world."""

    t_s: np.ndarray
    q_rad: np.ndarray
    tool_mm: np.ndarray


class SampleRecorder:
    """`on_sample(t_s, q, pose)` keeping every `stride`-th sample and always the latest."""

    def __init__(self, capacity: int = 20_000) -> None:
        if capacity < 2:
            raise ValueError("capacity must be at least 2")
        self.capacity = capacity
        self._stride = 1
        self._count = 0
        self._kept: list[tuple[float, np.ndarray, np.ndarray]] = []
        self._latest: tuple[float, np.ndarray, np.ndarray] | None = None

    def __call__(self, t_s: float, q: np.ndarray, pose: np.ndarray) -> None:
        sample = (float(t_s), np.array(q, dtype=float), np.array(pose[:3, 3], dtype=float))
        if self._count % self._stride == 0:
            self._kept.append(sample)
            if len(self._kept) >= self.capacity:
                del self._kept[1::2]
                self._stride *= 2
        self._count += 1
        self._latest = sample

    def __len__(self) -> int:
        return self._count

    def recorded(self) -> RecordedRun:
        samples = list(self._kept)
        if self._latest is not None and samples[-1] is not self._latest:
            samples.append(self._latest)
        if not samples:
            return RecordedRun(np.empty(0), np.empty((0, 0)), np.empty((0, 3)))
        t, q, p = zip(*samples, strict=True)
        return RecordedRun(np.array(t), np.array(q), np.array(p))


@dataclass(frozen=True, eq=False)
class ArmInstants:
    """The samples the arm is drawn at: `index` (k,) into the run, and for each the times (s) of
    the other instants that show the same arm (`also_s`)."""

    index: np.ndarray
    also_s: tuple[tuple[float, ...], ...]

    def label(self, t_s: np.ndarray, k: int) -> str:
        times = [t_s[self.index[k]], *self.also_s[k]]
        return "arm at t = " + ", ".join(f"{t:.1f}" for t in times) + " s"


def arm_instants(t_s: np.ndarray, q_rad: np.ndarray, count: int = ARM_INSTANTS) -> ArmInstants:
    """Up to `count` samples evenly spread in time, the first and last included; an instant that
    shows the arm as an earlier one does (a program ending at HOME) is drawn once, with both times."""
    if len(t_s) == 0:
        return ArmInstants(np.empty(0, dtype=int), ())
    wanted = np.linspace(t_s[0], t_s[-1], count)
    candidates = np.unique(np.clip(np.searchsorted(t_s, wanted), 0, len(t_s) - 1))
    q = q_rad[candidates]
    same = np.all(np.abs(q[:, None, :] - q[None, :, :]) < SAME_ARM_RAD, axis=2)
    first = np.argmax(same, axis=1)  # the earliest candidate showing the same arm
    kept = np.flatnonzero(first == np.arange(len(candidates)))
    also = tuple(
        tuple(float(t_s[candidates[m]]) for m in np.flatnonzero(first == k) if m != k) for k in kept
    )
    return ArmInstants(candidates[kept], also)


def plot_run(run: RecordedRun, model, path: str, *, title: str, plate=None) -> None:
    """Write a picture of `run` to `path` (whole or not at all; the format by its extension):
    the joints (deg) over time, and in 3D the tool path with the arm (`model`, its links as
    segments through the frame origins) at a few instants.
    `plate`, if given, is the (4, 3) world corners (mm) of a rectangle to draw (the plate's top)."""
    from matplotlib import colormaps
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = Figure(figsize=(14, 7), layout="constrained")
    fig.suptitle(title, fontsize=14)
    grid = fig.add_gridspec(1, 2, width_ratios=(1.0, 1.2))
    joints_ax = fig.add_subplot(grid[0])
    space = fig.add_subplot(grid[1], projection="3d")
    instants = arm_instants(run.t_s, run.q_rad)
    shades = colormaps["viridis"](np.linspace(0.0, 0.85, max(len(instants.index), 1)))

    for j in range(run.q_rad.shape[1]):
        joints_ax.plot(run.t_s, np.degrees(run.q_rad[:, j]), label=f"joint {j + 1}")
    for k, colour in zip(instants.index, shades, strict=True):
        joints_ax.axvline(run.t_s[k], color=colour, linestyle=":", linewidth=1.2)
    joints_ax.set_xlabel("time (s)")
    joints_ax.set_ylabel("joint angle (deg, Table 1's convention)")
    joints_ax.set_title("joint angles (dotted: the instants the arm is drawn at)")
    joints_ax.grid(True, linewidth=0.3)
    joints_ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncols=6, fontsize=9)

    points = [run.tool_mm]
    if plate is not None:
        space.add_collection3d(
            Poly3DCollection(
                [plate],
                facecolor="tan",
                edgecolor="saddlebrown",
                alpha=0.35,
                label=f"plate (top at z = {plate[0, 2]:.0f} mm)",
            )
        )
        points.append(plate)
    frames = fk_frames(model, run.q_rad[instants.index])[:, :, :3, 3]  # (k, n + 2, 3)
    base = frames[0, 0] if len(frames) else np.asarray(model.base)[:3, 3]
    space.plot(*np.stack([[base[0], base[1], 0.0], base]).T, color="grey", linewidth=6,
               solid_capstyle="butt", label="pedestal")  # fmt: skip
    space.plot(*run.tool_mm.T, color="crimson", linewidth=1.2, label="tool path (commanded)")
    space.scatter(*run.tool_mm[[0, -1]].T, color="crimson", marker="x", s=40)
    for k, (origins, colour) in enumerate(zip(frames, shades, strict=True)):
        space.plot(*origins.T, "-o", color=colour, linewidth=2.5, markersize=3,
                   label=instants.label(run.t_s, k))  # fmt: skip
        points.append(origins)
    every = np.concatenate([p for p in points if len(p)] + [np.zeros((1, 3)), base[None]])
    low, high = every.min(axis=0), every.max(axis=0)
    margin = 0.05 * float(np.max(high - low))
    space.set(xlim=(low[0] - margin, high[0] + margin), ylim=(low[1] - margin, high[1] + margin),
              zlim=(0.0, high[2] + margin))  # fmt: skip
    space.set_aspect("equal")
    space.set_xlabel("x (mm)")
    space.set_ylabel("y (mm)")
    space.set_zlabel("z (mm)")
    space.set_title("tool path and arm, world frame")
    space.view_init(elev=22, azim=-62)
    fig.legend(*space.get_legend_handles_labels(), loc="outside right center", fontsize=9)
    with replacing(path, binary=True) as (f, _):  # a failure midway leaves an earlier plot
        fig.savefig(f, dpi=100, format=plot_format(path))
