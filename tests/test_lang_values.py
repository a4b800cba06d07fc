"""Values: units convert in one place, dimensions combine and clash, poses over sample stacks."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lang_support import run

from rclang.lang.errors import RclTypeError, UnitError
from rclang.lang.library import BUILTINS
from rclang.lang.values import (
    DIMENSIONLESS,
    LENGTH,
    SPEED,
    UNITS,
    Pose,
    Quantity,
    arith,
    compare,
    get_field,
    in_unit,
    make_quantity,
    show,
    unit_example,
)


@pytest.mark.parametrize("unit", sorted(UNITS))
def test_every_unit_round_trips_through_internal_units(unit):
    assert in_unit(make_quantity(2.5, unit), unit) == pytest.approx(2.5)


def test_speed_times_time_is_a_length():
    q = arith("*", make_quantity(80, "mm/s"), make_quantity(2, "s"))
    assert q == Quantity(160.0, LENGTH)
    assert arith("/", make_quantity(1, "m"), make_quantity(2, "s")) == Quantity(500.0, SPEED)


def test_cancelling_dimensions_give_a_plain_number():
    assert arith("/", make_quantity(3, "cm"), make_quantity(10, "mm")) == pytest.approx(3.0)


def test_adding_across_dimensions_names_both_units():
    with pytest.raises(UnitError, match=r"length \(mm\) and an angle \(deg\)"):
        arith("+", make_quantity(10, "mm"), make_quantity(5, "deg"))


def test_adding_a_bare_number_to_a_length_suggests_a_unit():
    with pytest.raises(UnitError) as e:
        arith("+", make_quantity(10, "mm"), 3)
    assert "3 mm" in e.value.hint


def test_comparing_across_dimensions_is_a_unit_error_naming_both():
    with pytest.raises(UnitError, match=r"cannot compare a time \(s\) with a length \(mm\)"):
        compare("<", make_quantity(1, "s"), make_quantity(1, "mm"))


def test_adding_two_poses_is_a_type_error_that_hints_at_composing_them():
    with pytest.raises(RclTypeError, match="cannot apply `\\+` to a pose and a pose") as e:
        arith("+", BUILTINS["trsl"].call([1, 2, 3]), BUILTINS["trsl"].call([1, 2, 3]))
    assert e.value.hint == "poses compose with `*`; use `inv(A) * B` for a relative pose"


def test_bare_numbers_take_the_slot_default_unit():
    assert BUILTINS["trsl"].call([1, 0, 0]).m[0, 3] == 1.0  # mm
    np.testing.assert_allclose(BUILTINS["rotz"].call([90]).m[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)  # fmt: skip


def test_builders_vectorise_over_a_time_array():
    t = Quantity(np.linspace(0.0, 2.0, 5), (0, 0, 1, 0))
    p = BUILTINS["trsl"].call([0, arith("*", make_quantity(80, "mm/s"), t), 0])
    assert p.m.shape == (5, 4, 4)
    composed = arith("*", p, BUILTINS["rotz"].call([30]))
    np.testing.assert_allclose(get_field(composed, "y").value, [0, 40, 80, 120, 160])


@settings(max_examples=50, derandomize=True)
@given(
    st.floats(-180, 180),
    st.floats(-89, 89),
    st.floats(-180, 180),
    st.lists(st.floats(-1000, 1000), min_size=3, max_size=3),
)
def test_rpy_accessor_inverts_the_builder(r, p, y, xyz):
    pose = arith("*", BUILTINS["trsl"].call(xyz), BUILTINS["rpy"].call([r, p, y]))
    rpy = [in_unit(a, "deg") for a in get_field(pose, "rpy")]
    rebuilt = BUILTINS["rpy"].call(rpy)
    np.testing.assert_allclose(rebuilt.m[:3, :3], pose.m[:3, :3], atol=1e-9)


def test_print_shows_units_and_poses_read_back():
    assert show(make_quantity(2, "Nm")) == "2 Nm"
    assert show(make_quantity(90, "deg")) == "90 deg"
    assert show(Pose(np.eye(4))).startswith("trsl(0.000 mm, 0.000 mm, 0.000 mm) * rpy(")


def test_print_never_shows_a_negative_zero_for_float_noise():
    noisy = np.eye(4)
    noisy[:3, 3] = [500.0, -1e-12, -4e-4]
    assert show(Pose(noisy)).startswith("trsl(500.000 mm, 0.000 mm, 0.000 mm)")


_DEG_DIM = (0, 1, 0, 0)


@pytest.mark.parametrize(
    ("value", "printed"),
    [
        (Quantity(np.array([np.pi, -2.85275e-15 * np.pi / 180]), _DEG_DIM), "[180, 0] deg"),
        (make_quantity(np.array([500.0, 3e-14, -1e-13]), "mm"), "[500, 0, 0] mm"),
        (np.array([np.cos(np.pi / 2), 1.0]), "[0, 1]"),
        (np.array([0.1 + 0.2 - 0.3, 0.3]), "[0, 0.3]"),
        # Real small values print beside large ones: a precise motion's residual beside a metre.
        (make_quantity(np.array([1000.0, 1e-9]), "mm"), "[1000, 1e-09] mm"),
        (make_quantity(np.array([180.0, 3.2e-10]), "deg"), "[180, 3.2e-10] deg"),
    ],
)
def test_print_shows_float_noise_beside_the_values_it_is_printed_with_as_0(value, printed):
    assert show(value) == printed


@pytest.mark.parametrize(
    ("value", "printed"),
    [
        (1e-15, "1e-15"),
        (-1e-300, "-1e-300"),
        (np.sin(np.pi), "1.22465e-16"),
        (make_quantity(3e-14, "mm"), "3e-14 mm"),
        (make_quantity(1e-9, "mm"), "1e-09 mm"),
        (make_quantity(1e-9, "rad"), "5.72958e-08 deg"),
        (np.array([1e-15, -2e-15]), "[1e-15, -2e-15]"),
        (-0.0, "0"),
    ],
)
def test_print_shows_a_lone_number_as_itself_however_small(value, printed):
    assert show(value) == printed


@pytest.mark.parametrize(
    ("value", "printed"),
    [
        (Quantity(-2.85275e-15 * np.pi / 180, _DEG_DIM), "0 deg"),
        (make_quantity(1e-13, "rad"), "0 deg"),
        (make_quantity(1e-9, "deg"), "1e-09 deg"),
        (make_quantity(np.array([1e-15, 1.0]), "deg"), "[0, 1] deg"),
        (make_quantity(np.array([1e-9, 1.0]), "deg"), "[1e-09, 1] deg"),
    ],
)
def test_print_shows_an_angle_beside_a_half_turn_even_alone(value, printed):
    assert show(value) == printed


@pytest.mark.parametrize("noise", [0.0, 1e-16, 1e-14])
def test_a_pose_s_half_turn_prints_as_180_deg_whichever_side_of_it_noise_puts_the_angle(noise):
    c, s_ = np.cos(np.pi - noise), np.sin(np.pi - noise)
    for sign in (1, -1):
        pose = np.eye(4)
        pose[1:3, 1:3] = [[c, -sign * s_], [sign * s_, c]]
        assert show(Pose(pose)).endswith("rpy(180.000 deg, 0.000 deg, 0.000 deg)")


_EXPONENT = st.integers(-3, 3)


@settings(max_examples=60, derandomize=True)
@given(st.tuples(_EXPONENT, _EXPONENT, _EXPONENT, _EXPONENT))
def test_the_unit_hint_example_is_rclang_of_that_dimension(dim):
    text = unit_example(dim)
    _, interp = run(f"let v = {text}")
    v = interp.globals.lookup("v").value
    assert (v.dim if isinstance(v, Quantity) else DIMENSIONLESS) == dim, text


def test_adding_a_number_to_a_compound_quantity_hints_with_writable_rclang():
    with pytest.raises(UnitError) as caught:
        arith("+", Quantity(2.0, (3, 0, -1, 0)), 1)
    assert caught.value.hint == "give the number a unit, e.g. `3 mm * 1 mm * 1 mm / 1 s`"
    assert "^" not in caught.value.hint


def test_the_checker_and_the_runtime_name_a_value_s_type_alike():
    from rclang.kinematics import transforms as tf
    from rclang.lang.library import ty_of
    from rclang.lang.values import Joints, Pose, type_name

    values = [True, 2, "s", (1, 2), [1], Pose(tf.trans(1, 2, 3)), Joints(np.zeros(6)),
              BUILTINS["trsl"]]  # fmt: skip
    assert [ty_of(v).text() for v in values] == [type_name(v) for v in values]
    assert type_name(Joints(np.zeros(6))) == "a joint vector"
