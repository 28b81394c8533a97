"""The closed-loop runner and the first controllers."""
import numpy as np
import pytest

from admit_course.robot.baxter import ExternalForce
from admit_course.control.classic import ComputedTorque, PDGravity
from admit_course.teleop.reference import SinusoidReference
from admit_course.checks import ArgumentError
from admit_course.loop.simulate import MeasurementNoise, SimResult, simulate

REF = SinusoidReference(offset=[0.8, 0.1], amplitude=[0.3, 0.3], period=[4.0, 4.0])


def test_computed_torque_tracks_the_reference(baxter):
    res = simulate(baxter, ComputedTorque(baxter.fast_model), REF, 3.0, q0=REF(0.0)[0], qd0=REF(0.0)[1])
    e = res["q"] - res["q_d"]
    # exact model, exact initial state: the error stays at the integrator's level
    assert np.abs(e).max() < 1e-3
    assert res.meta["clip_steps"] == 0


def test_pd_gravity_steady_tracking_error(baxter):
    res = simulate(baxter, PDGravity(baxter.fast_model, kp=[400, 100], kd=[40, 5]), REF, 4.0)
    e = res["q"] - res["q_d"]
    steady = res.t >= 2.0
    assert np.abs(e[steady]).max(axis=0) == pytest.approx([0, 0], abs=0.02)


def test_logs_every_signal_and_round_trips(baxter, tmp_path):
    f = ExternalForce((0.0, 0.0, -10.0), t_start=0.2, t_end=0.4)
    res = simulate(baxter, PDGravity(baxter.model), REF, 0.5, forces=[f], noise=MeasurementNoise(1e-4, 1e-3, seed=3))
    for key in ("q", "qd", "q_meas", "qd_meas", "q_d", "qd_d", "qdd_d", "q_r", "qd_r", "qdd_r",
                "tau", "tau_applied", "clipped", "tau_ext", "tau_ext_hat"):
        assert res[key].shape == (500, 2), key
    assert res.t[0] == 0.0 and res.t[-1] == pytest.approx(0.499)
    on = res.window(0.2, 0.4)
    assert np.all(np.abs(res["tau_ext"][on, 1]) > 1.0) and np.all(res["tau_ext"][~on] == 0.0)
    assert np.array_equal(res["q_r"], res["q_d"])  # no admittance
    assert np.std(res["q_meas"] - res["q"]) == pytest.approx(1e-4, rel=0.1)
    res.save(tmp_path / "run")
    back = SimResult.load(tmp_path / "run")
    assert np.array_equal(back["q"], res["q"]) and back.meta["forces"][0]["t_start"] == 0.2
    # seeded: same noise again
    again = simulate(baxter, PDGravity(baxter.model), REF, 0.5, forces=[f], noise=MeasurementNoise(1e-4, 1e-3, seed=3))
    assert np.array_equal(again["q_meas"], res["q_meas"])


class _Counter:
    """Observer/admittance stand-ins that record the protocol calls."""

    def __init__(self, name="counter"):
        self.calls, self.name = [], name

    def reset(self, *a):
        self.calls.append("reset")

    def update(self, q, qd, tau):
        self.calls.append("update")
        return np.array([0.0, 1.0])

    def step(self, q_d, qd_d, qdd_d, tau_hat):
        self.calls.append(("step", tuple(tau_hat)))
        return q_d + 0.01 * tau_hat, qd_d, qdd_d

    def signals(self):
        return {self.name: len(self.calls)}


def test_observer_and_admittance_protocol(baxter):
    obs, adm = _Counter("observer_calls"), _Counter("admittance_calls")
    res = simulate(baxter, PDGravity(baxter.model), REF, 0.01, observer=obs, admittance=adm)
    assert obs.calls[0] == "reset" and obs.calls.count("update") == 9
    assert adm.calls[0] == "reset" and adm.calls[1] == ("step", (0.0, 0.0)) and adm.calls[2] == ("step", (0.0, 1.0))
    assert np.allclose(res["q_r"][1:] - res["q_d"][1:], [0.0, 0.01])
    assert res["observer_calls"].shape == res["admittance_calls"].shape == (10,)
    assert res["admittance_calls"][-1] == len(adm.calls) and res["observer_calls"][-1] == len(obs.calls)


class _Seen:
    """A controller that records whether each measurement it is handed may be written to."""

    def __init__(self, model):
        self.inner, self.writeable = PDGravity(model), set()

    def __call__(self, t, q, qd, q_d, qd_d, qdd_d):
        self.writeable.update((q.flags.writeable, qd.flags.writeable))
        return self.inner(t, q, qd, q_d, qd_d, qdd_d)


@pytest.mark.parametrize("noise", [None, MeasurementNoise(1e-4, 1e-3, seed=3)], ids=["plant", "noisy"])
def test_the_blocks_see_read_only_measurements_with_or_without_noise(baxter, noise):
    """The plant's q and q̇ are read-only; the noisy measurement is too, so a block cannot change
    what it was handed, and a compiled kernel sees one kind of array in either case."""
    seen = _Seen(baxter.model)
    simulate(baxter, seen, REF, 0.01, noise=noise)
    assert seen.writeable == {False}
    q_m, qd_m = MeasurementNoise(1e-4, 1e-3, seed=3).sampler(baxter.n)(baxter.q, baxter.qd)
    assert not q_m.flags.writeable and not qd_m.flags.writeable


def test_a_blocks_signal_may_not_overwrite_the_log(baxter):
    """A block's signal named like the runner's own (``q``) or another block's is refused."""
    with pytest.raises(ValueError, match=r"_Counter.signals\(\) may not use the name 'q': it is one of the runner's own signals"):
        simulate(baxter, PDGravity(baxter.model), REF, 0.01, observer=_Counter("q"))
    with pytest.raises(ValueError, match=r"may not use the name 'tau_applied'"):
        simulate(baxter, PDGravity(baxter.model), REF, 0.01, admittance=_Counter("tau_applied"))
    with pytest.raises(ValueError, match=r"_Counter.signals\(\) may not use the name 'calls': it is _Counter's signal; rename it"):
        simulate(baxter, PDGravity(baxter.model), REF, 0.01, observer=_Counter("calls"), admittance=_Counter("calls"))


class _Shifty(_Counter):
    def signals(self):
        return {"x": np.zeros(1 + len(self.calls) // 3)}


def test_a_signal_that_changes_shape_or_is_not_a_number_is_named(baxter):
    with pytest.raises(ValueError, match=r"_Shifty.signals\(\)\['x'\] must keep one shape of numbers \(1,\), got .* at step 2"):
        simulate(baxter, PDGravity(baxter.model), REF, 0.01, observer=_Shifty())
    word = type("Word", (_Counter,), {"signals": lambda self: {"w": "abc"}})
    with pytest.raises(ValueError, match=r"Word.signals\(\)\['w'\] must be numbers, got 'abc'"):
        simulate(baxter, PDGravity(baxter.model), REF, 0.01, observer=word())


def test_wrong_arguments_of_the_runner_are_named(baxter):
    from admit_course.robot.baxter import ExternalForce as F

    pd = PDGravity(baxter.model)
    with pytest.raises(TypeError, match=r"forces must be a sequence of ExternalForce \(e.g. \[force\]\)"):
        simulate(baxter, pd, REF, 0.01, forces=F((0.0, 0.0, 1.0)))
    with pytest.raises(TypeError, match=r"forces\[0\] must be an ExternalForce, got 1.0"):
        simulate(baxter, pd, REF, 0.01, forces=[1.0])
    with pytest.raises(TypeError, match=r"noise must be a MeasurementNoise or None, got 0.1"):
        simulate(baxter, pd, REF, 0.01, noise=0.1)
    with pytest.raises(TypeError, match=r"meta must be a dict or None, got list"):
        simulate(baxter, pd, REF, 0.01, meta=[1, 2])
    two = lambda t: REF(t)[:2]  # noqa: E731
    with pytest.raises(ArgumentError, match=r"reference must return \(q_d, qd_d, qdd_d\), got 2 values at step 0"):
        simulate(baxter, pd, two, 0.01)
    with pytest.raises(ArgumentError, match=r"reference must return \(q_d, qd_d, qdd_d\), got None at step 0"):
        simulate(baxter, pd, lambda t: None, 0.01)
    adm = type("TwoOut", (_Counter,), {"step": lambda self, q_d, qd_d, qdd_d, tau: (q_d, qd_d)})
    with pytest.raises(ArgumentError, match=r"admittance must return \(q_r, qd_r, qdd_r\), got 2 values at step 0"):
        simulate(baxter, pd, REF, 0.01, admittance=adm())
    with pytest.raises(ValueError, match=r"duration 1000000000000.0 s is 1000000000000000 steps of dt = 0.001 s: the log \(about .* GB\) "
                                         r"cannot be allocated; shorten the run"):
        simulate(baxter, pd, REF, 1e12)


def test_bad_controller_output_names_step_and_time(baxter):
    with pytest.raises(ArgumentError, match=r"^controller torque contains non-finite values: \[nan +0\.\] at step 0 \(t = 0.000 s\)$"):
        simulate(baxter, lambda *a: np.array([np.nan, 0.0]), REF, 0.1)
    with pytest.raises(ArgumentError, match=r"^controller torque must have shape \(2,\), got \(3,\) at step 0 \(t = 0.000 s\)$"):
        simulate(baxter, lambda *a: np.zeros(3), REF, 0.1)
    late = lambda t, *a: np.array([0.0, np.inf]) if t > 0.0025 else np.zeros(2)  # noqa: E731
    with pytest.raises(ValueError, match=r"controller torque contains non-finite values: .* at step 3 \(t = 0.003 s\)"):
        simulate(baxter, late, REF, 0.1)
    # a well-formed sequence is converted, not refused
    assert simulate(baxter, lambda *a: [0.0, 1.0], REF, 0.01)["tau"][-1].tolist() == [0.0, 1.0]


def test_bad_arguments(baxter):
    with pytest.raises(ValueError, match="duration must be a finite number > 0, got 0.0"):
        simulate(baxter, PDGravity(baxter.model), REF, 0.0)
    with pytest.raises(ValueError, match=r"duration must be a finite number > 0, got '1' \(str\)"):
        simulate(baxter, PDGravity(baxter.model), REF, "1")
    with pytest.raises(ValueError, match="q_std"):
        MeasurementNoise(q_std=-1.0)
    with pytest.raises(ValueError, match=r"MeasurementNoise.qd_std must be a finite number >= 0, got '1' \(str\)"):
        MeasurementNoise(qd_std="1")
    with pytest.raises(ValueError, match="MeasurementNoise.seed must be an integer >= 0, got -1"):
        MeasurementNoise(seed=-1)
    with pytest.raises(ValueError, match="MeasurementNoise.seed must be an integer >= 0, got 1.5"):
        MeasurementNoise(seed=1.5)
    with pytest.raises(ValueError, match="kp gains"):
        PDGravity(baxter.model, kp=[1.0, -1.0])


def test_save_keeps_dots_in_the_name(baxter, tmp_path):
    res = simulate(baxter, PDGravity(baxter.model), REF, 0.01)
    npz, js = res.save(tmp_path / "run_1.5s")
    assert npz.name == "run_1.5s.npz" and js.name == "run_1.5s.json"
    assert SimResult.load(tmp_path / "run_1.5s").t.size == 10


class _BadReference:
    def __init__(self, which, value):
        self.which, self.value = which, value

    def __call__(self, t):
        out = [np.zeros(2), np.zeros(2), np.zeros(2)]
        out[self.which] = self.value
        return tuple(out)


@pytest.mark.parametrize("which, name", [(0, "q_d"), (1, "qd_d"), (2, "qdd_d")])
def test_bad_reference_output_is_refused(baxter, which, name):
    with pytest.raises(ArgumentError, match=rf"reference {name} contains non-finite values: .* at step 0 \(t = 0.000 s\)"):
        simulate(baxter, PDGravity(baxter.model), _BadReference(which, np.array([np.nan, 0.0])), 0.01)
    with pytest.raises(ArgumentError, match=rf"reference {name} must have shape \(2,\), got \(3,\) at step 0"):
        simulate(baxter, PDGravity(baxter.model), _BadReference(which, np.zeros(3)), 0.01)


class _BadSampledReference(_BadReference):
    def sample(self, t):
        out = [np.zeros((t.size, 2)) for _ in range(3)]
        out[self.which] = self.value
        return tuple(out)


def test_bad_sampled_reference_is_refused(baxter):
    with pytest.raises(ArgumentError, match=r"reference.sample qd_d must have shape \(10, 2\), got \(10, 3\)"):
        simulate(baxter, PDGravity(baxter.model), _BadSampledReference(1, np.zeros((10, 3))), 0.01)
    with pytest.raises(ArgumentError, match=r"reference.sample qdd_d contains non-finite values"):
        simulate(baxter, PDGravity(baxter.model), _BadSampledReference(2, np.full((10, 2), np.nan)), 0.01)


def test_bad_admittance_output_is_refused(baxter):
    class Bad(_Counter):
        def step(self, q_d, qd_d, qdd_d, tau_hat):
            return q_d, qd_d, np.array([np.inf, 0.0])

    with pytest.raises(ArgumentError, match=r"admittance qdd_r contains non-finite values: \[inf +0\.\] at step 0 \(t = 0.000 s\)"):
        simulate(baxter, PDGravity(baxter.model), REF, 0.01, admittance=Bad())


def test_bad_observer_estimate_is_refused(baxter):
    class Bad(_Counter):
        def update(self, q, qd, tau):
            return np.zeros(3)

    with pytest.raises(ArgumentError, match=r"observer estimate must have shape \(2,\), got \(3,\) at step 1 \(t = 0.001 s\)"):
        simulate(baxter, PDGravity(baxter.model), REF, 0.01, observer=Bad())


def test_signals_whose_names_change_are_logged_where_given(baxter):
    """A block's ``signals()`` may change its names: each name gets one array, zero at the
    steps where it was not given."""
    class Changing(_Counter):
        def signals(self):
            n = self.calls.count("update")
            return {"n": n} if n % 2 else {"n": n, "even": np.array([1.0, float(n)])}

    res = simulate(baxter, PDGravity(baxter.model), REF, 0.006, observer=Changing())
    assert res["n"].tolist() == [0, 1, 2, 3, 4, 5]
    assert res["even"].tolist() == [[1.0, 0.0], [0.0, 0.0], [1.0, 2.0], [0.0, 0.0], [1.0, 4.0], [0.0, 0.0]]


def test_meta_cannot_override_the_runners_keys(baxter):
    with pytest.raises(ValueError, match=r"override the runner's own keys \['dt'\]"):
        simulate(baxter, PDGravity(baxter.model), REF, 0.01, meta={"dt": 1.0})


def test_initial_state_outside_the_limits_is_refused(baxter):
    with pytest.raises(ValueError, match=r"q\['e1'\] = 3.5 is outside the joint limits"):
        simulate(baxter, PDGravity(baxter.model), REF, 0.01, q0=[3.5, 0.0])


def test_a_block_built_for_another_step_is_refused(baxter):
    """An observer discretized for 2 ms on a 1 ms plant reads a torque where there is none; the
    runner refuses it (and a controller or an admittance of another period) before the first step."""
    from admit_course.admittance.models import MassDamperSpringAdmittance
    from admit_course.estimation.observer import MomentumObserver

    wrong = MomentumObserver(baxter.model, 2 * baxter.dt, Q_tau=1e8, R=1.0)
    with pytest.raises(ValueError, match=r"the observer \(MomentumObserver\) was built for dt = 0.002 s but the plant "
                                         r"steps dt = 0.001 s"):
        simulate(baxter, PDGravity(baxter.model), REF, 0.01, observer=wrong)
    with pytest.raises(ValueError, match=r"the admittance \(MassDamperSpringAdmittance\) was built for dt = 0.01 s"):
        simulate(baxter, PDGravity(baxter.model), REF, 0.01,
                 admittance=MassDamperSpringAdmittance(0.4, 4.0, 10.0, 0.01, n=2))
    right = MomentumObserver(baxter.model, baxter.dt, Q_tau=1e8, R=1.0)
    res = simulate(baxter, PDGravity(baxter.model), REF, 0.2, observer=right)
    assert np.abs(res["tau_ext_hat"][-1]).max() < 0.1          # no contact: the right observer reads ~0


# ----------------------------------------------------------------------------- saved runs
def _saved(baxter, tmp_path, name="run"):
    res = simulate(baxter, PDGravity(baxter.model), REF, 0.01, meta={"label": name})
    res.save(tmp_path / name)
    return res


def _write(stem, t, signals, meta):
    """Files as a careless tool would write them, with fingerprints that match (only the content is wrong)."""
    import hashlib
    import json

    from admit_course.loop.simulate import FINGERPRINT, META_FINGERPRINT, _meta_digest

    np.savez(f"{stem}.npz", t=t, **{META_FINGERPRINT: np.array(_meta_digest(meta))}, **signals)
    digest = hashlib.sha256(open(f"{stem}.npz", "rb").read()).hexdigest()
    open(f"{stem}.json", "w").write(json.dumps({**meta, FINGERPRINT: digest}))


def test_load_refuses_another_runs_metadata_and_names_the_file(baxter, tmp_path):
    from admit_course.loop.simulate import ResultFileError

    a, b = _saved(baxter, tmp_path, "a"), _saved(baxter, tmp_path, "b")
    assert SimResult.load(tmp_path / "a").meta == a.meta and SimResult.load(tmp_path / "b").meta["label"] == "b"
    # the two runs have the same signals (the same loop): only their metadata tells them apart
    assert np.array_equal(a["q"], b["q"])
    own = (tmp_path / "a.json").read_text()
    (tmp_path / "a.json").write_text((tmp_path / "b.json").read_text())
    with pytest.raises(ResultFileError, match=r"a\.json does not belong to a\.npz: the SHA-256 it records"):
        SimResult.load(tmp_path / "a")
    # its own JSON with the metadata edited (the signals file's SHA-256 left as it was)
    (tmp_path / "a.json").write_text(own.replace('"label": "a"', '"label": "b"'))
    with pytest.raises(ResultFileError, match=r"a\.json does not belong to a\.npz: its metadata is not the one"):
        SimResult.load(tmp_path / "a")
    (tmp_path / "b.json").write_text('{"dt": 0.001}')
    with pytest.raises(ResultFileError, match=r"b\.json: no 'npz_sha256' \(not written by SimResult.save\)"):
        SimResult.load(tmp_path / "b")


@pytest.mark.parametrize("damage, match", [
    ("truncated", r"c\.npz: not a readable saved run \(BadZipFile"),
    ("empty", r"c\.npz: not a readable saved run \(EOFError"),
    ("pickled", r"c\.npz: not a readable saved run \(BadZipFile: .*not a \.npz"),
    ("json_garbage", r"c\.json: not a run's metadata \(invalid JSON"),
    ("json_list", r"c\.json: not a run's metadata \(a JSON object\), got list"),
])
def test_load_of_a_damaged_file_names_it(baxter, tmp_path, damage, match):
    from admit_course.loop.simulate import ResultFileError

    _saved(baxter, tmp_path, "c")
    npz, js = tmp_path / "c.npz", tmp_path / "c.json"
    if damage == "truncated":
        npz.write_bytes(npz.read_bytes()[:100])
    elif damage == "empty":
        npz.write_bytes(b"")
    elif damage == "pickled":
        np.save(open(npz, "wb"), np.array([{"a": 1}], dtype=object), allow_pickle=True)
    elif damage == "json_garbage":
        js.write_text("{not json")
    else:
        js.write_text("[1, 2]")
    with pytest.raises(ResultFileError, match=match):
        SimResult.load(tmp_path / "c")


def test_load_of_a_missing_file_names_it(baxter, tmp_path):
    _saved(baxter, tmp_path, "d")
    (tmp_path / "d.json").unlink()
    with pytest.raises(FileNotFoundError, match=r"d\.json: no such file \(a saved run is d\.npz \+ d\.json\)"):
        SimResult.load(tmp_path / "d")


@pytest.mark.parametrize("case, match", [
    ("dt", r"the times are not spaced by dt = 0.002 s: t\[1\] - t\[0\] = 0.001 s"),
    ("short", r"signal 'q' has shape \(9, 2\): it must have 10 rows"),
    ("nan", r"signal 'q' contains non-finite values \(first at sample 3, t = 0.003 s\)"),
    ("reversed", r"t must be strictly increasing, but t\[1\] = 0.008 <= t\[0\] = 0.009"),
    ("steps", r"meta steps = 11 but t has 10 samples"),
])
def test_load_and_save_refuse_an_inconsistent_run(baxter, tmp_path, case, match):
    from admit_course.loop.simulate import ResultFileError

    res = _saved(baxter, tmp_path, "e")
    t, sig, meta = res.t.copy(), {k: v.copy() for k, v in res.signals.items()}, dict(res.meta)
    if case == "dt":
        meta["dt"] = 0.002
    elif case == "short":
        sig["q"] = sig["q"][:-1]
    elif case == "nan":
        sig["q"][3, 0] = np.nan
    elif case == "reversed":
        t = t[::-1].copy()
    else:
        meta["steps"] = 11
    _write(tmp_path / "e", t, sig, meta)
    with pytest.raises(ResultFileError, match=match) as ex:
        SimResult.load(tmp_path / "e")
    assert str(tmp_path / "e.npz") in str(ex.value)
    # and save writes nothing for such a result
    with pytest.raises(ValueError, match=match):
        SimResult(t, sig, meta).save(tmp_path / "f")
    assert not list(tmp_path.glob("f*"))


@pytest.mark.parametrize("meta, match", [
    ({"x": object()}, r"meta\['x'\] is a object .* cannot be saved as JSON and loaded back"),
    ({"x": {"y": [1.0, float("nan")]}}, r"meta\['x'\]\['y'\]\[1\] is nan \(JSON has no NaN or inf; store None\)"),
    ({3: "a"}, r"meta key 3 must be a string"),
    ({"x": np.array([1.0, np.inf])}, r"meta\['x'\] contains non-finite values"),
])
def test_save_refuses_metadata_that_would_not_load_back(baxter, tmp_path, meta, match):
    res = simulate(baxter, PDGravity(baxter.model), REF, 0.01)
    res.meta.update(meta)
    with pytest.raises(ValueError, match=match):
        res.save(tmp_path / "m")
    assert not list(tmp_path.iterdir())
