"""admit_course.notebook: data paths, configuration overrides and call timing used by notebooks 00-06."""
import json

import pytest

from admit_course.experiments import REPO_ROOT, load_config
from admit_course.notebook import DATA, data_path, override, time_per_call_us

NOTEBOOKS = sorted((REPO_ROOT / "notebooks").glob("0[0-6]_*.ipynb"))


# --- data_path ---------------------------------------------------------------------------------

def test_data_folder_is_the_repositorys(monkeypatch, tmp_path):
    assert DATA == REPO_ROOT / "data"
    monkeypatch.chdir(tmp_path)                    # the notebook's working directory does not matter
    assert data_path("recordings", "fig8_static.csv") == REPO_ROOT / "data" / "recordings" / "fig8_static.csv"
    assert data_path("kinect").is_dir()
    assert data_path("kinect", "Ges06_chickenwing.csv").is_file()
    assert data_path("experiments", "tracking.toml").is_file()
    assert data_path("recordings/fig9_elbow.csv") == data_path("recordings", "fig9_elbow.csv")


def test_data_path_names_what_is_there_when_a_file_is_missing():
    with pytest.raises(FileNotFoundError, match="fig8_static.csv") as info:
        data_path("recordings", "no_such_recording.csv")
    assert "no_such_recording.csv" in str(info.value)
    with pytest.raises(FileNotFoundError, match="recordings"):
        data_path("no_such_folder", "x.csv")       # the nearest existing folder (data/) is listed


@pytest.mark.parametrize("parts", [(), ("",), ("  ",), ("..", "README.md"), ("recordings", "../../pyproject.toml"),
                                   ("/etc/passwd",), (3,), (None,)])
def test_data_path_refuses_paths_outside_data(parts):
    with pytest.raises(ValueError):
        data_path(*parts)


# --- override ----------------------------------------------------------------------------------

def test_override_changes_only_the_named_keys_and_copies():
    cfg = {"duration": 20.0, "q0": [0.0, 0.1], "network": {"gamma_M": 0.03, "gamma_G": 0.001, "inner": {"a": 1, "b": 2}}}
    out = override(cfg, duration=4.0, network={"gamma_G": 0.5, "inner": {"b": 3}})
    assert out == {"duration": 4.0, "q0": [0.0, 0.1], "network": {"gamma_M": 0.03, "gamma_G": 0.5, "inner": {"a": 1, "b": 3}}}
    assert cfg == {"duration": 20.0, "q0": [0.0, 0.1], "network": {"gamma_M": 0.03, "gamma_G": 0.001, "inner": {"a": 1, "b": 2}}}
    out["q0"].append(9.0)                          # a deep copy: the original's lists are not shared
    assert cfg["q0"] == [0.0, 0.1]
    assert override(cfg) == cfg and override(cfg) is not cfg


def test_override_replaces_a_value_that_is_not_a_table():
    cfg = {"reference": {"start": [0.1, 0.2]}, "gains": {"k1": [12.0, 1.0]}}
    new = [1.0, 2.0]
    out = override(cfg, gains={"k1": new})
    assert out["gains"]["k1"] == new and out["gains"]["k1"] is not new
    assert override(cfg, reference=None)["reference"] is None


@pytest.mark.parametrize("changes, where", [({"durration": 4.0}, "'durration'"),
                                            ({"network": {"gamma_X": 1.0}}, "'network.gamma_X'"),
                                            ({"network": {"inner": {"c": 1}}}, "'network.inner.c'")])
def test_override_refuses_keys_the_configuration_does_not_have(changes, where):
    cfg = {"duration": 20.0, "network": {"gamma_G": 0.001, "inner": {"a": 1}}}
    with pytest.raises(KeyError) as info:
        override(cfg, **changes)
    assert where in str(info.value)
    assert cfg == {"duration": 20.0, "network": {"gamma_G": 0.001, "inner": {"a": 1}}}


def test_override_on_the_shipped_tracking_configuration():
    cfg = load_config("tracking")
    out = override(cfg, network={"gamma_M": 0.5, "gamma_C": 0.5, "gamma_G": 0.5})
    assert [out["network"][k] for k in ("gamma_M", "gamma_C", "gamma_G")] == [0.5, 0.5, 0.5]
    assert {k: v for k, v in out["network"].items() if not k.startswith("gamma")} == \
        {k: v for k, v in cfg["network"].items() if not k.startswith("gamma")}
    assert load_config("tracking") == cfg          # the file and the loaded dict are untouched


# --- time_per_call_us --------------------------------------------------------------------------

def test_time_per_call_counts_every_call_and_returns_microseconds():
    calls = []
    us = time_per_call_us(calls.append, 1, reps=7, rounds=3)
    assert len(calls) == 21 and isinstance(us, float) and 0.0 < us < 1e6


@pytest.mark.parametrize("kw", [{"reps": 0}, {"rounds": 0}, {"reps": 1.5}, {"rounds": True}, {"reps": -3}])
def test_time_per_call_refuses_bad_counts(kw):
    with pytest.raises(ValueError):
        time_per_call_us(lambda: None, **kw)


# --- the figures the notebooks' plotting code moved into ------------------------------------

def test_figures_of_notebooks_02_05_06_draw_what_they_are_given():
    import numpy as np

    from admit_course.control.performance import Funnel, paper_transform, transform
    from admit_course.control.plots import fig_fit_errors, fig_rbf_widths, fig_sigma_modification, fig_transformation
    from admit_course.estimation.plots import fig_momentum_prediction

    t = np.linspace(0, 1, 50)
    p = np.c_[np.sin(t), np.cos(t)]
    fig = fig_momentum_prediction(t, p, p + 1e-3, ("e1", "w0"))
    assert len(fig.axes) == 2 and [ax.get_ylabel() for ax in fig.axes] == ["e1 (kg m²/s)", "w0 (kg m²/s)"]
    x = np.linspace(-1, 1, 20)
    fig = fig_rbf_widths(x, x ** 2, {0.5: (np.ones((20, 3)), x ** 2 + 0.1), 2.0: (np.ones((20, 3)), x ** 2)})
    assert len(fig.axes) == 2 and "max err 0.100" in fig.axes[0].get_title() and "max err 0.000" in fig.axes[1].get_title()
    fig = fig_fit_errors([4, 9], {"G(q)": {1.0: [0.2, 0.1], 2.0: [0.02, 0.01]}, "M(q)": {1.0: [0.1, 0.05]}},
                         {"G(q)": "N m", "M(q)": "kg m²"})
    assert [len(ax.lines) for ax in fig.axes] == [2, 1]
    res = {0.5: _Res(t, weight_norm=np.ones((50, 2)), q=p, q_r=p + 1e-3)}
    fig = fig_sigma_modification(res)
    assert np.allclose(fig.axes[0].lines[0].get_ydata(), 2.0) and np.allclose(fig.axes[1].lines[0].get_ydata(), 1.0)
    funnel = Funnel(rho0=0.2, rho_inf=0.03, p=1.0, sigma=5.0)
    fig = fig_transformation(funnel, lambda x: paper_transform(x, 5.0, 1.0), lambda x: transform(x, 5.0, 1.0))
    assert len(fig.axes) == 2 and fig.axes[1].get_ylim() == pytest.approx((-1.05, 1.05))


class _Res(dict):
    """A stand-in for a SimResult: signals by key, the time grid as ``t``."""

    def __init__(self, t, **signals):
        super().__init__(signals)
        self.t = t


# --- the notebooks call the helpers instead of carrying plumbing -------------------------------

PLUMBING = ["Path.cwd", "os.getcwd", "tempfile", "RUNNING_AS_TEST", "PYTEST_CURRENT_TEST", "os.environ",
            "matplotlib.use(", "perf_counter", "../shared", "dict(cfg"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebooks_00_to_06_hold_no_plumbing(path):
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    assert not [w for w in PLUMBING if w in code]


def test_the_notebooks_00_to_06_are_found():
    assert [p.name[:2] for p in NOTEBOOKS] == ["00", "01", "02", "03", "04", "05", "06"]
