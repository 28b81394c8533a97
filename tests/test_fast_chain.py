"""The capstone's chain in one compiled call (admit_course.loop._fast_chain) against the blocks' own methods.

Each run is taken twice on the same plant, ``simulate(..., fused=True)`` (the default) and
``fused=False`` (every step through the blocks' methods), and every signal, the metadata and the
blocks' state after the run must be equal bit for bit. Runs last 0.6 s, the tare window
[0.05, 0.25) s and the push [0.3, 0.5) s inside them.
"""
import copy

import numpy as np
import pytest

from admit_course import experiments
from admit_course.estimation.corrections import CorrectedObserver, Tare
from admit_course.experiments import admittance as expC
from admit_course.loop import _fast_chain, simulate as sim_module
from admit_course.loop.simulate import MeasurementNoise, simulate

DURATION = 0.6


@pytest.fixture(scope="module")
def cfg():
    c = copy.deepcopy(experiments.load_config("admittance"))
    c["duration"] = DURATION
    c["force"]["t_start"], c["force"]["t_end"] = 0.3, 0.5
    c["remedies"]["tare"] = [0.05, 0.25]
    return c


@pytest.fixture(scope="module")
def plant(cfg):
    p = expC.make_plant(cfg, payload=True, friction=True)
    yield p
    p.close()


def _parts(cfg, plant, case, tare=None):
    obs = expC.make_observer(case.observer, cfg, plant.fast_model, plant.dt)
    if case.tare or tare is not None:
        obs = CorrectedObserver(obs, plant.dt, tare=tare or Tare(*cfg["remedies"]["tare"]))
    adm = expC.make_admittance(case.admittance, cfg, plant, case.guard)
    ctl = expC.make_controller(case, cfg, plant, obs)
    return obs, adm, ctl


def _state(obs, adm, ctl):
    """The blocks' state after a run (what their next step would read)."""
    mo = obs.observer if isinstance(obs, CorrectedObserver) else obs
    mo = getattr(mo, "observer", mo)          # the momentum observer inside an ObserverWithFriction
    s = {"x_hat": mo.x_hat, "hat": mo._hat, "iw": mo._iw, "mdk_x": adm.admittance.x, "prev": adm._prev,
         "active": adm._active, "y": ctl.tau_ext_hat.y, "ctl_fw": ctl._fw, "tau_hat": obs.tau_hat()}
    s["counts"] = np.array([adm.limited_steps, ctl.exit_count])
    if isinstance(obs, CorrectedObserver):
        s.update(bias=obs.bias, sum=obs._sum, raw=obs._raw, corr=np.array([obs._k, obs._count]))
    return s


def _both(cfg, plant, case, forces=None, noise=None, tare=None, count=None, change=None):
    """The run of ``case`` fused and not: ``(fused result, its state), (blocks' result, their state)``
    (``change(obs, adm, ctl)`` called on each side's blocks before its run)."""
    out = []
    for fused in (True, False):
        obs, adm, ctl = _parts(cfg, plant, case, tare)
        if change is not None:
            change(obs, adm, ctl)
        res = simulate(plant, ctl, expC.make_reference(cfg), DURATION, observer=obs, admittance=adm,
                       forces=[expC.make_force(cfg)] if forces is None else forces, noise=noise, q0=cfg["q0"],
                       qd0=cfg["qd0"], fused=fused)
        out.append((res, _state(obs, adm, ctl)))
    return out


def _assert_same(a, b):
    (ra, sa), (rb, sb) = a, b
    assert sorted(ra.signals) == sorted(rb.signals)
    assert ra.meta == rb.meta
    assert np.array_equal(ra.t, rb.t)
    for key in ra.signals:
        assert ra[key].dtype == rb[key].dtype and np.array_equal(ra[key], rb[key]), key
    assert sorted(sa) == sorted(sb)
    for key in sa:
        assert np.array_equal(sa[key], sb[key]), key


@pytest.fixture()
def stages(monkeypatch):
    """How far the chain took each step (a count per stage)."""
    seen = []
    step = _fast_chain.Chain.step

    def counted(self, *args):
        out = step(self, *args)
        seen.append(out[0])
        return out

    monkeypatch.setattr(_fast_chain.Chain, "step", counted)
    return seen


@pytest.mark.parametrize("name", ["payload_tare", "clean_riccati", "noisy_riccati"])
def test_chain_gives_the_blocks_signals_bit_for_bit(cfg, plant, stages, name):
    """The capstone's run (tared or not, with measurement noise or not): the chain takes every step
    after the first, and the signals and the blocks' state are theirs, bit for bit."""
    case = expC.CASES[name]
    noise = MeasurementNoise(**{k: cfg["noise"][k] for k in ("q_std", "qd_std", "seed")}) if case.noise else None
    fused, blocks = _both(cfg, plant, case, noise=noise)
    steps = int(round(DURATION / plant.dt))
    assert stages == [_fast_chain.CONTROLLED] * (steps - 1)
    _assert_same(fused, blocks)
    res = fused[0]
    assert np.abs(res["tau_ext_hat"]).max() > 0.1 and np.abs(res["q_r"] - res["q_d"]).max() > 1e-4   # the push acts
    if case.tare:
        assert res["tare_open"][0] == 1.0 and res["tare_open"][-1] == 0.0


@pytest.fixture()
def chains(monkeypatch):
    """The chains the runs planned."""
    planned = []
    plan = _fast_chain.plan

    def kept(*args):
        planned.append(plan(*args))
        return planned[-1]

    monkeypatch.setattr(_fast_chain, "plan", kept)
    return planned


def test_chain_writes_the_blocks_signals_or_leaves_them_to_the_log(cfg, plant, chains):
    """The capstone's blocks: the chain writes the step's row of their ``signals()`` too (the
    controller's views of its buffer, the raw estimate, the tare's window, the guard with no bound
    acting); a signal it does not know (one more of the controller's, not a view of its buffer)
    leaves every block's signals to the log. Both bit for bit the blocks' own values."""
    case = expC.CASES["payload_tare"]
    _assert_same(*_both(cfg, plant, case))
    n = plant.n
    assert chains[0].writes_signals and chains[0]._scodes.shape == (7 * n + 2, 2)  # 5 rows, rho, raw, tare, guard

    def one_more(obs, adm, ctl):
        ctl.signals = lambda: dict(ctl._sig, gain_trace=np.full(n, 2.0))

    chains.clear()
    fused, blocks = _both(cfg, plant, case, change=one_more)
    _assert_same(fused, blocks)
    assert chains[0] is not None and not chains[0].writes_signals
    assert np.all(fused[0]["gain_trace"] == 2.0) and np.array_equal(fused[0]["eta"], blocks[0]["eta"])


def test_chain_on_a_rigid_body_model_with_friction_bit_for_bit(cfg, plant, stages, monkeypatch):
    """The seven-joint capstone's observer (experiment teleop) on this plant: the momentum observer
    on the compiled rigid-body model, with a friction model in its momentum balance
    (ObserverWithFriction), tared: the chain takes every step, bit for bit the blocks' values."""
    from admit_course.estimation.friction_in_model import ObserverWithFriction
    from admit_course.estimation.observer import MomentumObserver
    from admit_course.robot._fast_rigid_body import FastRigidBodyModel
    from admit_course.robot.baxter import JointFriction

    o = cfg["observer"]

    def make_observer(kind, c, model, dt):
        raw = MomentumObserver.from_bandwidth(FastRigidBodyModel(plant.model), dt, o["omega"], R=o["R"],
                                              A_tau=o["A_tau"], discretization=o["discretization"])
        return ObserverWithFriction(raw, JointFriction((0.6, 0.5), (0.2, 0.1), 0.02))

    monkeypatch.setattr(expC, "make_observer", make_observer)
    fused, blocks = _both(cfg, plant, expC.CASES["payload_tare"])
    assert stages == [_fast_chain.CONTROLLED] * (int(round(DURATION / plant.dt)) - 1)
    _assert_same(fused, blocks)


def test_chain_leaves_the_acting_guard_and_the_funnel_to_the_blocks(cfg, plant, stages):
    """A push that drives the joints against the guard's rate bound and out of the funnel: the
    steps where a bound acts go through the guard's full path, and the funnel exits are counted."""
    c = copy.deepcopy(cfg)
    c["guard"]["max_speed"] = [0.3, 0.3]
    f = c["force"]
    force = expC.ExternalForce(force=(0.0, -60.0, -60.0), t_start=f["t_start"], t_end=f["t_end"], link=f["link"])
    fused, blocks = _both(c, plant, expC.CASES["payload_tare"], forces=[force])
    _assert_same(fused, blocks)
    limited, exits = fused[1]["counts"]
    assert limited > 0 and exits > 0
    assert _fast_chain.OBSERVED in stages and _fast_chain.CONTROLLED in stages


def test_chain_leaves_an_empty_tare_window_to_the_observer(cfg, plant):
    """A tare window that holds no sample at this dt: the observer's own error, fused or not."""
    messages = []
    for fused in (True, False):
        obs, adm, ctl = _parts(cfg, plant, expC.CASES["clean_riccati"], tare=Tare(0.0031, 0.0032))
        with pytest.raises(ValueError, match="holds no sample") as err:
            simulate(plant, ctl, expC.make_reference(cfg), DURATION, observer=obs, admittance=adm, q0=cfg["q0"],
                     fused=fused)
        messages.append(str(err.value))
    assert messages[0] == messages[1]


def test_plan_takes_only_the_compiled_chain(cfg, plant):
    """Blocks on their readable backends, a dead band, a subclass: no chain (the blocks' methods)."""
    case = expC.CASES["payload_tare"]

    def ready(c, **kw):
        obs, adm, ctl = _parts(c, plant, case)
        for k, v in kw.items():
            setattr(obs, k, v)
        simulate(plant, ctl, expC.make_reference(c), 2 * plant.dt, observer=obs, admittance=adm, q0=c["q0"])
        return obs, adm, ctl

    sampled = tuple(np.zeros((2, plant.n)) for _ in range(3))
    log = sim_module._Log(2, plant.n, plant, [], noisy=False, sampled=sampled, admittance=True)
    assert isinstance(_fast_chain.plan(plant, None, *ready(cfg), log), _fast_chain.Chain)
    assert _fast_chain.plan(plant, None, *ready(dict(cfg, backend="numpy")), log) is None
    assert _fast_chain.plan(plant, None, *ready(cfg, dead_band=np.array([0.2, 0.2])), log) is None
    called = sim_module._Log(2, plant.n, plant, [], noisy=False, sampled=None, admittance=True)
    assert _fast_chain.plan(plant, None, *ready(cfg), called) is None     # a reference called at every step

    class Observer(CorrectedObserver):
        pass

    obs, adm, ctl = ready(cfg)
    obs.__class__ = Observer
    assert _fast_chain.plan(plant, None, obs, adm, ctl, log) is None


def test_runner_stages_are_the_chain_s():
    assert (sim_module._NONE, sim_module._OBSERVED, sim_module._CONTROLLED) == \
        (_fast_chain.NONE, _fast_chain.OBSERVED, _fast_chain.CONTROLLED)


#: a process of its own: the capstone's runs with and without measurement noise, on the generated
#: kernel and on the rigid-body model with friction, each through the chain and through the blocks'
#: methods; then how many signatures each compiled kernel of the loop was compiled (or loaded) for
_ONE_KIND = r'''
import copy, json
from admit_course import experiments
from admit_course.experiments import admittance as expC
from admit_course.estimation.corrections import CorrectedObserver, Tare
from admit_course.estimation.friction_in_model import ObserverWithFriction
from admit_course.estimation.observer import MomentumObserver
from admit_course.loop import _fast_chain
from admit_course.loop.simulate import MeasurementNoise, simulate
from admit_course.robot._fast_rigid_body import FastRigidBodyModel
from admit_course.robot.baxter import JointFriction
from admit_course.estimation import _fast_friction, _fast_low_pass, _fast_observer, _fast_observer_rigid
from admit_course.control import _fast_law
from admit_course.admittance import _fast_admittance

cfg = copy.deepcopy(experiments.load_config("admittance"))
cfg["duration"], cfg["force"]["t_start"], cfg["force"]["t_end"] = 0.2, 0.05, 0.15
cfg["remedies"]["tare"] = [0.02, 0.04]
plant = expC.make_plant(cfg, payload=True, friction=True)
o = cfg["observer"]
noise = MeasurementNoise(**{k: cfg["noise"][k] for k in ("q_std", "qd_std", "seed")})
for rigid in (False, True):
    for measured in (None, noise):
        for fused in (True, False):
            case = expC.CASES["payload_tare"]
            if rigid:
                raw = MomentumObserver.from_bandwidth(FastRigidBodyModel(plant.model), plant.dt, o["omega"], R=o["R"],
                                                      A_tau=o["A_tau"], discretization=o["discretization"])
                obs = ObserverWithFriction(raw, JointFriction((0.6, 0.5), (0.2, 0.1), 0.02))
            else:
                obs = expC.make_observer(case.observer, cfg, plant.fast_model, plant.dt)
            obs = CorrectedObserver(obs, plant.dt, tare=Tare(*cfg["remedies"]["tare"]))
            adm = expC.make_admittance(case.admittance, cfg, plant, case.guard)
            ctl = expC.make_controller(case, cfg, plant, obs)
            simulate(plant, ctl, expC.make_reference(cfg), cfg["duration"], observer=obs, admittance=adm,
                     forces=[expC.make_force(cfg)], noise=measured, q0=cfg["q0"], qd0=cfg["qd0"], fused=fused)
kernels = {"chain": _fast_chain._chain_step, "observer (rigid)": _fast_observer_rigid._observer_step_rigid,
           "observer": _fast_observer._observer_step_packed, "friction": _fast_friction._torque_less_friction,
           "low-pass": _fast_low_pass._low_pass_step, "controller": _fast_law._law_step_packed,
           "admittance": _fast_admittance._mdk_step}
print(json.dumps({name: len(k.signatures) for name, k in kernels.items()}))
'''


def test_each_kernel_of_the_loop_is_compiled_for_one_kind_of_input():
    """With or without measurement noise, through the chain or the blocks' own methods, each
    compiled kernel the loop calls receives one kind of array, so it is compiled (or read from the
    cache) once: a read-only measurement beside a writable one, or an optional array where the
    blocks pass an array, would each be a second compilation of the kernel (seconds each, on every
    first run of the course)."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    r = subprocess.run([sys.executable, "-c", _ONE_KIND], capture_output=True, text=True, timeout=900,
                       cwd=Path(__file__).resolve().parents[1])
    assert r.returncode == 0, r.stderr[-3000:]
    counts = json.loads(r.stdout.strip().splitlines()[-1])
    assert counts == {name: 1 for name in counts}, counts
