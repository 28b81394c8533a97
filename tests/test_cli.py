import json
import subprocess
import sys

import pytest

from admit_course.cli import main


def test_help_lists_the_commands():
    out = subprocess.run([sys.executable, "-m", "admit_course", "--help"], capture_output=True, text=True, check=True).stdout
    for cmd in ("demo", "reproduce", "experiment"):
        assert cmd in out


def test_demo_writes_image_plot_and_metrics(tmp_path):
    assert main(["demo", "--out", str(tmp_path), "--duration", "1.5", "--quiet"]) == 0
    for name in ("baxter.png", "tracking.png", "metrics.json", "run.npz", "run.json"):
        assert (tmp_path / name).is_file(), name
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["joints"] == ["e1", "w0"] and max(m["rms_error_rad"]) < 1e-3


def test_unknown_experiment_is_a_clear_error(tmp_path, capsys):
    assert main(["experiment", "no_such_thing", "--out", str(tmp_path)]) == 2
    assert "unknown experiment 'no_such_thing'" in capsys.readouterr().err


def test_experiment_list():
    assert main(["experiment", "--list"]) == 0


def test_missing_config_is_a_clear_error(tmp_path, capsys):
    from admit_course import experiments

    names = list(experiments.available())
    if not names:
        pytest.skip("no experiment registered yet")
    assert main(["experiment", names[0], "--out", str(tmp_path), "--config", str(tmp_path / "nope.toml")]) == 2
    assert "not found" in capsys.readouterr().err


def test_experiment_without_a_name_says_so(capsys):
    assert main(["experiment"]) == 2
    assert "name an experiment" in capsys.readouterr().err


def test_demo_too_short_is_a_clear_error(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--duration", "0.5", "--quiet"]) == 2
    assert "demo duration must be > 1 s" in capsys.readouterr().err
