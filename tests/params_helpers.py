"""Calibrations for the parameter-store tests: a realistic one and hypothesis strategies."""

import math

import numpy as np
from hypothesis import strategies as st

from rclang.kinematics import CalibratedModel, Link, Measurements, RobotModel, puma560
from rclang.kinematics.transforms import so3_exp, trans
from rclang.params import encode_calibration

HELD = ("base.ry", "d2", "theta6", "tool.z", "tool.rx", "tool.ry", "tool.rz")


def make_calibration(seed: int = 0, robot: str = "sim-hayati1988", m: int = 12, **changes):
    """A PUMA 560 calibration with held parameters, measurements, residuals and info."""
    rng = np.random.default_rng(seed)
    nominal = puma560()
    names = nominal.parameter_names()
    P = len(names)
    ident = np.array([n not in HELD for n in names])
    scale = np.where(nominal.parameter_is_angle(), np.radians(0.1), 0.5)
    errors = np.where(ident, rng.normal(0.0, 1.0, P) * scale, 0.0)
    std = np.where(ident, rng.uniform(0.01, 0.1, P) * scale, np.nan)
    A = rng.normal(size=(P, P)) * scale
    cov = (A @ A.T) * 1e-3
    cov[~ident, :] = 0.0
    cov[:, ~ident] = 0.0
    fields = dict(
        nominal=nominal,
        errors=errors,
        std=std,
        identifiable=ident,
        covariance=cov,
        robot=robot,
        tool=nominal.tool,
        sigma_mm=0.1 + 0.01 * seed,
        measurements=Measurements(
            q=rng.uniform(-2.0, 2.0, (m, 6)),
            tip_mm=rng.uniform(-800.0, 800.0, (m, 3)),
            marks=rng.integers(0, 7, (m, 2)),
        ),
        created=f"2026-01-{1 + seed % 28:02d}T12:00:00+00:00",
        info={
            "unidentifiable": [
                {"name": "theta6", "reason": "lost", "dependent_on": ["tool.rz"]},
                {"name": "d2", "reason": "lost", "dependent_on": ["d3"]},
            ],
            "condition_number": 79.25,
            "warnings": [],
        },
        residuals_mm=rng.normal(0.0, 0.1, (m, 3)),
    )
    fields.update(changes)
    return CalibratedModel(**fields)


def assert_same_calibration(a: CalibratedModel, b: CalibratedModel) -> None:
    """Every field equal to the bit (NaN where NaN), the nominal models included."""
    assert encode_calibration(a) == encode_calibration(b)
    for name in ("errors", "std", "covariance", "tool"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape
        assert np.array_equal(np.isnan(x), np.isnan(y))
        assert np.array_equal(np.signbit(x), np.signbit(y))
        assert np.array_equal(x[~np.isnan(x)], y[~np.isnan(y)])
    assert np.array_equal(a.identifiable, b.identifiable)
    assert (a.robot, a.version, a.created, a.info) == (b.robot, b.version, b.created, b.info)
    assert math.isnan(a.sigma_mm) == math.isnan(b.sigma_mm)
    assert_same_model(a.nominal, b.nominal)


def assert_same_model(a: RobotModel, b: RobotModel) -> None:
    assert a.links == b.links
    assert (a.name, a.provenance) == (b.name, b.provenance)
    for name in ("joint_limits", "base", "tool"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.tobytes() == y.tobytes()


# ----- strategies -------------------------------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False)
small = st.floats(-1e4, 1e4, allow_nan=False)


@st.composite
def poses(draw):
    omega = np.array(draw(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3)))
    p = draw(st.lists(small, min_size=3, max_size=3))
    T = trans(*p)
    T[:3, :3] = so3_exp(omega)
    return T


@st.composite
def links(draw):
    parallel = draw(st.booleans())
    return Link(
        alpha_rad=draw(finite),
        a_mm=draw(finite),
        theta_rad=draw(finite),
        d_mm=draw(finite),
        beta_rad=draw(finite) if parallel else 0.0,
        parallel=parallel,
        joint_type=draw(st.sampled_from("RP")),
    )


@st.composite
def models(draw):
    chain = draw(st.lists(links(), min_size=1, max_size=7))
    limit = st.floats(allow_nan=False)
    limits = [sorted(draw(st.lists(limit, min_size=2, max_size=2))) for _ in chain]
    return RobotModel(
        links=tuple(chain),
        joint_limits=np.array(limits),
        base=draw(poses()),
        tool=draw(poses()),
        name=draw(st.text(max_size=12)),
        provenance=draw(st.text(max_size=30)),
    )


json_data = st.recursive(
    st.none() | st.booleans() | st.integers() | finite | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=10,
)


def _vector(draw, n, elements):
    return np.array(draw(st.lists(elements, min_size=n, max_size=n)), dtype=float)


@st.composite
def calibrations(draw):
    model = draw(models())
    P = model.n_parameters
    ident = np.array(draw(st.lists(st.booleans(), min_size=P, max_size=P)))
    std = np.where(ident, _vector(draw, P, st.floats(0.0, 1e3)), np.nan)
    m = draw(st.integers(0, 4))
    with_measurements = draw(st.booleans())
    measurements = None
    residuals = None
    if with_measurements:
        measurements = Measurements(
            q=_vector(draw, m * model.n_joints, small).reshape(m, model.n_joints),
            tip_mm=_vector(draw, 3 * m, small).reshape(m, 3),
            marks=np.array(
                draw(st.lists(st.integers(-1, 6), min_size=2 * m, max_size=2 * m))
            ).reshape(m, 2),
        )
        if draw(st.booleans()):
            residuals = _vector(draw, 3 * m, small).reshape(m, 3)
    return CalibratedModel(
        nominal=model,
        errors=_vector(draw, P, finite),
        std=std,
        identifiable=ident,
        covariance=_vector(draw, P * P, finite).reshape(P, P),
        robot=draw(st.from_regex(r"[A-Za-z0-9][A-Za-z0-9._-]{0,20}", fullmatch=True)),
        version=draw(st.integers(0, 10**6)),
        tool=draw(poses()),
        sigma_mm=draw(st.none() | st.floats(0.0, 10.0)) or math.nan,
        measurements=measurements,
        created=draw(st.text(max_size=25)),
        info=draw(st.dictionaries(st.text(max_size=6), json_data, max_size=4)),
        residuals_mm=residuals,
    )
