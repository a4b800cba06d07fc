"""`rclang demo`: the nominal positioning error at the validation points, as the tracker reads it."""

import re

import pytest

from rclang.cli.main import main


def test_demo_prints_the_nominal_error_at_twenty_validation_points(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    assert "sim-hayati1988" in out
    rows = re.findall(r"^\s*\(\d, \d\)\s+[-\d.]+\s+[-\d.]+\s+[-\d.]+\s+([\d.]+)$", out, re.M)
    assert len(rows) == 20
    summary = re.search(r"max ([\d.]+) mm, RMS ([\d.]+) mm", out)
    assert 1.0 < float(summary[1]) < 8.0
    assert max(float(r) for r in rows) == float(summary[1])


def test_demo_on_the_nominal_truth_hits_within_the_tracker_noise(capsys):
    assert main(["demo", "--truth", "nominal"]) == 0
    summary = re.search(r"max ([\d.]+) mm", capsys.readouterr().out)
    assert float(summary[1]) < 0.1


def test_a_truth_seed_without_the_random_truth_is_a_usage_error(capsys):
    assert main(["demo", "--truth", "nominal", "--truth-seed", "3"]) == 2
    assert "truth seed" in capsys.readouterr().err


def test_demo_help_says_its_seed_seeds_the_tracker_not_a_calibration_it_does_not_make(capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "seeds the tracker's measurement noise" in out and "calibration" not in out
