"""`rclang params`: tables, JSON, robot selection and exit codes."""

import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from params_helpers import assert_same_calibration, make_calibration

from rclang.cli.main import main
from rclang.params import ParameterStore, decode_calibration

ROBOT = "sim-hayati1988"
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def store(tmp_path):
    store = ParameterStore(tmp_path / "store")
    store.save(make_calibration(0))
    store.save(make_calibration(1))
    return store


def _run(capsys, *argv):
    code = main(["params", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_show_prints_estimates_with_std_in_mm_and_deg_and_marks_held_ones(store, capsys):
    code, out, err = _run(capsys, "show", "--store", str(store.directory))
    assert code == 0 and err == ""
    cal = store.current(ROBOT)
    assert f"robot {ROBOT}, calibration version 2 (current)" in out
    rows = {line.split()[0]: line for line in out.splitlines() if line[:1].isalpha()}
    estimate, std = cal.parameter("theta1")
    assert f"{np.degrees(estimate):+.4f}  ± {np.degrees(std):.4f}  deg" in rows["theta1"]
    estimate, std = cal.parameter("a2")
    assert f"{estimate:+.4f}  ± {std:.4f}  mm" in rows["a2"]
    assert "held" in rows["theta6"] and "depends on tool.rz" in rows["theta6"]
    assert "held" in rows["tool.z"]
    assert "12 measurements, noise sigma 0.1100 mm" in out


def test_show_json_gives_parameters_in_mm_and_deg_with_null_std_when_held(store, capsys):
    code, out, _ = _run(capsys, "show", "1", "--json", "--store", str(store.directory))
    assert code == 0
    doc = json.loads(out)
    assert doc["ok"] is True and doc["version"] == 1 and doc["current"] is False
    params = {p["name"]: p for p in doc["parameters"]}
    cal = store.get(ROBOT, 1)
    assert params["theta1"]["unit"] == "deg"
    assert params["theta1"]["estimate"] == pytest.approx(np.degrees(cal.parameter("theta1")[0]))
    assert params["d6"]["unit"] == "mm" and params["d6"]["estimate"] == cal.parameter("d6")[0]
    assert params["d2"]["std"] is None and params["d2"]["dependent_on"] == ["d3"]
    assert doc["measurement_count"] == 12
    assert doc["fit_rms_mm"] == pytest.approx(np.sqrt(np.mean(cal.residuals_mm**2)))


def test_history_lists_every_version_and_marks_the_current(store, capsys):
    store.use(ROBOT, 1)
    code, out, _ = _run(capsys, "history", "--store", str(store.directory))
    assert code == 0
    assert "3 calibrations" in out
    assert "* 3" in out and "copy of 1" in out
    code, out, _ = _run(capsys, "history", "--json", "--store", str(store.directory))
    doc = json.loads(out)
    assert [c["version"] for c in doc["calibrations"]] == [1, 2, 3]
    assert doc["current"] == 3 and doc["calibrations"][2]["restored_from"] == 1


def test_history_of_one_calibration_says_calibration_in_the_singular(tmp_path, capsys):
    single = ParameterStore(tmp_path / "single")
    single.save(make_calibration(0))
    code, out, _ = _run(capsys, "history", "--store", str(single.directory))
    assert code == 0 and f"robot {ROBOT}: 1 calibration in" in out


def test_diff_shows_the_change_of_each_parameter(store, capsys):
    code, out, _ = _run(capsys, "diff", "1", "2", "--json", "--store", str(store.directory))
    assert code == 0
    doc = json.loads(out)
    a, b = store.get(ROBOT, 1), store.get(ROBOT, 2)
    params = {p["name"]: p for p in doc["parameters"]}
    assert params["d4"]["delta"] == pytest.approx(b.parameter("d4")[0] - a.parameter("d4")[0])
    assert params["theta6"]["changed"] is False
    code, out, _ = _run(capsys, "diff", "1", "2", "--store", str(store.directory))
    assert code == 0 and "version 2 against version 1" in out
    assert f"{int(sum(p['changed'] for p in doc['parameters']))} of 37 parameters changed" in out


def test_diff_compares_two_robots_versions_named_robot_colon_version(store, capsys):
    store.save(make_calibration(5, robot="sim-random-1"))
    where = ["--store", str(store.directory)]
    code, out, _ = _run(capsys, "diff", f"{ROBOT}:2", "sim-random-1:1", "--json", *where)
    assert code == 0
    doc = json.loads(out)
    assert (doc["robot_a"], doc["a"], doc["robot_b"], doc["b"]) == (ROBOT, 2, "sim-random-1", 1)
    a, b = store.get(ROBOT, 2), store.get("sim-random-1", 1)
    params = {p["name"]: p for p in doc["parameters"]}
    assert params["d4"]["delta"] == pytest.approx(b.parameter("d4")[0] - a.parameter("d4")[0])
    code, out, _ = _run(capsys, "diff", "1", "sim-random-1:1", "--robot", ROBOT, *where)
    assert code == 0 and f"robot sim-random-1 version 1 against robot {ROBOT} version 1" in out
    with pytest.raises(SystemExit) as e:
        main(["params", "diff", "1", "x:y", *where])
    assert e.value.code == 2 and "expected VERSION or ROBOT:VERSION" in capsys.readouterr().err


def test_use_makes_an_old_version_current_as_a_new_one(store, capsys):
    code, out, _ = _run(capsys, "use", "1", "--store", str(store.directory))
    assert code == 0 and "version 1 is current again, as version 3" in out
    assert store.current(ROBOT).version == 3
    assert np.array_equal(store.current(ROBOT).errors, store.get(ROBOT, 1).errors)


def test_export_json_is_lossless(store, capsys, tmp_path):
    out_file = tmp_path / "cal.json"
    code, out, _ = _run(
        capsys, "export", "--format", "json", "-o", str(out_file), "--store", str(store.directory)
    )
    assert code == 0 and out == ""
    doc = json.loads(out_file.read_text())
    assert doc["robot"] == ROBOT and doc["units"] == {"length": "mm", "angle": "rad"}
    assert_same_calibration(decode_calibration(doc["calibration"]), store.current(ROBOT))


@pytest.mark.parametrize("form", ["json", "csv"])
def test_export_to_a_file_with_json_prints_what_was_written(store, capsys, tmp_path, form):
    out_file = tmp_path / f"cal.{form}"
    code, out, _ = _run(
        capsys, "export", "1", "--format", form, "-o", str(out_file), "--json",
        "--store", str(store.directory),
    )  # fmt: skip
    assert code == 0
    doc = json.loads(out)
    assert doc == {
        "ok": True,
        "robot": ROBOT,
        "version": 1,
        "format": form,
        "written": str(out_file),
        "store": store.where(ROBOT),
    }
    assert out_file.read_text().startswith("{" if form == "json" else f"# robot: {ROBOT}")


def test_export_to_a_file_that_cannot_be_written_exits_1_naming_it(store, capsys, tmp_path):
    where = str(tmp_path / "no" / "such" / "dir" / "cal.json")
    code, out, err = _run(capsys, "export", "-o", where, "--store", str(store.directory))
    assert code == 1 and out == "" and f"cannot write {where}" in err


def test_export_csv_has_one_row_per_parameter_in_mm_and_deg(store, capsys):
    code, out, _ = _run(capsys, "export", "1", "--format", "csv", "--store", str(store.directory))
    assert code == 0
    assert out.startswith(f"# robot: {ROBOT}\n# version: 1\n")
    rows = list(
        csv.DictReader(io.StringIO("".join(l for l in out.splitlines(True) if l[0] != "#")))
    )
    cal = store.get(ROBOT, 1)
    assert [r["name"] for r in rows] == cal.nominal.parameter_names()
    by_name = {r["name"]: r for r in rows}
    assert float(by_name["alpha3"]["estimate"]) == np.degrees(cal.parameter("alpha3")[0])
    assert float(by_name["a3"]["std"]) == cal.parameter("a3")[1]
    assert by_name["d2"]["std"] == "" and by_name["d2"]["dependent_on"] == "d3"


def test_the_robot_defaults_to_the_only_one_in_the_store(tmp_path, capsys):
    store = ParameterStore(tmp_path)
    store.save(make_calibration(robot="serial-42"))
    code, out, _ = _run(capsys, "show", "--store", str(tmp_path))
    assert code == 0 and "robot serial-42" in out
    store.save(make_calibration(robot="serial-43"))
    code, _, err = _run(capsys, "show", "--store", str(tmp_path))
    assert code == 2 and "several robots (serial-42, serial-43)" in err
    code, out, _ = _run(capsys, "show", "--robot", "serial-43", "--store", str(tmp_path))
    assert code == 0 and "robot serial-43" in out


def test_truth_options_are_a_shorthand_for_the_simulated_identity(tmp_path, capsys):
    store = ParameterStore(tmp_path)
    store.save(make_calibration(robot="sim-random-3"))
    store.save(make_calibration(robot="sim-nominal"))
    args = ["--store", str(tmp_path)]
    code, out, _ = _run(capsys, "show", "--truth", "random", "--truth-seed", "3", *args)
    assert code == 0 and "robot sim-random-3" in out
    code, out, _ = _run(capsys, "show", "--truth", "nominal", *args)
    assert code == 0 and "robot sim-nominal" in out
    code, _, err = _run(capsys, "show", "--truth", "random", *args)
    assert code == 1 and "no calibration of robot 'sim-random-0'" in err
    for bad in (["--truth-seed", "3"], ["--truth", "hayati1988", "--truth-seed", "1"]):
        code, _, err = _run(capsys, "show", *bad, *args)
        assert code == 2 and "a truth seed only applies to truth 'random'" in err
    code, _, err = _run(capsys, "show", "--robot", "x", "--truth", "nominal", *args)
    assert code == 2


@pytest.mark.parametrize(
    "argv",
    [
        ["show", "5"],
        ["diff", "1", "5"],
        ["use", "5"],
        ["export", "5"],
        ["history", "--robot", "r2"],
    ],
)
def test_a_missing_version_or_robot_exits_1_with_a_plain_message(store, capsys, argv):
    before = store.raw(ROBOT)
    code, out, err = _run(capsys, *argv, "--store", str(store.directory))
    assert code == 1 and out == ""
    assert "Traceback" not in err and str(store.directory) in err
    assert store.raw(ROBOT) == before


def test_a_corrupt_store_exits_1_and_is_left_as_it_was(store, capsys):
    path = store.path(ROBOT)
    path.write_bytes(path.read_bytes()[:-100])
    before = path.read_bytes()
    for argv in (["show"], ["use", "1"], ["history", "--json"]):
        code, out, err = _run(capsys, *argv, "--store", str(store.directory))
        assert code == 1
        message = json.loads(out)["error"] if "--json" in argv else err
        assert str(path) in message and "not valid JSON (truncated?)" in message
    assert path.read_bytes() == before


def test_a_held_lock_exits_1_naming_the_holder(store, capsys, monkeypatch):
    write = store._write

    def write_while_the_cli_tries(identity, data):
        code, out, _ = _run(capsys, "use", "1", "--json", "--store", str(store.directory))
        assert code == 1 and f"pid {os.getpid()}" in json.loads(out)["error"]
        write(identity, data)

    monkeypatch.setattr(store, "_write", write_while_the_cli_tries)
    assert store.save(make_calibration(5)) == 3
    assert [c.version for c in store.history(ROBOT)] == [1, 2, 3]


def test_usage_errors_exit_2(store, capsys):
    with pytest.raises(SystemExit) as caught:
        main(["params"])
    assert caught.value.code == 2
    with pytest.raises(SystemExit) as caught:
        main(["params", "diff", "1"])
    assert caught.value.code == 2
    code, _, err = _run(capsys, "show", "--robot", "../x", "--store", str(store.directory))
    assert code == 2 and "cannot name a store file" in err
    code, _, _ = _run(
        capsys, "export", "--json", "--format", "csv", "--store", str(store.directory)
    )
    assert code == 2


def test_the_store_defaults_to_rclang_store_from_the_environment(store, capsys, monkeypatch):
    monkeypatch.setenv("RCLANG_STORE", str(store.directory))
    code, out, _ = _run(capsys, "history")
    assert code == 0 and "2 calibrations" in out


def test_python_m_rclang_params_exits_with_the_documented_codes(store, tmp_path):
    env = dict(os.environ, RCLANG_STORE=str(store.directory), PYTHONPATH=str(ROOT))

    def rclang(*argv):
        return subprocess.run(
            [sys.executable, "-m", "rclang", "params", *argv],
            capture_output=True,
            text=True,
            env=env,
            cwd=tmp_path,
            timeout=60,
        )

    shown = rclang("show", "--json")
    assert shown.returncode == 0 and json.loads(shown.stdout)["version"] == 2
    missing = rclang("show", "9")
    assert missing.returncode == 1 and "no calibration version 9" in missing.stderr
    assert "Traceback" not in missing.stderr
    assert rclang("show", "--truth-seed", "2").returncode == 2


def test_export_to_a_csv_file_without_format_writes_csv_and_to_a_json_file_json(
    store, capsys, tmp_path
):
    for name in ("cal.csv", "cal.json"):
        out_file = tmp_path / name
        code, _, _ = _run(capsys, "export", "-o", str(out_file), "--store", str(store.directory))
        assert code == 0
        text = out_file.read_text()
        assert text.startswith("# robot:") if name.endswith(".csv") else json.loads(text)


def test_show_gives_the_noise_the_fit_assumed_where_the_calibration_recorded_it(tmp_path, capsys):
    store = ParameterStore(tmp_path)
    info = make_calibration().info
    store.save(make_calibration(info={**info, "sigma_expected_mm": 0.02}))
    code, out, _ = _run(capsys, "show", "--store", str(tmp_path))
    assert code == 0 and "noise sigma 0.1000 mm (0.02 assumed)" in out
    code, out, _ = _run(capsys, "show", "--json", "--store", str(tmp_path))
    assert json.loads(out)["sigma_expected_mm"] == 0.02
    store.save(make_calibration(info={**info, "sigma_expected_mm": "0.02"}))
    code, out, _ = _run(capsys, "show", "--store", str(tmp_path))
    assert code == 0 and "assumed" not in out


def test_export_to_dash_writes_to_stdout_and_leaves_no_file_named_dash(
    store, capsys, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run(
        capsys, "export", "1", "--format", "csv", "-o", "-", "--store", str(store.directory)
    )
    assert code == 0 and err == "" and out.startswith(f"# robot: {ROBOT}\n# version: 1\n")
    assert not (tmp_path / "-").exists()


def test_export_to_an_empty_file_name_is_a_usage_error(store, capsys):
    with pytest.raises(SystemExit) as stopped:
        _run(capsys, "export", "-o", "", "--store", str(store.directory))
    out, err = capsys.readouterr()
    assert stopped.value.code == 2 and out == ""
    assert err.splitlines()[-1] == (
        "rclang params export: error: argument --output/-o: the name is empty"
    )


@pytest.mark.parametrize("ref", ["a:b:1", "../etc:1"])
def test_diff_of_a_robot_that_could_never_name_a_store_file_is_a_usage_error(store, capsys, ref):
    with pytest.raises(SystemExit) as stopped:
        main(["params", "diff", ref, "1", "--store", str(store.directory)])
    out, err = capsys.readouterr()
    assert stopped.value.code == 2 and out == ""
    assert "argument V1: robot identity" in err and "cannot name a store file" in err


def test_the_fit_rms_of_a_robust_calibration_leaves_out_the_points_it_rejected(tmp_path, capsys):
    m = 12
    residuals = np.full((m, 3), 0.1)
    residuals[4] = (75.0, 0.0, 0.0)  # a mis-seated touch the fit rejected
    info = {**make_calibration().info, "rejected": [{"index": 4, "mark": [6, 2]}]}
    ParameterStore(tmp_path).save(make_calibration(m=m, residuals_mm=residuals, info=info))
    code, out, _ = _run(capsys, "show", "--json", "--store", str(tmp_path))
    assert code == 0 and json.loads(out)["fit_rms_mm"] == pytest.approx(0.1)
    code, out, _ = _run(capsys, "history", "--store", str(tmp_path))
    assert code == 0 and "0.1000" in out.splitlines()[-1]


def test_a_usage_error_with_json_still_prints_one_document_saying_so(store, capsys):
    code, out, err = _run(
        capsys, "show", "--json", "--robot", "../x", "--store", str(store.directory)
    )
    doc = json.loads(out)
    assert code == 2 and doc["ok"] is False and doc["usage"] is True
    assert "cannot name a store file" in doc["error"] and "cannot name a store file" in err
    two = ParameterStore(store.directory)
    two.save(make_calibration(robot="other-1"))
    two.save(make_calibration(robot="other-2"))
    (store.directory / f"{ROBOT}.json").unlink()
    code, out, _ = _run(capsys, "history", "--json", "--store", str(store.directory))
    assert code == 2 and "choose one with --robot" in json.loads(out)["error"]


def test_no_calibration_of_the_robot_says_which_robots_the_store_holds_or_how_to_make_one(
    store, capsys, tmp_path
):
    code, _, err = _run(capsys, "history", "--robot", "r2", "--store", str(store.directory))
    assert code == 1 and f"holds calibrations of {ROBOT} only: choose one with --robot" in err
    code, _, err = _run(capsys, "show", "--store", str(tmp_path / "empty"))
    assert code == 1 and "`rclang calibrate` with the same --store makes one" in err
