"""admit_course.admittance.guard: the joint-limit and rate guard on the admittance's q_r."""
import numpy as np
import pytest

from admit_course.admittance.models import StaticAdmittance
from admit_course.admittance.guard import GuardedAdmittance, ReferenceGuard

# dyadic step and speed: every ramp sample is exact in binary floating point
DT = 2.0**-10
V = 8.0  # rad/s -> one step moves at most V * DT = 2**-7 rad


class PassThrough:
    """An admittance that returns the reference unchanged (the guard alone acts)."""

    def __init__(self, n):
        self.n = n

    def reset(self, q_d):
        pass

    def step(self, q_d, qd_d, qdd_d, tau_hat):
        return np.asarray(q_d, float), np.asarray(qd_d, float), np.asarray(qdd_d, float)


def _drive(adm, q_d_seq, qd_d=None, qdd_d=None):
    n = q_d_seq.shape[1]
    qd_d = np.full(n, 0.123) if qd_d is None else qd_d
    qdd_d = np.full(n, -4.56) if qdd_d is None else qdd_d
    adm.reset(q_d_seq[0])
    out, act = [], []
    for q_d in q_d_seq:
        out.append(adm.step(q_d, qd_d, qdd_d, np.zeros(n)))
        act.append(adm.signals()["guard_active"].copy())
    q_r, qd_r, qdd_r = (np.array(a) for a in zip(*out))
    return q_r, qd_r, qdd_r, np.array(act)


# ---------------------------------------------------------------------------- position
def test_position_clamp_with_margin():
    g = ReferenceGuard(lower=(-1.0, -0.5), upper=(1.0, 0.5), margin=0.1)
    q, qd, qdd, active = g.apply(np.array([2.0, -3.0]), np.array([1.0, 2.0]), np.array([3.0, 4.0]), None, DT)
    np.testing.assert_array_equal(q, [0.9, -0.4])
    np.testing.assert_array_equal(active, [True, True])
    # the first step has no previous sample: a clamped joint is held (q̇_r = 0), q̈_r = 0
    np.testing.assert_array_equal(qd, [0.0, 0.0])
    np.testing.assert_array_equal(qdd, [0.0, 0.0])


def test_position_clamp_one_joint_others_unchanged():
    g = ReferenceGuard(lower=(-1.0, -0.5), upper=(1.0, 0.5), margin=0.1)
    q_r, qd_r, qdd_r = np.array([0.3, 0.45]), np.array([1.0, 2.0]), np.array([3.0, 4.0])
    q, qd, qdd, active = g.apply(q_r, qd_r, qdd_r, np.array([0.3, 0.4]), DT)
    np.testing.assert_array_equal(active, [False, True])
    assert q[0] == 0.3 and q[1] == pytest.approx(0.4)
    # the clamped joint is held at the bound: backward difference 0, q̈_r = 0
    assert qd[0] == 1.0 and qd[1] == pytest.approx(0.0, abs=1e-9)
    assert qdd[0] == 3.0 and qdd[1] == 0.0


def test_inside_the_limits_passes_everything_unchanged():
    g = ReferenceGuard(lower=(-1.0, -1.0), upper=(1.0, 1.0), margin=0.02, max_speed=V)
    q_r, qd_r, qdd_r = np.array([0.5, -0.5]), np.array([0.7, -0.2]), np.array([9.0, -9.0])
    q, qd, qdd, active = g.apply(q_r, qd_r, qdd_r, q_r - 1e-4, DT)
    assert not active.any()
    assert q is q_r and qd is qd_r and qdd is qdd_r


def test_unbounded_step_not_flagged_by_rounding():
    # 0.1 + (-0.3 - 0.1) != -0.3 in floating point: a step inside the bound must not be
    # reported as limited (nor its derivatives replaced) because of that rounding
    assert 0.1 + (-0.3 - 0.1) != -0.3
    for speed in (np.inf, 1000.0):
        g = ReferenceGuard(lower=(-1.0,), upper=(1.0,), margin=0.0, max_speed=speed)
        q, qd, qdd, active = g.apply(np.array([-0.3]), np.array([5.0]), np.array([7.0]), np.array([0.1]), 1e-3)
        assert not active.any()
        assert q[0] == -0.3 and qd[0] == 5.0 and qdd[0] == 7.0


# ---------------------------------------------------------------------------- rate
def test_rate_bound_turns_a_step_into_a_ramp():
    n_steps, k_step, height = 120, 10, 0.5
    q_d = np.zeros((n_steps, 2))
    q_d[k_step:, 0] = height       # joint 0: a step; joint 1: stays at 0
    adm = GuardedAdmittance(PassThrough(2), ReferenceGuard((-1.0, -1.0), (1.0, 1.0), 0.0, V), DT)
    q_r, qd_r, qdd_r, act = _drive(adm, q_d)
    ramp_steps = int(height / (V * DT))          # 64 samples of slope V
    k = np.arange(n_steps)
    expected = np.clip((k - k_step + 1) * V * DT, 0.0, height)
    np.testing.assert_array_equal(q_r[:, 0], expected)
    on = (k >= k_step) & (k < k_step + ramp_steps - 1)   # the last ramp sample reaches q_d: no bound acts
    np.testing.assert_array_equal(act[:, 0].astype(bool), on)
    assert not act[:, 1].any()
    # where the bound acts: slope max_speed, q̈_r = 0; elsewhere the derivatives pass unchanged
    np.testing.assert_array_equal(np.diff(q_r[k_step - 1: k_step + ramp_steps, 0]), V * DT)
    np.testing.assert_array_equal(qd_r[on, 0], V)
    np.testing.assert_array_equal(qdd_r[on, 0], 0.0)
    np.testing.assert_array_equal(qd_r[~on, 0], 0.123)
    np.testing.assert_array_equal(qdd_r[~on, 0], -4.56)
    np.testing.assert_array_equal(qd_r[:, 1], 0.123)
    np.testing.assert_array_equal(qdd_r[:, 1], -4.56)
    assert adm.limited_steps == on.sum() == ramp_steps - 1
    adm.reset(np.zeros(2))
    assert adm.limited_steps == 0


def test_per_joint_speed_and_negative_step():
    g = ReferenceGuard((-1.0, -1.0), (1.0, 1.0), 0.0, max_speed=(V, V / 2))
    q, qd, qdd, active = g.apply(np.array([-0.5, 0.5]), np.zeros(2), np.ones(2), np.zeros(2), DT)
    np.testing.assert_array_equal(q, [-V * DT, V / 2 * DT])
    np.testing.assert_array_equal(qd, [-V, V / 2])
    np.testing.assert_array_equal(qdd, [0.0, 0.0])
    assert active.all()


def test_limited_steps_count_position_and_rate():
    # one step moves at most 0.25 rad; the position bound is 1 - 0.25 = 0.75 rad
    adm = GuardedAdmittance(PassThrough(1), ReferenceGuard((-1.0,), (1.0,), 0.25, 0.25 / DT), DT)
    q_d = np.array([[0.0], [0.5], [0.5], [0.9], [0.9], [0.9], [0.9], [0.0]])
    q_r, _, _, act = _drive(adm, q_d)
    np.testing.assert_array_equal(q_r[:, 0], [0.0, 0.25, 0.5, 0.75, 0.75, 0.75, 0.75, 0.5])
    np.testing.assert_array_equal(act[:, 0], [0, 1, 0, 1, 1, 1, 1, 1])
    assert adm.limited_steps == 6


# ---------------------------------------------------------------------------- bad arguments
@pytest.mark.parametrize("kwargs, match", [
    ({"margin": -0.01}, "margin must be a finite number >= 0"),
    ({"margin": float("nan")}, "margin must be a finite number >= 0"),
    ({"margin": "0.1"}, r"ReferenceGuard.margin must be a finite number >= 0, got '0.1' \(str\)"),
    ({"margin": None}, r"ReferenceGuard.margin must be a finite number >= 0, got None"),
    ({"max_speed": "1"}, "ReferenceGuard.max_speed must be a number or a list of numbers, got '1'"),
    ({"max_speed": None}, "ReferenceGuard.max_speed must be a number or a list of numbers, got None"),
    ({"margin": 0.5}, "leaves no room"),
    ({"margin": 0.6}, "leaves no room"),
    ({"max_speed": 0.0}, "max_speed must be > 0"),
    ({"max_speed": -1.0}, "max_speed must be > 0"),
    ({"max_speed": float("nan")}, "max_speed must be > 0"),
    ({"max_speed": (1.0, 0.0)}, "max_speed must be > 0"),
    ({"max_speed": (1.0, 1.0, 1.0)}, "max_speed must be one number or one per joint"),
])
def test_bad_guard_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ReferenceGuard(lower=(-0.5, -1.0), upper=(0.5, 1.0), **kwargs)


def test_bad_limits_shape():
    with pytest.raises(ValueError, match=r"must be \(n,\) of one length"):
        ReferenceGuard(lower=(-1.0, -1.0), upper=(1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match=r"must be \(n,\) of one length"):
        ReferenceGuard(lower=np.zeros((2, 2)) - 1, upper=np.ones((2, 2)))


def test_bad_guarded_admittance():
    g = ReferenceGuard((-1.0, -1.0), (1.0, 1.0))
    with pytest.raises(TypeError, match="guard must be a ReferenceGuard, got dict"):
        GuardedAdmittance(PassThrough(2), {"lower": (-1, -1), "upper": (1, 1)}, DT)
    with pytest.raises(ValueError, match="guard has 2 joints, the admittance 3"):
        GuardedAdmittance(PassThrough(3), g, DT)
    for dt in (0.0, -1e-3, float("nan"), "1e-3", None):
        with pytest.raises(ValueError, match="GuardedAdmittance dt must be a finite number > 0"):
            GuardedAdmittance(PassThrough(2), g, dt)


def test_limits_must_be_finite_numbers():
    with pytest.raises(ValueError, match=r"ReferenceGuard.lower must be finite joint limits \(rad\), got \[nan"):
        ReferenceGuard([np.nan, 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="ReferenceGuard.upper must be finite"):
        ReferenceGuard([0.0, 0.0], [1.0, np.inf])
    with pytest.raises(ValueError, match=r"ReferenceGuard.lower must be a number or a list of numbers, got \['0', 0\]"):
        ReferenceGuard(["0", 0], [1.0, 1.0])
    with pytest.raises(ValueError, match="ReferenceGuard.upper must be a number or a list of numbers, got None"):
        ReferenceGuard([0.0, 0.0], None)


def test_apply_refuses_bad_samples_naming_them():
    """A NaN, a wrong length or a step that is not > 0 is an error naming the argument, never a
    NaN in ``q_r`` or ``q̇_r``."""
    g = ReferenceGuard((-1.0, -1.0), (1.0, 1.0), max_speed=V)
    z = np.zeros(2)
    good = np.array([0.5, 0.5])
    cases = [
        ((np.array([np.nan, 0.5]), z, z, None, DT), r"q_r contains non-finite values"),
        ((np.array([np.nan, 0.5]), z, z, good, DT), r"q_r contains non-finite values"),
        ((good, np.array([0.0, np.nan]), z, good + 1.0, DT), r"qd_r contains non-finite values"),
        ((good, z, z, np.array([np.nan, 0.0]), DT), r"q_prev contains non-finite values"),
        ((good, z, z, good - 0.5, 0.0), r"dt must be a finite number > 0, got 0.0"),
        ((good, z, z, None, 0.0), r"dt must be a finite number > 0, got 0.0"),
        ((good, z, z, None, "0.001"), r"dt must be a finite number > 0, got '0.001'"),
        ((np.full(3, 0.5), np.zeros(3), np.zeros(3), None, DT), r"q_r must have shape \(2,\), got \(3,\)"),
        ((good, np.zeros(3), z, None, DT), r"qd_r must have shape \(2,\), got \(3,\)"),
        ((good, z, np.zeros(3), None, DT), r"qdd_r must have shape \(2,\), got \(3,\)"),
    ]
    for args, match in cases:
        with pytest.raises(ValueError, match=match):
            g.apply(*args)


def test_wrapped_admittance_must_have_the_wrappers_dt():
    """The runner checks the wrapper's ``dt``; the wrapper checks the model's, naming both."""
    from admit_course.admittance.models import MassDamperSpringAdmittance

    g = ReferenceGuard((-1.0, -1.0), (1.0, 1.0))
    with pytest.raises(ValueError, match=r"admittance \(MassDamperSpringAdmittance\) was built for dt = 0.01 s "
                                         r"but the GuardedAdmittance steps dt = 0.001 s"):
        GuardedAdmittance(MassDamperSpringAdmittance(1.0, 20.0, 100.0, 0.01, n=2), g, 1e-3)
    with pytest.raises(ValueError, match=r"StaticAdmittance\) was built for dt = 0.002 s"):
        GuardedAdmittance(StaticAdmittance(10.0, 2e-3, n=2), g, 1e-3)
    ok = GuardedAdmittance(MassDamperSpringAdmittance(1.0, 20.0, 100.0, 1e-3, n=2), g, 1e-3)
    assert ok.dt == ok.admittance.dt == 1e-3


# ---------------------------------------------------------------------------- closed loop
class ConstantEstimate:
    """An observer that reads a constant external torque."""

    def __init__(self, tau_hat):
        self.value = np.asarray(tau_hat, float)

    def reset(self, q, qd):
        pass

    def update(self, q, qd, tau):
        return self.value.copy()


def test_guard_keeps_a_static_admittance_out_of_e1s_stop():
    """+5 N m read on e1 bends q_r by −K_d⁻¹ 5 = −0.5 rad: far below e1's stop (−0.05 rad)."""
    from admit_course.robot.baxter import Baxter
    from admit_course.control.classic import ComputedTorque
    from admit_course.loop.simulate import simulate

    q0 = np.array([0.0, 0.1])

    def reference(t):
        return q0, np.zeros(2), np.zeros(2)

    margin, speed = 0.02, 1.0
    runs = {}
    plant = Baxter(arm="right", active=("e1", "w0"))
    try:
        lower = plant.lower.copy()
        for guarded in (False, True):
            adm = StaticAdmittance([10.0, 10.0], plant.dt, n=2, differentiate=False)
            if guarded:
                adm = GuardedAdmittance(adm, ReferenceGuard(tuple(plant.lower), tuple(plant.upper), margin, speed), plant.dt)
            ctl = ComputedTorque(plant.fast_model, kp=np.array([400.0, 1600.0]), kd=np.array([40.0, 80.0]))
            runs[guarded] = simulate(plant, ctl, reference, 0.3, observer=ConstantEstimate([5.0, 0.0]),
                                     admittance=adm, q0=q0)
    finally:
        plant.close()
    assert lower[0] == pytest.approx(-0.05)
    raw, guarded = runs[False], runs[True]
    # without the guard: q_r below the joint limit, and e1 driven into its stop
    assert raw["q_r"][1:, 0].max() < lower[0]
    assert raw.meta["joint_stop_contacts"]["per_joint"]["e1"]["steps"] > 0
    # with the guard: q_r never below lower + margin; it gets there at max_speed and stays
    assert guarded["q_r"][:, 0].min() >= lower[0] + margin - 1e-12
    assert guarded["q_r"][-1, 0] == pytest.approx(lower[0] + margin, abs=1e-12)
    assert np.abs(np.diff(guarded["q_r"][:, 0])).max() <= speed * plant.dt * (1 + 1e-9)
    assert guarded["guard_active"][:, 0].sum() > 0 and not guarded["guard_active"][:, 1].any()
    assert guarded.meta["joint_stop_contacts"]["steps"] == 0
    assert guarded["q"][:, 0].min() > lower[0]
    np.testing.assert_allclose(guarded["q_r"][:, 1], 0.1)
