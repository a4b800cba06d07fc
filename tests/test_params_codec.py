"""The store's JSON encoding: symmetric to the bit, strict on the way in."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from params_helpers import (
    assert_same_calibration,
    assert_same_model,
    calibrations,
    make_calibration,
    models,
)

from rclang.kinematics import puma560
from rclang.params import (
    CodecError,
    decode_calibration,
    decode_model,
    encode_calibration,
    encode_model,
)
from rclang.params.codec import jsonable


def _through_json(data):
    return json.loads(json.dumps(data, allow_nan=False))


@settings(max_examples=60, derandomize=True, deadline=None)
@given(models())
def test_any_model_survives_json_to_the_bit(model):
    assert_same_model(decode_model(_through_json(encode_model(model))), model)


@settings(max_examples=40, derandomize=True, deadline=None)
@given(calibrations())
def test_any_calibration_survives_json_to_the_bit(cal):
    back = decode_calibration(_through_json(encode_calibration(cal)))
    assert_same_calibration(back, cal)
    if cal.measurements is None:
        assert back.measurements is None
    else:
        for name in ("q", "tip_mm", "marks"):
            a, b = getattr(back.measurements, name), getattr(cal.measurements, name)
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
    if cal.residuals_mm is None:
        assert back.residuals_mm is None
    else:
        assert back.residuals_mm.tobytes() == cal.residuals_mm.tobytes()


def test_the_puma_calibration_round_trips_with_its_calibrated_model():
    cal = make_calibration(3)
    back = decode_calibration(_through_json(encode_calibration(cal)))
    assert_same_calibration(back, cal)
    assert back.model.base.tobytes() == cal.model.base.tobytes()


def test_held_parameters_have_null_std_and_units_are_named():
    data = encode_calibration(make_calibration())
    rows = {r["name"]: r for r in data["parameters"]}
    assert rows["theta6"]["std"] is None and rows["theta6"]["identifiable"] is False
    assert rows["theta6"]["unit"] == "rad" and rows["d2"]["unit"] == "mm"
    assert rows["base.rx"]["unit"] == "rad" and rows["tool.x"]["unit"] == "mm"


def test_infinite_joint_limits_are_strings_and_come_back():
    model = puma560()
    limits = np.array(model.joint_limits)
    limits[5] = (-math.inf, math.inf)

    wide = replace(model, joint_limits=limits)
    data = _through_json(encode_model(wide))
    assert data["joint_limits"][5] == ["-inf", "inf"]
    assert np.array_equal(decode_model(data).joint_limits, limits)


def test_info_numpy_values_become_json_and_other_objects_are_refused():
    assert jsonable({"a": np.arange(3), "b": np.float64(0.5), "c": (np.True_, 2)}) == {
        "a": [0, 1, 2],
        "b": 0.5,
        "c": [True, 2],
    }
    with pytest.raises(TypeError, match=r"info\.x"):
        jsonable({"x": object()})
    with pytest.raises(TypeError, match="keys must be strings"):
        jsonable({1: 2})


def _broken(mutate):
    data = _through_json(encode_calibration(make_calibration()))
    mutate(data)
    return data


@pytest.mark.parametrize(
    ("mutate", "where", "problem"),
    [
        (lambda d: d.pop("covariance"), "calibration", "missing covariance"),
        (lambda d: d.update(extra=1), "calibration", "unknown key"),
        (lambda d: d["parameters"].pop(), "calibration.parameters", "expected 37 parameters"),
        (
            lambda d: d["parameters"][8].update(error="0.1"),
            "calibration.parameters[8].error",
            "expected a number",
        ),
        (
            lambda d: d["parameters"][8].update(error=None),
            "calibration.parameters[8].error",
            "expected a number, got null",
        ),
        (
            lambda d: d["parameters"][3].update(name="base.ry"),
            "calibration.parameters[3].name",
            "expected 'base.rx'",
        ),
        (
            lambda d: d["parameters"][3].update(unit="deg"),
            "calibration.parameters[3].unit",
            "expected 'rad'",
        ),
        (
            lambda d: d["parameters"][0].update(identifiable=1),
            "calibration.parameters[0].identifiable",
            "expected true or false",
        ),
        (lambda d: d["covariance"][4].pop(), "calibration.covariance[4]", "expected 37 entries"),
        (lambda d: d["tool"].pop(), "calibration.tool", "expected 4 entries"),
        (
            lambda d: d["tool"][0].__setitem__(0, 2.0),
            "calibration.tool",
            "not orthonormal",
        ),
        (
            lambda d: d["measurements"]["q"][2].pop(),
            "calibration.measurements.q[2]",
            "expected 6 entries",
        ),
        (
            lambda d: d["measurements"]["marks"][0].__setitem__(0, 1.5),
            "calibration.measurements.marks[0][0]",
            "expected an integer",
        ),
        (
            lambda d: d["measurements"]["q"][5].__setitem__(1, True),
            "calibration.measurements.q[5][1]",
            "expected a number, got true",
        ),
        (
            lambda d: d["measurements"]["tip_mm"][7].__setitem__(2, None),
            "calibration.measurements.tip_mm[7][2]",
            "expected a number, got null",
        ),
        (
            lambda d: d["measurements"]["tip_mm"][3].__setitem__(0, "inf"),
            "calibration.measurements.tip_mm[3][0]",
            "expected a number",
        ),
        (
            lambda d: d["measurements"]["marks"][9].__setitem__(1, False),
            "calibration.measurements.marks[9][1]",
            "expected an integer, got false",
        ),
        (
            lambda d: d["measurements"]["q"].__setitem__(4, 0.5),
            "calibration.measurements.q[4]",
            "expected a list",
        ),
        (
            lambda d: d["residuals_mm"][6].append(0.0),
            "calibration.residuals_mm[6]",
            "expected 3 entries",
        ),
        (
            lambda d: d.update(measurement_count=3),
            "calibration.measurement_count",
            "does not match",
        ),
        (lambda d: d["residuals_mm"].pop(), "calibration", "residuals_mm must be (12, 3)"),
        (
            lambda d: d["nominal"]["links"].pop(),
            "calibration.nominal.joint_limits",
            "expected 5 entries",
        ),
        (
            lambda d: d["nominal"]["links"][0].update(joint_type="X"),
            "calibration.nominal.links[0]",
            "joint type",
        ),
        (lambda d: d.update(version=True), "calibration.version", "expected an integer"),
        (lambda d: d.update(info=[]), "calibration.info", "expected an object"),
    ],
)
def test_a_malformed_calibration_is_refused_naming_the_place(mutate, where, problem):
    with pytest.raises(CodecError) as caught:
        decode_calibration(_broken(mutate))
    assert caught.value.where == where
    assert problem in caught.value.problem


_LEAF = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False),
    st.integers(-(2**40), 2**40),
    st.booleans(),
    st.none(),
    st.text(max_size=2),
)


@settings(max_examples=80, derandomize=True, deadline=None)
@given(st.lists(st.one_of(st.lists(_LEAF, max_size=3), _LEAF), max_size=4))
def test_a_number_table_is_a_list_of_lists_of_ints_and_floats_never_bools(v):
    from rclang.params.codec import is_number_table

    plain = all(isinstance(r, list) and all(type(x) in (int, float) for x in r) for r in v)
    assert is_number_table(v) == plain
    assert is_number_table(v, frozenset({int})) == (
        plain and all(type(x) is int for r in v for x in r)
    )
