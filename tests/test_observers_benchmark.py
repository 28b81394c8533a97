"""Tests of the observer benchmark (admit_course.experiments.observers): a reduced benchmark run once
per session; its leaderboard recomputed from the saved runs; its acceptance line can fail."""
import csv
import json

import numpy as np
import pytest

from admit_course.experiments import load_config
from admit_course.experiments import observers as O
from admit_course.loop.simulate import SimResult


@pytest.fixture(scope="session")
def bench(tmp_path_factory):
    """Two scenarios (the step push, the unknown payload) and a reduced detection sweep, serially."""
    cfg = load_config("observers")
    cfg.update(duration=0.6, scenarios=["step", "payload"])
    cfg["metrics"]["steady_time"] = 0.2
    cfg["detection"].update(duration=0.6, magnitudes=[2.0, 16.0])
    out = tmp_path_factory.mktemp("observers")
    metrics = O.run(cfg, out, progress=False, serial=True)
    return cfg, out, metrics


def _csv_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_the_leaderboard_recomputes_from_the_saved_runs(bench):
    cfg, out, _ = bench
    res = SimResult.load(out / "runs" / "step")          # the saved run alone: signals + metadata
    again = O.scenario_rows(res)                         # with the metrics' settings it was saved with
    assert again == O.scenario_rows(res, cfg)
    saved = [r for r in _csv_rows(out / "leaderboard.csv") if r["scenario"] == "step"]
    assert [r["observer"] for r in saved] == [r["observer"] for r in again] == list(O.OBSERVERS)
    for a, s in zip(again, saved):
        for key, v in a.items():
            if isinstance(v, float):
                assert float(s[key]) == pytest.approx(v, rel=1e-12, abs=1e-15), (a["observer"], key)
            elif v is None:
                assert s[key] == "", (a["observer"], key)
            else:
                assert s[key] == str(v)


def test_detection_recomputes_from_the_saved_runs(bench):
    _, out, _ = bench
    runs = {p.name[:-4]: SimResult.load(p.with_suffix("")) for p in sorted((out / "runs").glob("detect_*.npz"))}
    again = O.detection_rows(runs)
    saved = {r["observer"]: r for r in _csv_rows(out / "observers.csv")}
    assert set(again) == set(saved) == set(O.OBSERVERS)
    for name, d in again.items():
        assert float(saved[name]["threshold_nm"]) == pytest.approx(d["threshold_nm"], rel=1e-12)
        assert float(saved[name]["false_alarm_validation"]) == pytest.approx(d["false_alarm_validation"], rel=1e-12)
        assert saved[name]["smallest_detected_n"] == ("" if d["smallest_detected_n"] is None else str(d["smallest_detected_n"]))


def test_every_file_is_written(bench):
    cfg, out, metrics = bench
    for name in metrics["files"]:
        assert (out / name).stat().st_size > 0, name
    for run in metrics["runs"]:
        assert (out / f"{run}.npz").is_file() and (out / f"{run}.json").is_file()
    meta = json.loads((out / "runs" / "step.json").read_text())
    assert meta["observer_model"].startswith("URDF nominal")
    text = (out / "leaderboard.md").read_text()
    assert "## step" in text and "vs Riccati" in text and "## Detection and cost" in text


def test_steady_error_line_is_met_on_the_exact_model_and_fails_on_the_payload(bench):
    _, _, metrics = bench
    acc = metrics["acceptance"]
    assert acc["steady_error_step"]["ok"]
    assert max(acc["steady_error_step"]["values_pct"].values()) <= 2.0
    assert not acc["same_check_on_payload"]["ok"]          # the payload's weight read as force: the line can fail
    assert min(acc["same_check_on_payload"]["values_pct"].values()) > 50.0


def test_detection_threshold_and_costs_are_reported(bench):
    _, _, metrics = bench
    for name, d in metrics["detection_and_cost"].items():
        assert d["threshold_nm"] > 0
        assert 0.0 <= d["false_alarm_validation"] < 0.2
        assert d["cost_readable_us"] > 0
        assert (d["cost_compiled_us"] is not None) == (name in O.COMPILED)
        assert d["smallest_detected_n"] in (None, 2.0, 16.0)


def test_the_no_contact_runs_have_no_push_and_the_push_sweep_does(bench):
    _, out, _ = bench
    cal = SimResult.load(out / "runs" / "detect_calibration")
    assert not np.any(cal["tau_ext"])
    push = SimResult.load(out / "runs" / "detect_push_16N")
    force = np.asarray(push.meta["forces"][0]["force"])
    assert np.linalg.norm(force) == pytest.approx(16.0)
