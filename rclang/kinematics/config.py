"""Arm configurations (VAL's LEFTY/RIGHTY, ABOVE/BELOW, FLIP/NOFLIP), defined geometrically.

For an arm shaped like the PUMA (joint 1 vertical, joint 2 perpendicular to it, joints 2 and 3
parallel, a wrist centre where the axes of joints 4, 5 and 6 meet), with `up` the direction of joint
1's axis (z1: the world's up for `puma560()`):

- the arm plane is the plane normal to joint 2's axis through the wrist centre; the *offset* is the
  perpendicular from joint 1's axis to that plane (along z2, the shoulder offset d2 + d3), and
  *forward* is the wrist centre's horizontal direction within the plane (its length is ρ, the
  distance that vanishes at the shoulder singularity);
- **shoulder**: `righty` when the offset points to the right of forward, seen from above
  (offset · (forward × up) > 0), as for a human right arm reaching forward; `lefty` otherwise;
- **elbow**: `above` when the elbow (joint 3's axis) lies above the line from the shoulder (joint
  2's axis) to the wrist centre, seen in the arm plane with forward to the right and up up:
  ((wrist - shoulder) × (elbow - shoulder)) · (forward × up) > 0; `below` otherwise;
- **wrist**: `noflip` when the joint-5 angle θ5 = q5 + θ5(offset) is negative (sin θ5 < 0),
  `flip` when it is positive.

In Table 1's joint convention these agree with roboticstoolbox-python's `Puma560.ikine_a` letters
("r"/"l", "u"/"d", "n"/"f"; Paul & Zhang 1986) under the joint mapping of `puma.py`, which the tests
check. Each bit changes only across a singularity: the shoulder where ρ = 0, the elbow where the arm
is stretched or folded, the wrist where sin θ5 = 0.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

__all__ = ["ALL_CONFIGS", "Config"]

_FIELDS = {
    "righty": ("shoulder", "righty"),
    "lefty": ("shoulder", "lefty"),
    "above": ("elbow", "above"),
    "below": ("elbow", "below"),
    "noflip": ("wrist", "noflip"),
    "flip": ("wrist", "flip"),
}
_CHOICES = {
    "shoulder": ("righty", "lefty"),
    "elbow": ("above", "below"),
    "wrist": ("noflip", "flip"),
}


@dataclass(frozen=True, slots=True)
class Config:
    """One of the eight arm configurations: shoulder righty/lefty, elbow above/below, wrist
    noflip/flip (geometric definitions in this module's docstring)."""

    shoulder: str = "righty"
    elbow: str = "above"
    wrist: str = "noflip"

    def __post_init__(self) -> None:
        for name, choices in _CHOICES.items():
            value = getattr(self, name)
            if value not in choices:
                raise ValueError(f"{name} must be {' or '.join(choices)}, got {value!r}")

    @classmethod
    def parse(cls, text: str) -> Config:
        """`"righty,above,noflip"`: the three words in any order, separated by commas or spaces."""
        if not isinstance(text, str):
            raise ValueError(
                f"a configuration is a string like 'righty,above,noflip', got {text!r}"
            )
        words = [w for w in re.split(r"[\s,]+", text.strip().lower()) if w]
        chosen: dict[str, str] = {}
        for word in words:
            if word not in _FIELDS:
                raise ValueError(
                    f"unknown configuration word {word!r}: expected one of {', '.join(_FIELDS)}"
                )
            field, value = _FIELDS[word]
            if field in chosen and chosen[field] != value:
                raise ValueError(f"configuration says both {chosen[field]!r} and {value!r}")
            chosen[field] = value
        missing = [f for f in _CHOICES if f not in chosen]
        if missing:
            need = "; ".join(" or ".join(_CHOICES[f]) for f in missing)
            raise ValueError(f"configuration {text!r} is missing {need}")
        return cls(**chosen)

    @classmethod
    def coerce(cls, config: Config | str | None) -> Config:
        """A `Config` from a `Config`, a string for `parse`, or None (the default righty,above,noflip)."""
        if config is None:
            return cls()
        if isinstance(config, Config):
            return config
        return cls.parse(config)

    @property
    def index(self) -> int:
        """Position in (righty, lefty) x (above, below) x (noflip, flip): 0..7."""
        return 4 * (self.shoulder == "lefty") + 2 * (self.elbow == "below") + (self.wrist == "flip")

    def __str__(self) -> str:
        return f"{self.shoulder},{self.elbow},{self.wrist}"

    @staticmethod
    def of(model, q):
        """The configuration of joint values q (n,) -> Config, or (N, n) -> (N,) object array.

        Computed from the model's frames by the geometric definitions (module docstring). None for
        an arm that is not 6R, which has no such configurations.
        """
        from .fk import fk_frames

        q = np.asarray(q, dtype=float)
        if model.n_joints != 6 or not np.all(model.revolute):
            return None
        F = fk_frames(model, q)
        theta5 = q[..., 4] + model.links[4].theta_rad
        idx = config_index_from_frames(F, theta5)
        return ALL_CONFIGS[int(idx)] if q.ndim == 1 else _CONFIG_ARRAY[idx]


#: The eight configurations in `ik_solutions` order: (righty, lefty) x (above, below) x (noflip, flip).
ALL_CONFIGS: tuple[Config, ...] = tuple(
    Config(s, e, w)
    for s in _CHOICES["shoulder"]
    for e in _CHOICES["elbow"]
    for w in _CHOICES["wrist"]
)
_CONFIG_ARRAY = np.empty(8, dtype=object)
_CONFIG_ARRAY[:] = ALL_CONFIGS


def configs_from_index(idx) -> np.ndarray:
    """(…,) object array of `Config` for configuration indices (…,), without a loop."""
    return _CONFIG_ARRAY[np.asarray(idx, dtype=int)]


def config_index_from_frames(F: np.ndarray, theta5_rad) -> np.ndarray:
    """Configuration index from frames (…, n + 2, 4, 4) of `fk_frames` and the joint-5 angle θ5.

    Frame 1 carries joint 1's axis, frame 2 the shoulder (joint 2's axis), frame 3 the elbow and
    frame 4's origin is the wrist centre.
    """
    return config_index_from_points(
        up=F[..., 1, :3, 2],
        joint1=F[..., 1, :3, 3],
        z2=F[..., 2, :3, 2],
        shoulder=F[..., 2, :3, 3],
        elbow=F[..., 3, :3, 3],
        wrist=F[..., 4, :3, 3],
        theta5_rad=theta5_rad,
    )


def config_index_from_points(*, up, joint1, z2, shoulder, elbow, wrist, theta5_rad) -> np.ndarray:
    """The definitions of the module docstring, on world vectors (…, 3): joint 1's axis `up` and a
    point on it, joint 2's axis `z2`, points on joints 2 and 3, the wrist centre, and θ5."""
    w = wrist - joint1
    w_h = w - _dot(w, up)[..., None] * up
    along = _dot(w_h, z2)
    forward = w_h - along[..., None] * z2
    side = np.cross(forward, up)
    # With no shoulder offset, joint 2's own direction tells right from left.
    offset_sign = np.where(along == 0.0, 1.0, np.sign(along))
    lefty = offset_sign * _dot(z2, side) <= 0.0
    below = _dot(np.cross(wrist - shoulder, elbow - shoulder), side) <= 0.0
    flip = np.sin(theta5_rad) >= 0.0
    return 4 * lefty.astype(int) + 2 * below.astype(int) + flip.astype(int)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)
