"""`rclang calibrate` end to end on the simulated cell, and its JSON, refusals, usage errors and the
`--measurements` round trip."""

import io
import json
import shutil
import sys

import numpy as np
import pytest

from rclang.calibration.measurements import read_measurements_csv
from rclang.calibration.validate import workspace_joints
from rclang.cli.main import main
from rclang.kinematics import fk, puma560
from rclang.params import ParameterStore
from rclang.sim import true_model
from tests.cli_support import rclang

TOP_KEYS = {
    "ok",
    "points_requested",
    "points_used",
    "rejected",
    "identifiable",
    "unidentifiable",
    "condition_number",
    "sigma_mm",
    "fit_rms_mm",
    "fit_rms_xyz_mm",
    "fit_rms_3d_mm",
    "parameters",
    "warnings",
    "validation",
    "robot",
    "store_version",
    "seconds",
}
VALIDATION_KEYS = {
    "marks",
    "nominal_rms_mm",
    "nominal_max_mm",
    "precise_rms_mm",
    "precise_max_mm",
    "predicted_workspace_rms_mm",
}


def one_document(stdout: str) -> dict:
    """stdout must be exactly one JSON document on one line."""
    assert stdout.endswith("\n") and stdout.count("\n") == 1
    return json.loads(stdout)


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """One calibration of the default simulated robot, 50 points, its CSV and its plot."""
    d = tmp_path_factory.mktemp("default")
    store, csv, png = d / "store", d / "meas.csv", d / "cal.png"
    code, out, err = rclang(
        "calibrate", "--store", str(store), "--json", "--save-measurements", str(csv),
        "--plot", str(png),
    )  # fmt: skip
    return code, out, err, store, csv, png


@pytest.fixture(scope="module")
def random_run(tmp_path_factory):
    store = tmp_path_factory.mktemp("random") / "store"
    code, out, err = rclang(
        "calibrate", "--truth", "random", "--truth-seed", "3", "--seed", "2",
        "--store", str(store), "--json",
    )  # fmt: skip
    return code, out, err, store


def workspace_rms_against_truth(store: ParameterStore, robot: str, truth: dict) -> float:
    cal = store.current(robot)
    q = workspace_joints(puma560())
    e = fk(cal.model, q)[:, :3, 3] - fk(true_model(**truth), q)[:, :3, 3]
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1))))


def test_default_calibration_turns_millimetres_into_hundredths_on_held_out_marks(default_run):
    code, out, _, store, _, _ = default_run
    doc = one_document(out)
    assert code == 0 and doc["ok"] is True
    v = doc["validation"]
    assert v["nominal_rms_mm"] > 1.0 and v["nominal_max_mm"] > 2.0
    assert v["precise_rms_mm"] <= 0.10 and v["precise_max_mm"] <= 0.30
    assert v["predicted_workspace_rms_mm"] <= 0.8
    assert workspace_rms_against_truth(ParameterStore(store), doc["robot"], {}) <= 0.8


def test_json_carries_the_documented_fields_in_mm_and_deg(default_run):
    doc = one_document(default_run[1])
    assert doc.keys() >= TOP_KEYS and doc["validation"].keys() >= VALIDATION_KEYS
    assert doc["robot"] == "sim-hayati1988" and doc["store_version"] == 1
    assert doc["points_requested"] == doc["points_planned"] == 50 and 40 <= doc["points_used"] <= 50
    assert doc["error"] is None and doc["dry"] is False
    assert len(doc["identifiable"]) == 25 and len(doc["unidentifiable"]) == 12
    assert len(doc["fit_rms_xyz_mm"]) == 3 and isinstance(doc["fit_rms_3d_mm"], float)
    assert abs(doc["sigma_mm"] - 0.1) < 0.03
    params = {p["name"]: p for p in doc["parameters"]}
    assert params["a2"]["unit"] == "mm" and params["theta2"]["unit"] == "deg"
    # Table 1's theta2 error is -0.137 deg: an angle reported in degrees, not radians
    assert abs(params["theta2"]["estimate"] - -0.137) < 0.02
    held = [p for p in doc["parameters"] if not p["identifiable"]]
    assert held and all(p["std"] is None for p in held)
    assert all(p["std"] > 0 for p in doc["parameters"] if p["identifiable"])
    for u in doc["unidentifiable"]:
        assert set(u) == {"name", "reason", "dependent_on"}
    for r in doc["rejected"]:
        assert set(r) == {"index", "mark", "residual_mm", "reason", "source"}
        assert r["source"] is None  # a touch on the cell comes from no file


def test_validation_visits_at_least_20_held_out_marks_default_configuration_first(default_run):
    doc = one_document(default_run[1])
    marks = doc["validation"]["marks"]
    distinct = {(i, j) for i, j, _ in marks}
    assert len(distinct) >= 20
    assert all((i + j) % 2 == 1 for i, j in distinct)  # never a mark the fit touched
    assert any(c == "righty,above,noflip" for _, _, c in marks)
    per_mark = {}
    for i, j, c in marks:
        per_mark.setdefault((i, j), []).append(c)
    assert max(len(c) for c in per_mark.values()) == 2  # one other configuration where reachable
    assert all(len(set(c)) == len(c) for c in per_mark.values())


def test_progress_goes_to_stderr_and_no_touch_collides(default_run):
    _, _, err, _, _, _ = default_run
    assert "[0/50]" in err and "[50/50]" in err and "validation" in err
    # not a terminal: the start, every tenth and the end of the touches, then of the visits
    steps = [line.split("]")[0] + "]" for line in err.splitlines() if line.startswith("[")]
    assert steps[:11] == [f"[{i}/50]" for i in range(0, 51, 5)]
    assert steps[11] == "[0/29]" and steps[-1] == "[29/29]" and len(steps) == 22
    doc = one_document(default_run[1])
    assert not any("Collision" in s["reason"] for s in doc["skipped"])


def test_the_store_keeps_the_calibration_with_its_tool_and_measurements(default_run):
    _, out, _, store, _, _ = default_run
    doc = one_document(out)
    cal = ParameterStore(store).current("sim-hayati1988")
    assert cal.version == 1
    np.testing.assert_array_equal(cal.tool, puma560().tool)
    unreplaced = [s for s in doc["skipped"] if s["replacement"] < 0]
    assert len(cal.measurements) == doc["points_requested"] - len(unreplaced)


def test_no_touch_is_lost_on_the_default_and_a_random_robot(default_run, random_run):
    for run in (default_run, random_run):
        doc = one_document(run[1])
        assert doc["points_used"] == doc["points_requested"] == 50
        assert len(doc["skipped"]) <= 1
        assert all(
            set(s) == {"index", "mark", "reason", "config", "replacement"} for s in doc["skipped"]
        )


def test_calibrate_writes_its_plot_as_a_png_file(default_run):
    pytest.importorskip("matplotlib")
    png = default_run[5]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_random_truth_is_calibrated_as_well(random_run):
    code, out, _, store = random_run
    doc = one_document(out)
    assert code == 0 and doc["robot"] == "sim-random-3"
    v = doc["validation"]
    assert v["precise_rms_mm"] <= 0.10 and v["precise_max_mm"] <= 0.30
    assert v["nominal_rms_mm"] > 5 * v["precise_rms_mm"]
    truth = {"truth": "random", "truth_seed": 3}
    assert workspace_rms_against_truth(ParameterStore(store), "sim-random-3", truth) <= 0.8


def test_too_few_points_is_refused_before_moving_and_the_store_is_unchanged(default_run, tmp_path):
    store = tmp_path / "store"
    shutil.copytree(default_run[3], store)
    before = (store / "sim-hayati1988.json").read_bytes()
    code, out, err = rclang("calibrate", "--points", "8", "--store", str(store), "--json")
    doc = one_document(out)
    assert code == 1 and set(doc) == {"ok", "error", "robot"}
    assert doc["ok"] is False and "too few points" in doc["error"]
    assert "[0/" not in err  # refused before the first touch
    assert (store / "sim-hayati1988.json").read_bytes() == before
    assert sorted(p.name for p in store.iterdir()) == sorted(
        p.name for p in default_run[3].iterdir()
    )


def test_a_store_file_of_another_robot_is_refused_and_kept(default_run, tmp_path):
    store = tmp_path / "store"
    store.mkdir()
    foreign = store / "sim-random-5.json"
    foreign.write_bytes((default_run[3] / "sim-hayati1988.json").read_bytes())
    code, out, _ = rclang(
        "calibrate", "--truth", "random", "--truth-seed", "5", "--store", str(store), "--json"
    )
    doc = one_document(out)
    assert code == 1 and doc["robot"] == "sim-random-5" and "sim-hayati1988" in doc["error"]
    assert foreign.read_bytes() == (default_run[3] / "sim-hayati1988.json").read_bytes()


def test_measurements_round_trip_to_the_same_calibration(default_run, tmp_path):
    _, out, _, store, csv, _ = default_run
    first = one_document(out)
    saved = ParameterStore(store).current("sim-hayati1988").measurements
    read = read_measurements_csv(csv)
    assert read.robot == "sim-hayati1988"
    # joints are written in degrees: back in radians to the last bit or so
    np.testing.assert_allclose(read.measurements.q, saved.q, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(read.measurements.tip_mm, saved.tip_mm)
    np.testing.assert_array_equal(read.measurements.marks, saved.marks)
    # the robot comes from the file's '# robot:' line; no cell, so no validation
    code, out, _ = rclang(
        "calibrate", "--measurements", str(csv), "--store", str(tmp_path / "s"), "--json"
    )
    again = one_document(out)
    assert code == 0 and again["validation"] is None and again["robot"] == "sim-hayati1988"
    a = np.array([p["estimate"] for p in first["parameters"]])
    b = np.array([p["estimate"] for p in again["parameters"]])
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-9)
    code, out, _ = rclang(
        "calibrate", "--measurements", str(csv), "--store", str(tmp_path / "s"),
        "--save-measurements", str(tmp_path / "again.csv"), "--json",
    )  # fmt: skip
    assert one_document(out)["store_version"] == 2
    again_read = read_measurements_csv(tmp_path / "again.csv")
    assert again_read.robot == read.robot
    np.testing.assert_allclose(again_read.measurements.q, read.measurements.q, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(again_read.measurements.tip_mm, read.measurements.tip_mm)


def test_robust_option_names_the_bad_touches(default_run, tmp_path):
    lines = default_run[4].read_text().splitlines()
    rows = [k for k, line in enumerate(lines) if line[:1] not in ("#", "q")]
    for k in (rows[3], rows[17]):
        cells = lines[k].split(",")
        cells[-2] = repr(float(cells[-2]) + 2.0)  # z_mm: a touch that did not seat, 2 mm high
        lines[k] = ",".join(cells)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    code, out, _ = rclang(
        "calibrate", "--measurements", str(bad), "--robust", "--store", str(tmp_path), "--json"
    )
    doc = one_document(out)
    assert code == 0 and sorted(r["index"] for r in doc["rejected"]) == [3, 17]
    assert doc["points_used"] == len(rows) - 2


def test_one_touch_recorded_many_times_is_refused_and_the_store_is_unchanged(default_run, tmp_path):
    lines = default_run[4].read_text().splitlines()
    header = [line for line in lines if line[:1] in ("#", "q")]
    row = next(line for line in lines if line[:1] not in ("#", "q"))
    bad = tmp_path / "same.csv"
    bad.write_text("\n".join(header + [row] * 30) + "\n")
    store = tmp_path / "store"
    shutil.copytree(default_run[3], store)
    before = (store / "sim-hayati1988.json").read_bytes()
    code, out, _ = rclang("calibrate", "--measurements", str(bad), "--store", str(store), "--json")
    doc = one_document(out)
    assert code == 1 and doc["error"].startswith(
        "too few points: 1 point gives (29 exact copies left out) 3 coordinates"
    )
    assert (store / "sim-hayati1988.json").read_bytes() == before


def test_touches_of_one_plate_row_are_refused_as_lying_on_one_line(default_run, tmp_path):
    lines = default_run[4].read_text().splitlines()
    header = [line for line in lines if line[:1] in ("#", "q")]
    row0 = [
        line
        for line in lines
        if line[:1] not in ("#", "q") and line.endswith((",0:0", ",0:2", ",0:4", ",0:6"))
    ]
    assert len(row0) >= 12  # enough points: the refusal is for the line they lie on
    one_row = tmp_path / "row0.csv"
    one_row.write_text("\n".join(header + row0) + "\n")
    store = tmp_path / "store"
    shutil.copytree(default_run[3], store)
    before = (store / "sim-hayati1988.json").read_bytes()
    code, out, err = rclang("calibrate", "--measurements", str(one_row), "--store", str(store))
    assert code == 1 and out == "" and "Traceback" not in err
    # these are the apexes of two marks: a rotation about the line moves the tips only through
    # their offsets from it, so the rank reaches 25 at a condition number above 1e4 (once saved)
    assert "refused: degenerate pose set: the measured tips lie along one straight line" in err
    assert (store / "sim-hayati1988.json").read_bytes() == before


def test_a_set_conditioned_worse_at_the_fitted_model_than_the_refusal_allows_is_refused(
    default_run, monkeypatch
):
    import importlib

    from rclang.calibration import CalibrationRefused, identifiability, identify

    identify_module = importlib.import_module("rclang.calibration.identify")

    meas = read_measurements_csv(default_run[4]).measurements
    row0 = meas.marks[:, 0] == 0
    one_line = type(meas)(meas.q[row0], meas.tip_mm[row0], meas.marks[row0])
    monkeypatch.setattr(identify_module, "_collinear", lambda tip: False)  # past the line
    assert identifiability(puma560(), one_line.q).condition_number < 1e4
    with pytest.raises(
        CalibrationRefused, match=r"condition number .* at the fitted model is above"
    ):
        identify(puma560(), one_line)


def test_dry_run_plans_and_checks_without_saving(tmp_path):
    code, out, _ = rclang("calibrate", "--dry-run", "--store", str(tmp_path), "--json")
    doc = one_document(out)
    assert code == 0 and doc["dry"] is True and doc["validation"] is None
    assert doc["points_planned"] == 50 and doc["points_used"] == 0
    assert len(doc["identifiable"]) == 25 and doc["parameters"] == [] and doc["sigma_mm"] is None
    assert doc["condition_number"] < 100 and doc["store_version"] is None
    assert list(tmp_path.iterdir()) == []


def test_plot_without_matplotlib_says_how_to_install(default_run, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    code, _, err = rclang(
        "calibrate", "--measurements", str(default_run[4]), "--store", str(tmp_path),
        "--plot", str(tmp_path / "p.png"),
    )  # fmt: skip
    assert code == 0 and "pip install" in err and not (tmp_path / "p.png").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["--robot", "arm-1"],
        ["--truth-seed", "2"],
        ["--truth", "hayati1988", "--truth-seed", "2"],
        ["--points", "0"],
        ["--measurements", "x.csv", "--points", "20"],
        ["--measurements", "x.csv", "--truth", "random"],
        ["--model", "puma560"],
        ["--noise-mm", "0"],
        ["--noise-mm", "-0.1"],
        ["--noise-mm", "nan"],
        ["--noise-mm", "inf"],
        ["--noise-mm", "1e-300"],
        ["--measurements", "x.csv", "--robot", "arm-1", "--noise-mm", "1e-9"],
        ["--measurements", "x.csv", "--robot", "arm-1", "--noise-mm", "nan"],
    ],
)
def test_usage_errors_exit_2_without_touching_the_store(argv, tmp_path):
    code, out, err = rclang("calibrate", "--store", str(tmp_path), "--json", *argv)
    assert code == 2 and "error" in err
    assert json.loads(out)["usage"] is True
    assert list(tmp_path.iterdir()) == []


def test_an_unreadable_measurement_file_is_a_runtime_failure(tmp_path):
    bad = tmp_path / "m.csv"
    bad.write_text("q1_deg,x_mm\n1,2\n")
    code, out, _ = rclang(
        "calibrate", "--measurements", str(bad), "--robot", "arm-1", "--store", str(tmp_path),
        "--json",
    )  # fmt: skip
    doc = one_document(out)
    assert code == 1 and doc["ok"] is False and "m.csv" in doc["error"]


def test_a_model_json_gives_the_same_calibration_as_the_built_in_model(default_run, tmp_path):
    from rclang.kinematics.puma import PUMA560_BASE, PUMA560_LIMITS_DEG, PUMA560_PEG, PUMA560_ROWS

    rows = [
        dict(r, limits=list(lim))
        for r, lim in zip(PUMA560_ROWS, PUMA560_LIMITS_DEG.tolist(), strict=True)
    ]
    model = tmp_path / "MODEL.json"
    model.write_text(
        json.dumps({"rows": rows, "base": PUMA560_BASE.tolist(), "tool": PUMA560_PEG.tolist()})
    )
    csv = str(default_run[4])
    runs = [
        one_document(rclang("calibrate", "--measurements", csv, "--store", str(tmp_path / k),
                            "--json", *extra)[1])
        for k, extra in (("a", ()), ("b", ("--model", str(model))))
    ]  # fmt: skip
    a, b = ([p["estimate"] for p in r["parameters"]] for r in runs)
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12)


def test_a_model_file_that_is_not_json_is_a_runtime_failure(default_run, tmp_path):
    bad = tmp_path / "MODEL.json"
    bad.write_text("{rows: ")
    code, out, _ = rclang(
        "calibrate", "--measurements", str(default_run[4]), "--model", str(bad),
        "--store", str(tmp_path), "--json",
    )  # fmt: skip
    doc = one_document(out)
    assert code == 1 and "MODEL.json" in doc["error"] and list(tmp_path.iterdir()) == [bad]


def test_robot_option_contradicting_the_file_s_robot_line_is_a_usage_error(default_run, tmp_path):
    store = tmp_path / "store"
    code, out, err = rclang(
        "calibrate", "--measurements", str(default_run[4]), "--robot", "sim-random-3",
        "--store", str(store), "--json",
    )  # fmt: skip
    assert code == 2 and json.loads(out)["usage"] is True
    assert "sim-random-3" in err and "sim-hayati1988" in err
    assert not store.exists()


def test_robot_option_names_a_file_without_a_robot_line_or_agrees_with_it(default_run, tmp_path):
    lines = default_run[4].read_text().splitlines()
    bare = tmp_path / "bare.csv"
    bare.write_text("\n".join(line for line in lines if not line.startswith("#")) + "\n")
    for csv, k in ((bare, "a"), (default_run[4], "b")):
        code, out, _ = rclang(
            "calibrate", "--measurements", str(csv), "--robot", "sim-hayati1988",
            "--store", str(tmp_path / k), "--json",
        )  # fmt: skip
        assert code == 0 and one_document(out)["robot"] == "sim-hayati1988"


def test_columns_not_read_are_named_on_stderr_and_the_fit_is_the_same(default_run, tmp_path):
    robot, header, *rows = default_run[4].read_text().splitlines()
    extra = tmp_path / "extra.csv"
    extra.write_text(
        "\n".join([robot, header + ",operator", *(row + ",ana" for row in rows)]) + "\n"
    )
    code, out, err = rclang(
        "calibrate", "--measurements", str(extra), "--store", str(tmp_path / "s"), "--json"
    )
    assert code == 0 and "extra.csv: columns not read: operator" in err
    again = one_document(out)
    code, out, err = rclang(
        "calibrate", "--measurements", str(default_run[4]), "--store", str(tmp_path / "t"), "--json"
    )
    assert "not read" not in err
    a, b = ([p["estimate"] for p in doc["parameters"]] for doc in (one_document(out), again))
    assert a == b


def test_a_file_with_a_joint_column_too_few_for_the_model_says_what_to_do(default_run, tmp_path):
    robot, header, *rows = default_run[4].read_text().splitlines()
    short = tmp_path / "short.csv"
    drop = header.split(",").index("q6_deg")
    short.write_text(
        "\n".join(
            [robot, *(",".join(c for k, c in enumerate(r.split(",")) if k != drop)
                      for r in (header, *rows))]
        ) + "\n"
    )  # fmt: skip
    code, out, _ = rclang(
        "calibrate", "--measurements", str(short), "--store", str(tmp_path / "s"), "--json"
    )
    error = one_document(out)["error"]
    assert code == 1 and "short.csv: 5 joint columns" in error and "--model" in error


def test_the_parameter_table_keeps_its_columns_for_held_rows_of_either_unit(default_run, tmp_path):
    code, out, _ = rclang(
        "calibrate", "--measurements", str(default_run[4]), "--store", str(tmp_path)
    )
    lines = out.splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("parameter"))
    header, rows = lines[start], lines[start + 1 : start + 38]
    assert code == 0 and len(rows) == 37
    unit_at = header.index("unit")
    held = [r for r in rows if "held" in r]
    assert {r.split()[-1] for r in rows if "held" not in r} == {"mm", "deg"}
    assert {r[unit_at:].split()[0] for r in held} == {"mm", "deg"}  # both units are held
    assert all(r[unit_at:].split()[0] in ("mm", "deg") for r in rows)
    assert len({r.index("held") for r in held}) == 1  # the notes start in one column


@pytest.mark.parametrize(
    ("option", "name", "words"),
    [
        ("--plot", "no/p.png", "no such directory"),
        ("--plot", "p.xyz", "cannot write a .xyz file"),
        ("--save-measurements", "no/m.csv", "no such directory"),
    ],
)
def test_an_output_file_that_cannot_be_written_is_a_usage_error_before_the_arm_moves(
    tmp_path, option, name, words
):
    store = tmp_path / "store"
    code, out, err = rclang("calibrate", "--store", str(store), option, str(tmp_path / name))
    assert code == 2 and out == "" and words in err and option in err
    assert not store.exists()


def test_a_usage_error_with_json_still_prints_one_document_on_stdout(tmp_path, capsys):
    code = main(["calibrate", "--json", "--points", "0", "--store", str(tmp_path / "s")])
    out, err = capsys.readouterr()
    assert code == 2 and "--points must be a positive whole number" in err
    doc = json.loads(out)
    assert doc["ok"] is False and doc["usage"] is True and "--points" in doc["error"]


def _quiet_file(tmp_path, outlier_mm: float = 0.0):
    """50 random poses of a random robot measured with 0.01 mm of noise; point 7 off by
    `outlier_mm` in z."""
    from rclang.calibration.measurements import measurements_csv
    from rclang.calibration.synthetic import random_errors, random_joints, synthetic_measurements
    from rclang.kinematics import Measurements

    rng = np.random.default_rng(21)
    nominal = puma560()
    true = nominal.perturb(random_errors(nominal, rng))
    meas = synthetic_measurements(true, random_joints(nominal, 50, rng), rng, sigma_mm=0.01)
    tip = np.array(meas.tip_mm)
    tip[7, 2] += outlier_mm
    path = tmp_path / f"quiet-{outlier_mm:g}.csv"
    path.write_text(measurements_csv(Measurements(meas.q, tip), robot="arm-1"))
    return path


def test_a_quiet_file_given_its_noise_finds_an_outlier_the_assumed_cell_noise_misses(tmp_path):
    def calibrate(path, *noise):
        store = tmp_path / f"store-{len(list(tmp_path.iterdir()))}"
        code, out, _ = rclang(
            "calibrate", "--measurements", str(path), "--robust", "--store", str(store),
            "--json", *noise,
        )  # fmt: skip
        assert code == 0
        return one_document(out), store

    clean, _ = calibrate(_quiet_file(tmp_path), "--noise-mm", "0.01")
    assert clean["sigma_expected_mm"] == 0.01 and clean["rejected"] == []
    assert not any("noisier than expected" in w for w in clean["warnings"])
    assert 0.007 < clean["sigma_mm"] < 0.013

    bad = _quiet_file(tmp_path, outlier_mm=0.2)
    found, store = calibrate(bad, "--noise-mm", "0.01")
    assert [r["index"] for r in found["rejected"]] == [7]
    assert not any("noisier than expected" in w for w in found["warnings"])
    assert ParameterStore(store).current("arm-1").info["sigma_expected_mm"] == 0.01

    missed, _ = calibrate(bad)
    assert missed["sigma_expected_mm"] == 0.1 and missed["rejected"] == []
    assert not any("point 7" in w for w in missed["warnings"])


def test_the_text_report_says_what_noise_it_assumed(tmp_path):
    code, out, _ = rclang(
        "calibrate", "--measurements", str(_quiet_file(tmp_path)), "--noise-mm", "0.01",
        "--store", str(tmp_path / "s"),
    )  # fmt: skip
    assert code == 0 and "(0.01 assumed)" in out


def test_on_the_simulated_cell_the_noise_option_is_the_cell_s_and_the_fit_assumes_it(tmp_path):
    code, out, _ = rclang(
        "calibrate", "--noise-mm", "0.02", "--points", "20", "--store", str(tmp_path), "--json"
    )
    doc = one_document(out)
    assert code == 0 and doc["sigma_expected_mm"] == 0.02
    assert 0.01 < doc["sigma_mm"] < 0.03  # the default cell's 0.1 mm would show here
    assert not any("noisier than expected" in w for w in doc["warnings"])


def test_progress_off_a_terminal_is_a_plain_line_at_the_start_each_tenth_and_the_end():
    import io

    from rclang.cli.calibrate_cmd import Progress

    stream = io.StringIO()
    progress = Progress(stream)
    for i in range(21):
        progress(i, 20, f"mark {i}")
    progress.close()
    assert stream.getvalue().splitlines() == [f"[{i}/20] mark {i}" for i in range(0, 21, 2)]


def test_the_noise_option_s_help_gives_the_default_the_routine_assumes(capsys):
    from rclang.api.calibrate import SIGMA_MM

    with pytest.raises(SystemExit):
        main(["calibrate", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert f"assume it (default {SIGMA_MM:g})" in help_text


def _file_with_comments(tmp_path, name: str, meas, header=None) -> tuple:
    """`meas` written with a comment line after the header and a blank line before the last row,
    so a point's line is not its index plus a constant; (path, line of each point)."""
    from rclang.calibration.measurements import measurements_csv

    robot, head, *rows = measurements_csv(meas, robot="arm-1").splitlines()
    lines = [robot, header or head, "# touched on the bench", *rows[:-1], "", rows[-1]]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path, [4 + k for k in range(len(rows) - 1)] + [len(lines)]


def _synthetic(points: int = 50):
    from rclang.calibration.synthetic import random_errors, random_joints, synthetic_measurements

    rng = np.random.default_rng(21)
    nominal = puma560()
    true = nominal.perturb(random_errors(nominal, rng))
    return synthetic_measurements(true, random_joints(nominal, points, rng), rng, sigma_mm=0.01)


def _file_with_an_outlier_at_point_7(tmp_path):
    """A measurement file whose point 7 is 0.2 mm off (20 sigma), and the file line of each point."""
    from rclang.kinematics import Measurements

    meas = _synthetic()
    tip = np.array(meas.tip_mm)
    tip[7, 2] += 0.2
    return _file_with_comments(tmp_path, "out.csv", Measurements(meas.q, tip))


def test_an_outlier_is_named_by_its_file_line_warned_of_and_rejected(tmp_path):
    path, line = _file_with_an_outlier_at_point_7(tmp_path)
    code, out, _ = rclang(
        "calibrate", "--measurements", str(path), "--noise-mm", "0.01", "--store",
        str(tmp_path / "s1"),
    )  # fmt: skip
    assert code == 0 and f"warning: point 7 ({path}:{line[7]}) is " in out
    code, out, _ = rclang(
        "calibrate", "--measurements", str(path), "--noise-mm", "0.01", "--robust", "--store",
        str(tmp_path / "s2"),
    )  # fmt: skip
    assert code == 0 and f"  rejected point 7 ({path}:{line[7]}): " in out


def test_the_json_names_a_rejected_point_by_its_file_line_as_the_text_does(tmp_path):
    path, line = _file_with_an_outlier_at_point_7(tmp_path)
    code, out, _ = rclang(
        "calibrate", "--measurements", str(path), "--noise-mm", "0.01", "--robust", "--store",
        str(tmp_path / "s"), "--json",
    )  # fmt: skip
    doc = one_document(out)
    assert code == 0 and [(r["index"], r["source"]) for r in doc["rejected"]] == [
        (7, f"{path}:{line[7]}")
    ]


def test_a_tip_far_from_the_model_is_refused_naming_its_file_line(tmp_path):
    from rclang.kinematics import Measurements

    meas = _synthetic()
    tip = np.array(meas.tip_mm)
    tip[49, 0] += 300.0
    path, line = _file_with_comments(tmp_path, "far.csv", Measurements(meas.q, tip))
    code, out, _ = rclang(
        "calibrate", "--measurements", str(path), "--store", str(tmp_path), "--json"
    )
    doc = one_document(out)
    assert code == 1 and f"the worst point 49 ({path}:{line[49]}) at 3" in doc["error"]


def test_millimetres_in_metre_columns_are_refused_naming_the_worst_file_line(tmp_path):
    meas = _synthetic()
    worst = int(np.argmax(np.linalg.norm(meas.tip_mm, axis=1)))
    metres = "q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_m,y_m,z_m"
    path, line = _file_with_comments(tmp_path, "m.csv", meas, header=metres)
    code, _, err = rclang("calibrate", "--measurements", str(path), "--store", str(tmp_path))
    assert code == 1
    assert "50 points lie more than 100 mm from where the nominal model puts the tip" in err
    assert f"the worst point {worst} ({path}:{line[worst]}) at " in err


DEGREES_UNDER_RADIANS = "q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,x_mm,y_mm,z_mm"
MM_UNDER_METRES = "q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_m,y_m,z_m"


@pytest.mark.parametrize(
    ("header", "said"),
    [
        (
            DEGREES_UNDER_RADIANS,
            "the joints look like degrees: name the columns q1_deg ... q6_deg, or give them in "
            "radians",
        ),
        (
            MM_UNDER_METRES,
            "the tips look like mm: name the columns x_mm, y_mm, z_mm, or give them in metres",
        ),
    ],
)
def test_a_file_whose_columns_name_the_other_unit_is_refused_naming_the_columns_that_fit(
    tmp_path, header, said
):
    path, _ = _file_with_comments(tmp_path, "units.csv", _synthetic(), header=header)
    code, _, err = rclang("calibrate", "--measurements", str(path), "--store", str(tmp_path))
    assert code == 1
    assert "50 points lie more than 100 mm from where the nominal model puts the tip" in err
    assert f"no geometry error explains that; {said}\n" in err


def test_a_file_far_from_the_model_in_no_other_unit_is_refused_without_a_unit_hint(tmp_path):
    from rclang.kinematics import Measurements

    meas = _synthetic()
    shifted = Measurements(meas.q, meas.tip_mm + np.array([400.0, 0.0, 0.0]))
    path, _ = _file_with_comments(tmp_path, "shifted.csv", shifted)
    code, _, err = rclang("calibrate", "--measurements", str(path), "--store", str(tmp_path))
    assert code == 1
    assert "no geometry error explains that; check those rows' joints and positions" in err
    assert "look like" not in err and "name the columns" not in err


def test_exact_copies_and_too_few_points_name_their_file_lines(tmp_path):
    from rclang.kinematics import Measurements

    meas = _synthetic()
    with_copies = Measurements(
        np.vstack([meas.q, meas.q[[4]]]), np.vstack([meas.tip_mm, meas.tip_mm[[4]]])
    )
    path, line = _file_with_comments(tmp_path, "copies.csv", with_copies)
    code, out, _ = rclang("calibrate", "--measurements", str(path), "--store", str(tmp_path / "s"))
    assert code == 0
    assert (
        "the copies are left out of the fit: "
        f"point 50 ({path}:{line[50]}) repeats point 4 ({path}:{line[4]})\n" in out
    )

    few = Measurements(
        np.vstack([meas.q[:5], meas.q[:2]]), np.vstack([meas.tip_mm[:5], meas.tip_mm[:2]])
    )
    path, line = _file_with_comments(tmp_path, "few.csv", few)
    code, out, _ = rclang(
        "calibrate", "--measurements", str(path), "--store", str(tmp_path), "--json"
    )
    error = one_document(out)["error"]
    assert code == 1 and error.startswith("too few points: 5 points give (2 exact copies left out)")
    assert error.endswith(
        f"({path}:{line[0]} to {path}:{line[6]}; point 5 ({path}:{line[5]}) repeats point 0 "
        f"({path}:{line[0]}); point 6 ({path}:{line[6]}) repeats point 1 ({path}:{line[1]}))"
    )


def test_saved_measurements_of_an_arm_with_a_prismatic_joint_keep_it_in_mm(tmp_path):
    from rclang.calibration.measurements import measurements_csv
    from rclang.calibration.synthetic import random_errors, synthetic_measurements
    from rclang.kinematics import RobotModel

    rows = [
        {"alpha": 0, "a": 0, "theta": 10, "d": 300, "type": "R", "limits": [-170, 170]},
        {"alpha": -90, "a": 50, "theta": 0, "d": 100, "type": "P", "limits": [0, 400]},
        {"alpha": 0, "a": 250, "theta": -20, "d": 12, "limits": [-170, 170]},
        {"alpha": 45, "a": 0, "theta": 0, "d": 80, "limits": [-170, 170]},
    ]
    model = tmp_path / "MODEL.json"
    model.write_text(json.dumps({"rows": rows}))
    arm = RobotModel.from_table(rows)
    rng = np.random.default_rng(3)
    lo, hi = arm.joint_limits.T
    q = rng.uniform(lo, hi, size=(60, 4))
    meas = synthetic_measurements(arm.perturb(random_errors(arm, rng)), q, rng, sigma_mm=0.01)
    given = tmp_path / "arm.csv"
    given.write_text(measurements_csv(meas, robot="slide-arm", revolute=arm.revolute))
    saved = tmp_path / "saved.csv"
    code, _, err = rclang(
        "calibrate", "--measurements", str(given), "--model", str(model), "--noise-mm", "0.01",
        "--save-measurements", str(saved), "--store", str(tmp_path / "s"),
    )  # fmt: skip
    assert code == 0, err
    assert saved.read_text().splitlines()[1] == "q1_deg,q2_mm,q3_deg,q4_deg,x_mm,y_mm,z_mm"
    np.testing.assert_allclose(read_measurements_csv(saved).measurements.q, meas.q, atol=1e-6)


def test_measurements_dash_reads_them_from_standard_input_and_names_it_stdin(
    default_run, tmp_path, monkeypatch
):
    data = default_run[4].read_bytes()
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))
    code, out, err = rclang("calibrate", "--measurements", "-", "--store", str(tmp_path), "--json")
    assert code == 0, err
    assert one_document(out)["points_used"] == 50
    headless = b"".join(line for line in io.BytesIO(data) if not line.startswith(b"# robot:"))
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(headless)))
    code, out, err = rclang("calibrate", "--measurements", "-", "--store", str(tmp_path))
    assert code == 2 and out == "" and "<stdin> names no robot" in err


@pytest.mark.parametrize("option", ["--measurements", "--model"])
def test_an_empty_input_file_name_is_a_usage_error_never_the_simulated_cell(tmp_path, option):
    store = tmp_path / "store"
    extra = [] if option == "--measurements" else ["--measurements", str(tmp_path / "m.csv")]
    code, out, err = rclang(
        "calibrate", option, "", "--robot", "arm-1", *extra, "--store", str(store)
    )
    assert code == 2 and out == ""
    assert err.splitlines()[-1] == f"rclang calibrate: error: argument {option}: the name is empty"
    assert not store.exists()


SIX = "q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_mm,y_mm,z_mm"


def _refused(tmp_path, name: str, text: str, *options) -> tuple[str, list[str]]:
    """Calibrate from a file `name` holding `text` (the measurements, or with `--model` the
    model): its path and the lines said on stderr, after checking the refusal's exit status and
    that stdout is empty."""
    path = tmp_path / name
    path.write_text(text)
    if options:
        meas = tmp_path / "good.csv"
        meas.write_text(f"{SIX}\n1,2,3,4,5,6,7,8,9\n")
        argv = ["--measurements", str(meas), *options, str(path)]
    else:
        argv = ["--measurements", str(path)]
    code, out, err = rclang("calibrate", *argv, "--robot", "arm-1", "--store", str(tmp_path / "s"))
    assert code == 1 and out == ""
    return str(path), err.splitlines()


@pytest.mark.parametrize(
    ("text", "col", "cell", "column"),
    [
        (f"{SIX}\n1,2,3,4,5,6,7,8,9\n1,2,3,4,abc,6,7,8,9\n", 9, "abc", 5),
        (f"{SIX.replace(',', ';')}\n1;2;3;4;5;6;7,5;8;x9\n", 19, "x9", 9),
        (f'{SIX}\n"1","2","3","4","5","6","7", "a""b" ,"9"\n', 30, '"a""b"', 8),
        (f"\ufeffsep=\t\n{SIX.replace(',', chr(9))}\n1\t2\t3\t4\t5\t6\t7\t8\t\n", 17, "", 9),
    ],
    ids=["comma", "semicolon", "quoted", "tab-bom-sep-line-empty"],
)
def test_a_bad_cell_is_shown_in_its_line_with_a_caret_under_it(tmp_path, text, col, cell, column):
    path, err = _refused(tmp_path, "bad.csv", text)
    lineno = text.count("\n")
    line = text.removeprefix("\ufeff").splitlines()[lineno - 1]
    head, shown, caret, *_ = err
    assert head.startswith(f"{path}:{lineno}:{col}: error: column {column} ")
    assert shown == f"    {line}"
    # under the cell, its quotes kept and the spaces around it left out; an empty cell's one
    # caret where it would be; the tabs before it kept, so it lines up on a terminal
    before = "".join(c if c == "\t" else " " for c in line[: col - 1])
    assert caret == "    " + before + "^" * max(1, len(cell))
    assert line[col - 1 : col - 1 + len(cell)] == cell


def test_a_header_mistake_is_shown_at_the_column_and_its_advice_as_a_hint(tmp_path):
    path, err = _refused(tmp_path, "head.csv", "# robot: arm-1\nq1_deg,x_in,y_mm,z_mm\n")
    assert err == [
        f"{path}:2:8: error: column 2 'x_in': give joints as qN_deg or qN_rad (qN_mm or qN_m "
        "when prismatic) and the tip as x_mm, y_mm, z_mm (or _m)",
        "    q1_deg,x_in,y_mm,z_mm",
        "           ^^^^",
        "hint: rename or remove the column",
    ]


def test_a_row_too_short_is_shown_whole_and_one_too_long_at_its_extra_cells(tmp_path):
    path, err = _refused(tmp_path, "short.csv", f"{SIX}\n  1,2,3,4,5,6,7,8\n")
    assert err == [
        f"{path}:2:3: error: 8 values where the header has 9 columns",
        "      1,2,3,4,5,6,7,8",
        "      ^^^^^^^^^^^^^^^",
    ]
    path, err = _refused(tmp_path, "long.csv", f"{SIX}\n1.5,2,3,4,5,6,7,8,9,10,p1\n")
    assert err[0] == f"{path}:2:21: error: 11 values where the header has 9 columns"
    assert err[2] == "    " + " " * 20 + "^^^^^"


def test_a_model_file_that_is_not_json_is_shown_at_json_s_line_and_column(tmp_path):
    text = '{\n  "rows": [\n    {"alpha": 0,, "a": 0}\n  ]\n}\n'
    path, err = _refused(tmp_path, "arm.json", text, "--model")
    assert err == [
        f"{path}:3:17: error: not valid JSON: Expecting property name enclosed in double quotes",
        '        {"alpha": 0,, "a": 0}',
        "                    ^",
    ]


@pytest.mark.parametrize(
    ("row", "col", "caret", "message"),
    [
        ('1;2;"3"x;4;5;6;7;8;9', 5, '"3"x', "',' expected after '\"'"),
        ('1;2;3;4;5;6;7;"8" ;9', 15, '"8"', "',' expected after '\"'"),
        ('1;2;3;4;5;6;7;8;"9', 17, '"9', "unexpected end of data"),
        ('1;2;"3"";4;5;6;7;8;9', 5, '"3"";4;5;6;7;8;9', "unexpected end of data"),
    ],
)
def test_a_cell_s_bad_quoting_is_shown_under_that_cell_not_the_whole_line(
    tmp_path, row, col, caret, message
):
    path, err = _refused(tmp_path, "q.csv", f"{SIX}\n{row.replace(';', ',')}\n")
    assert err[0] == f"{path}:2:{col}: error: bad quoting: {message}"
    assert err[1] == "    " + row.replace(";", ",")
    assert err[2] == "    " + " " * (col - 1) + "^" * len(caret)


_MODEL_LINES = (
    '{\n  "name": "arm",\n  "rows": [\n    {"alpha": 0, "a": 0, "theta": 0, "d": 0},\n'
    '    {"alpha": 90, "a": "12", "theta": 0, "d": 0, "limits": [90, -90]},\n'
    '    {"alpha": 0, "a": 0, "theta": 0, "d": 0, "twist": 1}\n  ],\n'
    '  "tool": [[1, 0, 0, 0], [0, 1, 0, 0],\n           [0, 0, 1, 175], [0, 0, 0, 1]]\n}\n'
)


@pytest.mark.parametrize(
    ("mend", "line", "col", "caret", "message"),
    [
        # the value at fault, in the row the message names
        ((), 5, 24, '"12"', "row 2: a must be a number, got '12'"),
        (('"a": "12"', '"a": 12'), 5, 58, "[90, -90]", "row 2: limits [90, -90] (degrees)"),
        # an unknown key: the key
        (('"a": "12"', '"a": 12', "[90, -90]", "[-90, 90]"), 6, 46, '"twist"', "row 3: unknown keys"),
        # the row of a transform that is wrong
        ((', "twist": 1', "", "[0, 0, 1, 175], [0, 0, 0, 1]", "[0, 0, 1, 0], [0, 0, 175, 1]"), 9,
         26, "[0, 0, 175, 1]", "tool (the last link's frame to the tip, mm): its last row"),
        ((', "twist": 1', "", '"name": "arm"', '"name": ""'), 2, 11, '""', "name must be"),
    ],
)  # fmt: skip
def test_a_model_file_field_mistake_is_shown_at_its_line_under_the_key_or_value(
    tmp_path, mend, line, col, caret, message
):
    text = _MODEL_LINES
    for old, new in zip(mend[::2], mend[1::2], strict=True):
        text = text.replace(old, new)
    path, err = _refused(tmp_path, "arm.json", text, "--model")
    assert err[0].startswith(f"{path}:{line}:{col}: error: {message}")
    written = text.split("\n")[line - 1]
    assert err[1] == "    " + written
    assert err[2] == "    " + " " * (col - 1) + "^" * len(caret)
    assert written[col - 1 : col - 1 + len(caret)] == caret


def test_a_model_file_mistake_with_no_line_names_the_file_and_gives_its_advice_as_a_hint(
    tmp_path,
):
    path, err = _refused(tmp_path, "arm.json", '{"rows": []}', "--model")
    assert err == [
        f"{path}: error: rows is empty",
        'hint: give one object per link, from the base out, as {"alpha": 0, "a": 0, "theta": 0, '
        '"d": 0}',
    ]


def test_a_file_s_mistake_with_json_is_one_document_holding_the_message_on_one_line(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text(f"{SIX}\n1,2,3,4,5,6,7,8,9\nabc,2,3,4,5,6,7,8,9\n")
    code, out, err = rclang(
        "calibrate", "--measurements", str(path), "--robot", "arm-1",
        "--store", str(tmp_path / "s"), "--json",
    )  # fmt: skip
    assert code == 1 and err == ""
    assert one_document(out) == {
        "ok": False,
        "error": f"{path}:3: column 1 'q1_deg': 'abc' is not a number",
        "robot": "arm-1",
    }
