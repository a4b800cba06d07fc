"""The robot model: modified Denavit-Hartenberg links (with Hayati's β), base and tool transforms.

Link i joins frame i-1 to frame i (Craig's convention, MATH.md section 1):

    T_i = Rot(x, α_{i-1}) · Trans(x, a_{i-1}) · [Rot(y, β_{i-1})] · Rot(z, θ_i) · Trans(z, d_i)

where the bracketed β rotation is present only on a `parallel` link (Hayati's form). For a revolute
joint θ_i = q_i + θ_i(offset); for a prismatic joint d_i = q_i + d_i(offset).
The chain is `world_T_tool = base · T_1(q_1) · … · T_n(q_n) · tool`.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from .transforms import small_motion_to_transform, validate_pose

__all__ = ["Link", "RobotModel", "TableRowError"]


@dataclass(frozen=True, slots=True)
class Link:
    """One link in modified DH: α_{i-1}, a_{i-1} (and β_{i-1} if parallel), θ_i, d_i; rad and mm.

    `theta_rad` (revolute) or `d_mm` (prismatic) is the joint's offset: the joint value adds to it.
    """

    alpha_rad: float
    a_mm: float
    theta_rad: float
    d_mm: float
    beta_rad: float = 0.0
    parallel: bool = False
    joint_type: str = "R"

    def __post_init__(self) -> None:
        if self.joint_type not in ("R", "P"):
            raise ValueError(f"joint type must be 'R' or 'P', got {self.joint_type!r}")
        if self.beta_rad != 0.0 and not self.parallel:
            raise ValueError("beta is only defined for a parallel (Hayati) link")

    def parameter_count(self) -> int:
        return 5 if self.parallel else 4


_BASE_TOOL_SUFFIXES = ("x", "y", "z", "rx", "ry", "rz")


#: What each number of a table row is, for the refusal of one that is not a number.
_ROW_NUMBERS = {
    "alpha": "the twist in degrees",
    "a": "the link length in mm",
    "theta": "the joint angle offset in degrees",
    "d": "the link offset in mm",
    "beta": "the parallel link's twist about y in degrees",
}


class TableRowError(ValueError):
    """A row of `RobotModel.from_table` that cannot be meant, and where: `row` (1-based), the
    `key` at fault (None: the row as a whole) and whether it is that key's `value` that is wrong
    rather than the key itself, for a file's reader to point at."""

    def __init__(self, row: int, message: str, key: str | None = None, *, value: bool = True):
        super().__init__(f"row {row}: {message}")
        self.row, self.key, self.value = row, key, value


def _table_row(k: int, row) -> tuple[Link, list[float]]:
    """Link k (from 1) of `RobotModel.from_table` and its limits (rad or mm); TableRowError
    naming the row, the key and what to write."""
    if not isinstance(row, Mapping):
        raise TableRowError(k, f"expected alpha, a, theta and d by name, got {row!r}")
    unknown = set(row) - {"alpha", "a", "theta", "d", "beta", "type", "limits", "parallel"}
    if unknown:
        raise TableRowError(k, f"unknown keys {sorted(unknown)}", min(unknown), value=False)
    missing = {"alpha", "a", "theta", "d"} - set(row)
    if missing:
        raise TableRowError(k, f"missing keys {sorted(missing)}")
    for key, meaning in _ROW_NUMBERS.items():
        value = row.get(key, 0.0)
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise TableRowError(k, f"{key} must be a number, got {value!r} ({meaning})", key)
        if not np.isfinite(value):
            raise TableRowError(k, f"{key} must be finite, got {value!r} ({meaning})", key)
    joint_type = row.get("type", "R")
    if not isinstance(joint_type, str) or joint_type.upper() not in ("R", "P"):
        raise TableRowError(
            k, f'type must be "R" (revolute) or "P" (prismatic), got {joint_type!r}', "type"
        )
    joint_type = joint_type.upper()
    parallel = row.get("parallel", "beta" in row)
    if not isinstance(parallel, bool):
        raise TableRowError(k, f"parallel must be true or false, got {parallel!r}", "parallel")
    if "beta" in row and not parallel:
        raise TableRowError(
            k,
            "beta is defined only on a parallel (Hayati) link, and this row says "
            '"parallel": false; drop beta, or the "parallel": false',
            "beta",
            value=False,
        )
    unit = "degrees" if joint_type == "R" else "mm"
    lim = row.get("limits", (-180.0, 180.0) if joint_type == "R" else (-1000.0, 1000.0))
    if (
        isinstance(lim, str | bytes | Mapping)
        or not isinstance(lim, Sequence | np.ndarray)
        or len(lim) != 2
        or any(isinstance(v, bool) or not isinstance(v, numbers.Real) or np.isnan(v) for v in lim)
    ):
        raise TableRowError(
            k, f"limits must be [lower, upper], two numbers in {unit}, got {lim!r}", "limits"
        )
    lo, hi = (float(v) for v in lim)
    if lo > hi:
        raise TableRowError(
            k,
            f"limits [{lo:g}, {hi:g}] ({unit}) have the lower above the upper; write them as "
            f"[lower, upper]: [{hi:g}, {lo:g}]",
            "limits",
        )
    link = Link(
        alpha_rad=np.radians(float(row["alpha"])),
        a_mm=float(row["a"]),
        theta_rad=np.radians(float(row["theta"])),
        d_mm=float(row["d"]),
        beta_rad=np.radians(float(row.get("beta", 0.0))),
        parallel=parallel,
        joint_type=joint_type,
    )
    return link, (list(np.radians([lo, hi])) if joint_type == "R" else [lo, hi])


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A serial arm: links, joint limits, base (world to frame 0) and tool (frame n to tool point).

    `joint_limits` is (n, 2): [lower, upper] in radians (revolute) or mm (prismatic), in the
    model's own joint convention. `provenance` says where the numbers come from.
    """

    links: tuple[Link, ...]
    joint_limits: np.ndarray
    base: np.ndarray = field(default_factory=lambda: np.eye(4))
    tool: np.ndarray = field(default_factory=lambda: np.eye(4))
    name: str = "robot"
    provenance: str = ""

    def __post_init__(self) -> None:
        links = tuple(self.links)
        if not links:
            raise ValueError("a robot needs at least one link")
        object.__setattr__(self, "links", links)
        limits = np.asarray(self.joint_limits, dtype=float)
        if limits.shape != (len(links), 2) or np.any(limits[:, 0] > limits[:, 1]):
            raise ValueError(f"joint_limits must be ({len(links)}, 2) with lower <= upper")
        object.__setattr__(self, "joint_limits", _readonly(limits))
        object.__setattr__(self, "base", _readonly(validate_pose(self.base, name="base")))
        object.__setattr__(self, "tool", _readonly(validate_pose(self.tool, name="tool")))

    # ----- construction -------------------------------------------------------------------------

    @classmethod
    def from_table(
        cls,
        rows: Iterable[Mapping],
        base=None,
        tool=None,
        *,
        name: str = "robot",
        provenance: str = "",
    ) -> RobotModel:
        """Build a model from rows like Table 1's `nominal` entries.

        Each row: `alpha`, `a`, `theta`, `d` (degrees and mm), `beta` (degrees) on a parallel link,
        optional `type` ("R" or "P") and `limits` ([lo, hi], degrees or mm). Missing limits are
        ±180° (revolute) or ±1000 mm (prismatic).
        """
        links, limits = [], []
        for k, row in enumerate(rows, start=1):
            link, lim = _table_row(k, row)
            links.append(link)
            limits.append(lim)
        return cls(
            links=tuple(links),
            joint_limits=np.array(limits),
            base=np.eye(4) if base is None else base,
            tool=np.eye(4) if tool is None else tool,
            name=name,
            provenance=provenance,
        )

    def with_base_tool(self, *, base=None, tool=None) -> RobotModel:
        """The same links with another base or tool."""
        return replace(
            self,
            base=self.base if base is None else base,
            tool=self.tool if tool is None else tool,
        )

    # ----- shape --------------------------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        return len(self.links)

    @cached_property
    def _solver_cache(self) -> dict:
        """Constants the solvers derive from this model once (chain factors, closed-form lengths)."""
        return {}

    @cached_property
    def joint_types(self) -> tuple[str, ...]:
        return tuple(link.joint_type for link in self.links)

    @cached_property
    def revolute(self) -> np.ndarray:
        """(n,) bool: which joints are revolute."""
        return _readonly_bool(np.array([t == "R" for t in self.joint_types]))

    @cached_property
    def link_arrays(self) -> dict[str, np.ndarray]:
        """Link parameters as (n,) arrays: alpha_rad, a_mm, beta_rad, theta_rad, d_mm, parallel."""
        out = {
            key: _readonly(np.array([getattr(link, key) for link in self.links]))
            for key in ("alpha_rad", "a_mm", "beta_rad", "theta_rad", "d_mm")
        }
        out["parallel"] = _readonly_bool(np.array([link.parallel for link in self.links]))
        return out

    @cached_property
    def constant_link_parts(self) -> np.ndarray:
        """(n, 4, 4): Rot(x, α) · Trans(x, a) · Rot(y, β) of every link (β = 0 off parallel links).

        What stays of T_i once the joint's Rot(z, θ) · Trans(z, d) is taken off.
        """
        la = self.link_arrays
        ca, sa = np.cos(la["alpha_rad"]), np.sin(la["alpha_rad"])
        cb, sb = np.cos(la["beta_rad"]), np.sin(la["beta_rad"])
        A = np.zeros((self.n_joints, 4, 4))
        A[:, 0, 0], A[:, 0, 2] = cb, sb
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2] = sa * sb, ca, -sa * cb
        A[:, 2, 0], A[:, 2, 1], A[:, 2, 2] = -ca * sb, sa, ca * cb
        A[:, 0, 3] = la["a_mm"]  # Rot(x, α) leaves the translation along x unchanged
        A[:, 3, 3] = 1.0
        return _readonly(A)

    def parameter_names(self) -> list[str]:
        """The error parameters, in the order of `perturb` and of H's columns."""
        names = [f"base.{s}" for s in _BASE_TOOL_SUFFIXES]
        for i, link in enumerate(self.links, start=1):
            names += [f"alpha{i - 1}", f"a{i - 1}"]
            if link.parallel:
                names.append(f"beta{i - 1}")
            names += [f"theta{i}", f"d{i}"]
        names += [f"tool.{s}" for s in _BASE_TOOL_SUFFIXES]
        return names

    @cached_property
    def n_parameters(self) -> int:
        return 12 + sum(link.parameter_count() for link in self.links)

    def parameter_is_angle(self) -> np.ndarray:
        """(P,) bool: which error parameters are angles (radians) rather than lengths (mm)."""
        names = self.parameter_names()
        return np.array(
            [
                n.split(".")[-1].startswith("r") or n.startswith(("alpha", "beta", "theta"))
                for n in names
            ]
        )

    # ----- errors -------------------------------------------------------------------------------

    def perturb(self, errors: Sequence[float] | np.ndarray) -> RobotModel:
        """This model with errors added, in `parameter_names()` order (mm and radians).

        Link errors add to the link parameters. Base and tool errors act on the right:
        `T · Trans(δp) · Rot(exp δθ)`, so H is exactly the first-order effect of this function.
        """
        x = np.asarray(errors, dtype=float)
        if x.shape != (self.n_parameters,):
            raise ValueError(f"expected {self.n_parameters} errors, got shape {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError("errors contain NaN or infinity")
        base = self.base @ small_motion_to_transform(x[:6])
        k = 6
        links = []
        for link in self.links:
            da, dl = x[k], x[k + 1]
            k += 2
            db = 0.0
            if link.parallel:
                db = x[k]
                k += 1
            dt, dd = x[k], x[k + 1]
            k += 2
            links.append(
                replace(
                    link,
                    alpha_rad=link.alpha_rad + da,
                    a_mm=link.a_mm + dl,
                    beta_rad=link.beta_rad + db,
                    theta_rad=link.theta_rad + dt,
                    d_mm=link.d_mm + dd,
                )
            )
        tool = self.tool @ small_motion_to_transform(x[k : k + 6])
        return replace(self, links=tuple(links), base=base, tool=tool)

    def describe(self) -> str:
        """A short human-readable table of the links."""
        lines = [
            f"{self.name}: {self.n_joints} joints ({self.provenance})"
            if self.provenance
            else f"{self.name}: {self.n_joints} joints"
        ]
        for i, link in enumerate(self.links, start=1):
            beta = f" beta={np.degrees(link.beta_rad):.3f}deg" if link.parallel else ""
            lines.append(
                f"  link {i} [{link.joint_type}] alpha={np.degrees(link.alpha_rad):.3f}deg "
                f"a={link.a_mm:.3f}mm{beta} theta={np.degrees(link.theta_rad):.3f}deg "
                f"d={link.d_mm:.3f}mm"
            )
        return "\n".join(lines)


def _readonly_bool(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=bool)
    a.setflags(write=False)
    return a
