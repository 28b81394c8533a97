"""The robustness experiment (dask.distributed runs on a LocalCluster) and the ablation experiment."""
import csv
import json
import time

import pytest

from admit_course.experiments import ablation as A
from admit_course.experiments import get, load_config
from admit_course.experiments import robustness as R
from admit_course.notebook import override


def settings(**changes):
    return override(load_config("robustness"), **{"duration": 1.0, "t_steady": 0.5, **changes})


def _square(x):
    if x == 3:
        raise ValueError("three is refused")
    return x * x


def test_registered_and_config():
    assert get("robustness") is R and get("ablation") is A
    cfg = load_config("robustness")
    assert cfg["runs"] == 200 and cfg["payload_mass"] == [0.0, 2.0] and cfg["gain_scale"] == [0.7, 1.3]
    assert load_config("ablation")["sweep"]["rho_inf"][0] == 0.005


def test_short_runs_on_a_local_cluster_write_the_table_summary_and_figure(tmp_path):
    m = R.run(settings(), tmp_path, progress=False, runs=4)
    with open(tmp_path / "runs.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["run"]) for r in rows] == [0, 1, 2, 3]
    for r in rows:
        assert 0.0 <= float(r["payload_kg"]) <= 2.0
        for j in ("e1", "w0"):
            assert 0.05 <= abs(float(r[f"e0_{j}_rad"])) <= 0.15
            assert 0.7 <= float(r[f"k2_scale_{j}"]) <= 1.3
            assert int(r[f"funnel_violations_{j}"]) >= 0
    s = m["summary"]
    assert s["runs"] == 4
    for key in ("fraction_with_violations", "fraction_with_clipping", "fraction_overshoot_above_ref49"):
        assert 0.0 <= s[key] <= 1.0
    assert json.loads((tmp_path / "metrics.json").read_text())["summary"] == s
    assert (tmp_path / "fig_robustness.png").stat().st_size > 1000


def test_draws_are_reproducible_per_run():
    base = load_config("tracking")
    a = R.draws(settings(runs=5), base)
    b = R.draws(settings(runs=3), base)
    assert a[:3] == b                                          # run i does not depend on N
    assert R.draws(settings(runs=3, seed=1), base) != b


@pytest.mark.parametrize("change, message", [
    ({"runs": 0}, r"runs must be an integer >= 1"),
    ({"payload_mass": [2.0, 0.5]}, r"payload_mass = \[2, 0.5\] is an inverted range"),
    ({"gain_scale": [1.0, 1.0]}, r"gain_scale = \[1, 1\] is an empty range"),
    ({"e0_abs": [0.1]}, r"e0_abs must be a range \[low, high\]"),
    ({"e0_abs": [0.05, 1.5]}, r"e0_abs \[0.05, 1.5\] reaches outside the funnel"),
    ({"gain_scale": [0.4, 1.3]}, r"k2 must stay > 1/2"),
    ({"t_steady": 2.0}, r"t_steady = 2 s must lie inside the run"),
])
def test_bad_settings_are_named(change, message):
    with pytest.raises(ValueError, match=message):
        R.draws(settings(**change), load_config("tracking"))


def test_bad_runs_argument_is_refused_before_a_cluster_starts(tmp_path):
    with pytest.raises(ValueError, match="runs must be an integer >= 1"):
        R.run(settings(), tmp_path, progress=False, runs=0)


def test_an_unreachable_scheduler_is_a_clear_error_within_seconds():
    t0 = time.perf_counter()
    with pytest.raises(RuntimeError, match=r"cannot reach the dask scheduler at 'tcp://127.0.0.1:9'"):
        R.map_runs(_square, [1, 2], scheduler="tcp://127.0.0.1:9", progress=False)
    assert time.perf_counter() - t0 < 15.0
    with pytest.raises(ValueError, match="--scheduler must be an address"):
        R.map_runs(_square, [1], scheduler=" ", progress=False)


def test_map_runs_keeps_the_order():
    assert R.map_runs(_square, [], progress=False) == []
    assert R.map_runs(_square, [4, 2, 5], workers=2, progress=False) == [16, 4, 25]


def test_ablation_table_and_sweep_on_short_runs(tmp_path):
    base = override(load_config("tracking"), duration=0.6, t_steady=0.3, stress={"t_start": 0.3, "t_end": 0.5})
    cfg = override(load_config("ablation"), sweep={"rho_inf": [0.01, 0.05], "p": [2.0]})
    m = A.run(cfg, tmp_path, progress=False, base=base, serial=True)   # in this process: the cluster has tests of its own
    table = {(r["variant"], r["scenario"]): r for r in m["ablation"]}
    assert sorted(table) == sorted((v, s) for v in A.VARIANTS for s in ("nominal", "payload", "stress"))
    assert len(m["sweep"]) == 3                                 # two rho_inf at p = 1, one p at rho_inf = 0.03
    assert {(p["rho_inf"], p["p"]) for p in m["sweep"]} == {(0.01, 1.0), (0.05, 1.0), (0.03, 2.0)}
    # what each variant changes is in the run it saved
    from admit_course.loop.simulate import SimResult

    off = SimResult.load(tmp_path / "runs" / "learning_off_nominal")
    assert off["weight_norm"].max() < 1e-9                       # learning off: W-hat stays ~0
    assert off.meta["config"]["network"]["theta_G"] == cfg["learning_off"]["theta"]
    on = SimResult.load(tmp_path / "runs" / "tau_hat_on_stress")
    assert on.meta["tau_hat_from_observer"] and on.meta["observer"] == "MomentumObserver"
    assert on["tau_ext_hat"][on.window(0.4, 0.5), 0].max() < -10.0   # the observer reads the push (-28 N m on e1)
    assert SimResult.load(tmp_path / "runs" / "near_initial_nominal").meta["config"]["funnel"]["near"] == "initial"
    assert SimResult.load(tmp_path / "runs" / "no_transformation_nominal").meta["controller"] == "AdaptiveNN"
    for name in ("ablation.csv", "sweep.csv"):
        assert (tmp_path / name).read_text().count("\n") >= 4
    for name in ("fig_ablation.png", "fig_prescribed_vs_achieved.png"):
        assert (tmp_path / name).stat().st_size > 1000


def test_a_task_that_repeats_an_experiment_b_run_reads_it_and_gives_the_same_metrics(monkeypatch):
    """The ablation's ``proposed`` and ``no_transformation`` rows and the sweep's configured point are
    Experiment B's runs: given those, ``one_run`` reads them and returns what it would simulate, bit
    for bit; a run of another controller, configuration, length or with τ̂ from the observer is not taken."""
    import copy

    import numpy as np

    from admit_course.experiments import tracking as T

    base = override(load_config("tracking"), duration=0.6, t_steady=0.3, stress={"t_start": 0.3, "t_end": 0.5})
    cfg = override(load_config("ablation"), sweep={"rho_inf": [0.03], "p": [2.0]})   # the configured point, one other
    runs = {T.run_name(k, s): T.run_one(k, base, scenario=s)[0] for k, s in (("proposed", "nominal"),
                                                                            ("no_transformation", "stress"))}
    tasks = A.tasks(cfg, base)
    reused = [t for t in tasks if A.repeated_run(t, runs) is not None]
    assert [t["tag"] for t in reused] == [{"variant": "proposed", "scenario": "nominal"},
                                          {"variant": "no_transformation", "scenario": "stress"},
                                          {"sweep": 0, "rho_inf": 0.03, "p": 1.0}]
    fresh = [A.one_run(t) for t in reused]

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated a run it was given")

    monkeypatch.setattr(T, "run_one", no_simulation)
    for t, f in zip(reused, fresh):
        np.testing.assert_equal(A.one_run(t, runs=runs), f)
    monkeypatch.undo()
    nominal = reused[0]
    assert A.repeated_run(nominal, {"proposed": runs["no_transformation_stress"]}) is None   # another run under its name
    for change in ({"config": override(base, network={"theta_G": 1e-12})}, {"duration": 0.5}, {"noise": {"q_std": 1e-4}}):
        other = copy.copy(runs["proposed"])
        other.meta = dict(other.meta, **change)
        assert A.repeated_run(nominal, {"proposed": other}) is None, change
    assert A.repeated_run(nominal, {"proposed": copy.copy(runs["proposed"])}) is not None
    on = next(t for t in tasks if t["tag"] == {"variant": "tau_hat_on", "scenario": "nominal"})
    assert A.repeated_run(on, runs) is None


def test_command_takes_runs_and_scheduler_and_names_bad_ones(tmp_path, capsys):
    from admit_course.cli import main

    assert main(["experiment", "robustness", "--runs", "0", "--out", str(tmp_path), "--quiet"]) == 2
    assert "--runs must be a whole number from 1 to 100,000, got 0" in capsys.readouterr().err
    assert main(["experiment", "tracking", "--runs", "3", "--out", str(tmp_path), "--quiet"]) == 2
    assert "--runs does not apply to experiment 'tracking'" in capsys.readouterr().err
    t0 = time.perf_counter()
    assert main(["experiment", "robustness", "--runs", "2", "--scheduler", "tcp://127.0.0.1:9",
                 "--out", str(tmp_path), "--quiet"]) == 2
    assert "cannot reach the dask scheduler at 'tcp://127.0.0.1:9'" in capsys.readouterr().err
    assert time.perf_counter() - t0 < 15.0
    assert not (tmp_path / "metrics.json").exists()


def _worker_settings():
    import os

    import dask

    return (os.environ.get("MALLOC_TRIM_THRESHOLD_"), dask.config.get("distributed.worker.profile.enabled"),
            dask.config.get("distributed.admin.tick.interval"))


def test_the_local_clusters_workers_run_without_the_dashboards_instruments_and_this_process_keeps_its_settings():
    """The workers of ``client(workers=...)`` start with the profiler off, a 1 s health tick and
    glibc's own trimming (no ``MALLOC_TRIM_THRESHOLD_``); this process's dask settings are its own."""
    import dask
    import distributed  # noqa: F401 - its settings' defaults

    from admit_course.loop.studies import QUIET_WORKERS

    keys = [*QUIET_WORKERS, "distributed.nanny.pre-spawn-environ"]
    before = {k: dask.config.get(k) for k in keys}
    with R.client(workers=1) as c:
        assert list(c.run(_worker_settings).values()) == [(None, False, "1s")]
    assert {k: dask.config.get(k) for k in keys} == before


def _blas_threads() -> list:
    from threadpoolctl import threadpool_info

    import numpy  # noqa: F401 - its BLAS loaded

    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


def test_this_process_uses_one_blas_thread_while_its_local_cluster_runs():
    """The cluster's processes take the cores: this process's BLAS uses one thread while the
    LocalCluster of ``client()`` runs, as its workers' do, and its own count after."""
    import os

    before = _blas_threads()
    assert before
    if max(before) == 1 and (os.cpu_count() or 1) > 1:   # a machine or environment that sets one already
        pytest.skip(f"this process's BLAS has one thread already ({before})")
    with R.client(workers=1) as c:
        assert _blas_threads() == [1] * len(before)
        assert all(v and set(v) == {1} for v in c.run(_blas_threads).values())   # (the BLAS libraries each loaded)
    assert _blas_threads() == before


def test_a_scheduler_this_process_has_a_client_of_is_used_through_that_client_and_raises_a_tasks_error():
    """The parts of a job in threads of one process share the job's client (one client per
    process): ``client(address)`` gives it back and leaves it open for its owner; a task's
    exception is raised by ``map_runs`` (on that cluster, one worker)."""
    with R.client(workers=1) as c:
        assert c is not None
        with R.client(c.scheduler.address) as again:
            assert again is c
        with pytest.raises(ValueError, match="three is refused"):
            R.map_runs(_square, [1, 3], scheduler=c.scheduler.address, progress=False)
        assert c.status == "running"
        assert R.map_runs(_square, [2, 4], scheduler=c.scheduler.address, progress=False) == [4, 16]
