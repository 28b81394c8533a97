"""``reproduce`` on a dask cluster computes what a serial run computes, bit for bit.

A reduced job (the demo, Experiments B and C and the robustness study, short) runs once in this
process one part after the other (no cluster) and once on a LocalCluster of two processes (the demo one task,
each experiment's runs tasks of their own on the same cluster, Experiment C's friction-model run
after the identification it needs); every saved signal and every number of every ``metrics.json``,
``runs.csv`` and result JSON must be equal. The only values allowed to differ are wall-clock times
(the demo's real-time factor), the SHA-256 of each ``.npz`` file (a zip archive stamps its entries
with the time they were written) and the study's ``workers`` (the processes a cluster would
give it).
"""
import json
from pathlib import Path

import numpy as np
import pytest

from admit_course import experiments
from admit_course.commands import reproduce as R
from admit_course.loop.simulate import FINGERPRINT, META_FINGERPRINT
from admit_course.notebook import override

WALL_CLOCK = {"real_time_factor", FINGERPRINT, "workers"}


#: the parts of the reduced job
PARTS = ["demo", "admittance", "robustness", "tracking"]


def reduced_job(out: Path):
    configs = {n: experiments.load_config(n) for n in PARTS if n != "demo"}
    configs["robustness"] = override(configs["robustness"], duration=0.6, t_steady=0.3)
    # Experiment C in 1.2 s: the push from 0.3 s to 0.6 s, its return checked from 0.9 s
    configs["admittance"] = override(configs["admittance"], duration=1.2, force={"t_start": 0.3, "t_end": 0.6},
                                     metrics={"steady_window": [0.45, 0.6], "rise_window": 0.2, "return_delay": 0.3},
                                     remedies={"tare": [0.05, 0.25], "identification_duration": 1.2})
    extra = {"demo": {"duration": 1.5}, "robustness": {"runs": 4}, "tracking": {"duration": 0.3}}
    return R.parts(out, configs, PARTS, full=False, extra=extra)


def _strip(x):
    if isinstance(x, dict):
        return {k: _strip(v) for k, v in x.items() if k not in WALL_CLOCK}
    if isinstance(x, list):
        return [_strip(v) for v in x]
    return x


def differences(a: Path, b: Path) -> list[str]:
    """What differs between two job folders (files, signals, numbers), wall-clock times aside."""
    files_a = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    if files_a != files_b:
        return [f"files differ: {sorted(set(map(str, files_a)) ^ set(map(str, files_b)))}"]
    out = []
    for rel in files_a:
        fa, fb = a / rel, b / rel
        if rel.suffix == ".npz":
            with np.load(fa) as za, np.load(fb) as zb:
                if sorted(za.files) != sorted(zb.files):
                    out.append(f"{rel}: arrays {sorted(za.files)} != {sorted(zb.files)}")
                    continue
                for k in za.files:
                    if k != META_FINGERPRINT and not np.array_equal(za[k], zb[k]):
                        out.append(f"{rel}[{k}]")
                if not np.array_equal(za[META_FINGERPRINT], zb[META_FINGERPRINT]):
                    out.append(f"{rel}: metadata")
        elif rel.suffix == ".json":
            if _strip(json.loads(fa.read_text())) != _strip(json.loads(fb.read_text())):
                out.append(str(rel))
        elif rel.suffix in (".csv", ".txt"):
            if fa.read_bytes() != fb.read_bytes():
                out.append(str(rel))
    return out


@pytest.fixture(scope="module")
def serial_and_parallel(tmp_path_factory):
    a, b = tmp_path_factory.mktemp("serial"), tmp_path_factory.mktemp("parallel")
    done = []
    serial = R.run_serial(reduced_job(a), done.append)
    parallel = R.run_parallel(reduced_job(b), done.append, scheduler=None, workers=2)
    return a, b, serial, parallel, [p.name for p in done]


def test_parallel_job_equals_serial_job_bit_for_bit(serial_and_parallel):
    a, b, serial, parallel, done = serial_and_parallel
    assert sorted(done) == sorted(PARTS * 2)
    assert _strip(serial) == _strip(parallel)
    assert any(a.rglob("*.npz")) and (a / "robustness" / "runs.csv").is_file()
    assert (a / "admittance" / "friction_model.npz").is_file() and (a / "tracking" / "runs" / "proposed.npz").is_file()
    assert differences(a, b) == []


def test_the_comparison_sees_a_changed_signal(serial_and_parallel, tmp_path):
    """The comparison can fail: one sample of one saved signal changed by one ulp is found."""
    import shutil

    a, _, _, _, _ = serial_and_parallel
    c = tmp_path / "changed"
    shutil.copytree(a, c)
    npz = sorted(c.rglob("*.npz"))[0]
    with np.load(npz) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["q"] = arrays["q"].copy()
    arrays["q"][-1, 0] = np.nextafter(arrays["q"][-1, 0], np.inf)
    np.savez_compressed(npz, **arrays)
    assert differences(a, c) == [f"{npz.relative_to(c)}[q]"]


def test_the_main_job_sizes_the_studies_from_their_configurations_and_full_does_not(tmp_path):
    """Each study's [main_job] table replaces some of its keys in the main job; --full and the paper's
    experiments run as configured; the record of the size says which, key by key."""
    cfg = experiments.load_config("robustness")
    job = {p.name: p for p in R.parts(tmp_path, {n: experiments.load_config(n) for n in ("robustness", "tracking", "teleop")},
                                      ["robustness", "tracking", "teleop"], full=False)}
    assert job["robustness"].args[0]["runs"] == cfg["main_job"]["runs"] < cfg["runs"]
    assert job["robustness"].size["size"] == "main job"
    assert job["robustness"].sized == {"runs": {"main_job": cfg["main_job"]["runs"], "full": cfg["runs"]}}
    assert "main_job" not in job["robustness"].args[0]
    teleop = job["teleop"].args[0]
    full_teleop = experiments.load_config("teleop")
    assert teleop["sensitivity"]["mismatch"] == full_teleop["main_job"]["sensitivity"]["mismatch"]
    assert teleop["duration"] == full_teleop["duration"] and teleop["force"] == full_teleop["force"]
    assert job["tracking"].size == {"size": "full"} and job["tracking"].sized == {}
    full = {p.name: p for p in R.parts(tmp_path, {"robustness": cfg}, ["robustness"], full=True)}
    assert full["robustness"].args[0]["runs"] == cfg["runs"] and full["robustness"].size == {"size": "full"}


def test_the_ablation_main_job_runs_end_at_its_duration():
    from admit_course.experiments import ablation

    settings = experiments.job_size(experiments.load_config("ablation"), full=False)[0]
    base = experiments.load_config("tracking")
    assert ablation.run_base(settings, base)["duration"] == settings["duration"] < base["duration"]
    assert ablation.run_base(dict(settings, duration=None), base) is base
    with pytest.raises(ValueError, match="longer than the base"):
        ablation.run_base(dict(settings, duration=base["duration"] + 1), base)


def test_a_main_job_table_is_checked_like_the_keys_it_replaces():
    import tomllib

    from admit_course.experiments.schema import ConfigError, validate

    raw = tomllib.loads(experiments.config_path("teleop").read_text())
    for main_job, message in (({"sensitivity": {"mismatchh": [0.1]}}, "unknown key 'main_job.sensitivity.mismatchh'"),
                              ({"bandwidth": {"omega": [-1.0]}}, "main_job.bandwidth.omega values must be > 0"),
                              ({"main_job": {}}, "unknown key 'main_job.main_job'"),
                              (3, "main_job must be a table")):
        with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(".", r"\.")):
            validate(dict(raw, main_job=main_job), "teleop", "teleop.toml")
    with pytest.raises(ConfigError, match="unknown key 'main_job'"):
        validate(dict(tomllib.loads(experiments.config_path("tracking").read_text()), main_job={}), "tracking", "t.toml")


def test_only_names_unknown_parts(tmp_path, capsys):
    from admit_course.cli import main

    assert main(["reproduce", "--out", str(tmp_path), "--only", "demo", "nosuch", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--only: unknown part(s) 'nosuch'" in err and "demo" in err
    assert main(["reproduce", "--out", str(tmp_path), "--serial", "--workers", "2", "--quiet"]) == 2
    assert "--serial runs in this process" in capsys.readouterr().err


def test_serial_runs_every_part_in_this_process():
    """--serial asks each part for its runs here: the studies by ``serial``, an experiment whose runs
    leave this process only when given a scheduler by nothing."""
    from admit_course.experiments import ablation, admittance, observers, robustness, teleop, tracking

    assert R.serial_arguments(observers.run) == R.serial_arguments(robustness.run) == {"serial": True}
    assert R.serial_arguments(ablation.run) == {"serial": True}
    assert R.serial_arguments(admittance.run) == R.serial_arguments(tracking.run) == R.serial_arguments(teleop.run) == {}
    assert all(R._is_study(m) for m in (ablation, admittance, observers, robustness, teleop, tracking))
