"""Inverse kinematics over a segment's samples and the one vectorised checked pass of a pose-goal
segment: solve every sample, locate the earliest failure, slow the segment down uniformly until
every joint keeps its limits."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ...kinematics import Config, RobotModel, fk, ik_nominal, ik_precise
from ...kinematics.ik import NoClosedForm
from ..errors import ConfigUnavailable, MotionError, NotConverged, Singular, Unreachable
from ..profile import Profile
from .checks import _LIMIT_TOL, _dynamics_ratio, _joint_limit_error, _where, singularity_check
from .results import PlannedMotion, PlanWarning
from .sampling import _finish, _sample_times
from .state import MotionState, state_at


@dataclass(frozen=True, eq=False)
class _Solved:
    """IK over samples: q (M, n) (NaN where none), reason (M,) str, and for precise solutions the
    iterations (M,), predicted position residual (M,) mm and |q - nominal| (M,) rad."""

    q: np.ndarray
    reason: np.ndarray
    iterations: np.ndarray
    residual_mm: np.ndarray
    dq_from_nominal_rad: np.ndarray


@dataclass(frozen=True)
class Precision:
    """How `pmove` solves: `ik_precise`'s tolerances and iteration limit."""

    tol_mm: float = 1e-6
    tol_rad: float = 1e-9
    max_iter: int = 10


DEFAULT_PRECISION = Precision()


def _solve(model, calibrated, poses, config, near, precision: Precision) -> _Solved:
    try:
        return _solve_poses(model, calibrated, poses, config, near, precision)
    except NoClosedForm as e:
        raise MotionError(
            f"the robot model {model.name!r} has no closed-form inverse kinematics, which a "
            f"motion to a pose needs: {str(e).removeprefix('no closed form: ')}",
            hint="move this arm by its joints, with `movej` to joint values",
        ) from None


def _solve_poses(model, calibrated, poses, config, near, precision: Precision) -> _Solved:
    M = len(poses)
    if calibrated is None:
        r = ik_nominal(model, poses, config=config, near=near)
        zero = np.zeros(M)
        return _Solved(
            np.asarray(r.q), np.asarray(r.reason), zero.astype(int), zero + np.nan, zero + np.nan
        )
    r = ik_precise(
        calibrated,
        poses,
        nominal=model,
        config=config,
        near=near,
        tol_mm=precision.tol_mm,
        tol_rad=precision.tol_rad,
        max_iter=precision.max_iter,
    )
    dq = np.max(np.abs(np.asarray(r.dq_from_nominal)), axis=1)
    return _Solved(
        np.asarray(r.q),
        np.asarray(r.reason),
        np.asarray(r.iterations),
        np.asarray(r.position_residual_mm, dtype=float),
        dq,
    )


def _ik_error(sol: _Solved, k: int, index: int, t_s: float, fraction: float, goal, pose):
    """The located error for the IK failure at series row k (not a joint limit: checked apart)."""
    reason = str(sol.reason[k])
    where = _where(fraction)
    located = dict(index=index, t_s=t_s, fraction=fraction, goal=goal, pose=pose)
    if reason in ("too_far", "too_close"):
        words = "too far" if reason == "too_far" else "too close to the shoulder"
        return Unreachable(f"out of reach ({words}) at {where}", reason=reason, **located)
    if reason.endswith("_singular"):
        which = reason.removesuffix("_singular")
        return Singular(f"at the {which} singularity at {where}", which=which, **located)
    return NotConverged(
        f"the precise inverse kinematics did not converge at {where} "
        f"(residual {sol.residual_mm[k]:.3g} mm after {int(sol.iterations[k])} iterations)",
        residual_mm=float(sol.residual_mm[k]),
        iterations=int(sol.iterations[k]),
        **located,
    )


def _unwrapped(model: RobotModel, q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Revolute joints of samples q (M, n) shifted by multiples of 2π to run continuously from
    the reference joints ref (n,) (the arm's own joints at the start of the path)."""
    rev = model.revolute
    first = ref + np.mod(q[0] - ref + np.pi, 2.0 * np.pi) - np.pi
    steps = np.mod(np.diff(q, axis=0) + np.pi, 2.0 * np.pi) - np.pi
    cont = np.vstack([first, first + np.cumsum(steps, axis=0)])
    out = q.copy()
    out[:, rev] = cont[:, rev]
    return out


#: A step between neighbouring samples this large (rad) is a change of solution branch, not motion.
_BRANCH_JUMP_RAD = 0.5


#: The arm's joints and the solution at the start pose must agree this well (rad).
_START_MATCH_RAD = 1e-4


def _coerce_config(config) -> Config | None:
    """None or "auto": the arm's present configuration; else a Config or its string form."""
    if config is None or (isinstance(config, str) and config.strip() == "auto"):
        return None
    return config if isinstance(config, Config) else Config.parse(config)


def _inspect(model, start, q, sol, tt, fr, goal_end, poses, *, singular: bool):
    """Check solved series rows 0 … K (row 0 the start state) and locate the earliest failure.

    Returns (q unwrapped, the earliest error or None, warnings). Errors carry `index` = row - 1.
    """
    rows = len(q)
    found = []
    failed = ~np.isin(sol.reason, ("ok", "joint_limit"))
    good = int(np.argmax(failed)) if np.any(failed) else rows
    if good < rows:
        pose = None if poses is None else np.array(poses[good])
        loc = dict(index=good, t_s=float(tt[good]), fraction=float(fr[good]), goal=goal_end)
        found.append(_ik_error(sol, good, **loc, pose=pose))
    q = q.copy()
    warnings: tuple[PlanWarning, ...] = ()
    if good > 0:
        q[:good] = _unwrapped(model, q[:good], start.q)
        if np.max(np.abs(q[0] - start.q)) > _START_MATCH_RAD:
            found.append(
                ConfigUnavailable(
                    "the arm's joints are not the solution of its own pose in this configuration",
                    index=0,
                    t_s=float(tt[0]),
                    fraction=0.0,
                    goal=goal_end,
                )
            )
        q[0] = start.q
        jumps = np.max(np.abs(np.diff(q[:good], axis=0)), axis=1, initial=0.0)
        if np.any(jumps > _BRANCH_JUMP_RAD):
            k = int(np.argmax(jumps > _BRANCH_JUMP_RAD)) + 1
            found.append(
                ConfigUnavailable(
                    f"the path would need a change of arm configuration at {_where(fr[k])}",
                    index=k,
                    t_s=float(tt[k]),
                    fraction=float(fr[k]),
                    goal=goal_end,
                )
            )
        limit = _joint_limit_error(model, q[:good], tt[:good], fr[:good], goal_end)
        if limit is not None:
            found.append(limit)
        if singular:
            try:
                warnings = singularity_check(
                    model, q[:good], t_s=tt[:good], fraction=fr[:good], goal=goal_end
                )
            except Singular as e:
                found.append(e)
    warnings = tuple(replace(w, index=w.index - 1) for w in warnings)
    if not found:
        return q, None, warnings
    error = min(found, key=lambda e: e.details["index"])
    error.details["index"] -= 1
    return q, error, warnings


@dataclass(frozen=True, eq=False)
class _Pass:
    """One sampling of a segment from rest that passed every check."""

    profile: Profile
    s: np.ndarray  # (K,) path fractions of the samples
    q: np.ndarray  # (K + 1, n): row 0 the start
    sol: _Solved  # over rows 0 … K
    goal_end: np.ndarray
    warnings: tuple[PlanWarning, ...]


def _checked_pass(model, start, profile, goal_at, solve_rows, limits, *, singular) -> _Pass:
    """Sample the profile, solve and check every row; slow the whole segment down uniformly
    (and solve again) until no joint exceeds its speed or acceleration limit."""
    stretch = 1.0
    for attempt in range(4):
        profile, t_local = _sample_times(profile)
        t_abs = start.t_s + t_local
        s, _, _ = profile.evaluate(t_local)
        s[-1] = 1.0
        G = goal_at(t_abs)
        q, sol, poses = solve_rows(t_abs, s, G)
        tt = np.concatenate([[start.t_s], t_abs])
        fr = np.concatenate([[0.0], s])
        q, error, warnings = _inspect(
            model, start, q, sol, tt, fr, np.array(G[-1]), poses, singular=singular
        )
        if error is not None:
            raise error
        c = _dynamics_ratio(q, limits)
        if c <= 1.0 + _LIMIT_TOL or attempt == 3:
            break
        stretch *= c * 1.02
        profile = profile.scaled_to(profile.duration_s * c * 1.02)
    if stretch > 1.0:
        warnings += (
            PlanWarning(
                "slowed",
                f"slowed to {100 / stretch:.0f}% of the requested speed so that no joint exceeds "
                "its speed or acceleration limit",
                value=stretch,
            ),
        )
    if c > 1.0 + _LIMIT_TOL:
        warnings += (
            PlanWarning(
                "limit_exceeded",
                f"a joint exceeds its speed or acceleration limit by {100 * (c - 1):.0f}%",
                value=c,
            ),
        )
    return _Pass(profile, s, q, sol, np.array(G[-1]), warnings)


def _precise_stats(sol: _Solved, calibrated) -> dict:
    if calibrated is None:
        return {}
    return dict(
        iterations_max=int(np.max(sol.iterations)),
        residual_mm_max=float(np.max(sol.residual_mm)),
        dq_from_nominal_max_rad=float(np.max(sol.dq_from_nominal_rad)),
    )


def _finished(
    model, calibrated, start, p: _Pass, limits, label, kind, *, moving_goal, config=None
) -> PlannedMotion:
    """The planned motion of a checked pass, its samples made to start from the start state.

    `config`: the configuration at the goal (None: the end sample's).
    """
    done = _finish(
        model, start, p.q[1:], p.s, p.profile.accel_time_s, limits, label, p.goal_end, p.warnings
    )
    end_q = done.trajectory.q[-1]
    end_state = (
        state_at(done.trajectory, done.trajectory.end_t, start=start)
        if moving_goal
        else MotionState.at_rest(end_q, done.trajectory.end_t)
    )
    config = Config.of(model, end_q) if config is None else config
    return PlannedMotion(
        trajectory=done.trajectory,
        kind=kind,
        ik="nominal" if calibrated is None else "precise",
        start=start,
        end_state=end_state,
        end_q=end_q,
        end_pose=fk(calibrated or model, end_q),
        config=config,
        config_changed=config != Config.of(model, start.q),
        warnings=done.warnings,
        ramp_in_s=done.ramp_in_s,
        ramp_out_s=done.ramp_out_s,
        **_precise_stats(p.sol, calibrated),
    )
