"""Each student's own problem in each graded exercise, drawn from the student id.

``my_problem("ex04_push.peak_bend")`` returns the keyword arguments of the student's call (their
own plant, specification or run); the public tests call the exercise with exactly these, the
hidden tests with these and with a few more drawn from the same id (salts ``"hidden-1"``, …).
Nothing here holds an answer: a check recomputes it from the problem (by simulation or an
independent computation).

The draws use :func:`admit_course.grading.students.student_rng`, so they depend only on the
student id, the exercise and the salt.
"""
from __future__ import annotations

import functools
import math

import numpy as np
from scipy.integrate import solve_ivp

from .students import student_id, student_rng

__all__ = ["my_problem", "problem", "PROBLEMS", "pendulum_run", "GRAVITY", "sines", "two_link_torque", "TWO_LINK"]

GRAVITY = 9.81  # m/s²


def _jitter(rng) -> dict:
    return dict(length_a=round(float(rng.uniform(0.24, 0.34)), 3),     # m, upper arm
                length_b=round(float(rng.uniform(0.22, 0.30)), 3),     # m, forearm
                angle=round(float(rng.uniform(0.8, 2.3)), 3),          # rad, elbow angle
                sigma=round(float(rng.uniform(0.002, 0.008)), 4))      # m, per-axis jitter


@functools.lru_cache(maxsize=64)
def pendulum_run(payload: float, link_mass: float, link_com: float, link_inertia: float,
                 length: float, amplitude: float, period: float, damping: float,
                 T: float = 2.0, dt: float = 1e-3):
    """One joint swinging under gravity with a point payload at ``length`` (``q`` from hanging).

    ``(I_l + m_p L²) q̈ = τ − β q̇ − g (m_l c + m_p L) sin q`` with ``τ = A sin(2π t/period)``;
    integrated by scipy's DOP853 (tolerances 1e-10), sampled every ``dt``. Returns ``t, q, qd,
    tau`` (shared arrays: do not modify).
    """
    J = link_inertia + payload * length**2
    mgl = GRAVITY * (link_mass * link_com + payload * length)

    def torque(t):
        return amplitude * np.sin(2 * np.pi * t / period)

    def f(t, x):
        return [x[1], (torque(t) - damping * x[1] - mgl * math.sin(x[0])) / J]

    t = np.arange(int(round(T / dt)) + 1) * dt
    sol = solve_ivp(f, (0.0, T), [0.0, 0.0], t_eval=t, method="DOP853", rtol=1e-10, atol=1e-12)
    return t, sol.y[0], sol.y[1], torque(t)


def _payload(rng) -> dict:
    return dict(link_mass=round(float(rng.uniform(1.0, 2.5)), 2),       # kg
                link_com=round(float(rng.uniform(0.12, 0.2)), 3),       # m
                link_inertia=round(float(rng.uniform(0.04, 0.09)), 4),  # kg m², about the joint
                length=round(float(rng.uniform(0.3, 0.45)), 3),         # m
                damping=round(float(rng.uniform(0.05, 0.3)), 3),        # N m s/rad
                _payload=round(float(rng.uniform(0.3, 2.0)), 3),        # kg (the plant's)
                amplitude=round(float(rng.uniform(4.0, 9.0)), 2),       # N m
                period=round(float(rng.uniform(0.8, 1.6)), 2))          # s


def _handle(rng) -> dict:
    return dict(lever_cm=int(rng.integers(15, 61)),                      # cm, the handle's lever
                direction=int(rng.choice([-1, 1])))                      # +1 accelerates the joint


def _period(rng) -> dict:
    # a hand-tuned gain: the error dynamics' poles at s^2 + 2 zeta w s + w^2 (zeta > 1: two real
    # poles), on a joint with a stable torque model a_tau; the colleague's period is too long
    zeta, w = float(rng.uniform(0.4, 1.6)), float(rng.uniform(300.0, 1500.0))
    a_tau = -round(float(rng.uniform(0.0, 20.0)), 2)
    L1 = round(2 * zeta * w + a_tau, 2)
    L2 = round(-w * w - a_tau * L1, 1)
    lam = np.linalg.eigvals(np.array([[-L1, -1.0], [-L2, a_tau]]))
    limit = float(np.min(-2.0 * lam.real / np.abs(lam) ** 2))
    return dict(L1=L1, L2=L2, a_tau=a_tau, dt=round(limit * float(rng.uniform(1.2, 2.0)), 6))


def _leak(rng) -> dict:
    # an arm held still at one pose (a constant regressor S of l nodes), a velocity sensor with a
    # constant offset e_v on n joints, the learning gain theta, a bound on the weights
    l, n = int(rng.integers(9, 26)), int(rng.integers(2, 4))
    S = np.round(np.exp(-rng.uniform(0.0, 4.0, l)), 4)
    e_v = np.round(rng.choice([-1, 1], n) * rng.uniform(0.002, 0.02, n), 4)
    steady = float(np.linalg.norm(np.outer(S, e_v)))
    theta = round(float(10 ** rng.uniform(1.0, 2.5)), 1)
    T = round(float(rng.uniform(5.0, 20.0)), 1)
    # a bound the weights of a leak-free law would pass within T (theta |S| |e_v| T)
    W_max = round(float(theta * steady * T * rng.uniform(0.05, 0.5)), 4)
    return dict(S=S, e_v=e_v, theta=theta, W_max=W_max, T=T)


def _weights(rng) -> dict:
    return dict(rise_time=round(float(rng.uniform(0.01, 0.06)), 4),     # s
                r=round(float(10 ** rng.uniform(-1, 1)), 4))            # (N m s)², R


def _bend(rng) -> dict:
    M = float(rng.uniform(0.2, 1.5))
    K = float(rng.uniform(10.0, 80.0))
    zeta = float(rng.uniform(0.3, 0.9))
    return dict(M_d=round(M, 3), D_d=round(2 * zeta * math.sqrt(K * M), 3), K_d=round(K, 2),
                tau=round(float(rng.uniform(2.0, 10.0)), 2),
                duration=round(float(rng.uniform(0.05, 0.5)), 3))


def _centres(rng) -> dict:
    return dict(frequency=round(float(rng.uniform(2.0, 6.0)), 3),       # rad per unit of x
                curvature=round(float(rng.uniform(-1.0, 1.0)), 3),
                tolerance=round(float(10 ** rng.uniform(-1.9, -1.0)), 5))


def _rate(rng) -> dict:
    rho0 = float(rng.uniform(0.15, 0.4))
    rho_inf = float(rng.uniform(0.002, 0.01))
    sigma = float(rng.choice([0.5, 2.0, 5.0]))
    far = max(1.0, sigma)
    return dict(rho0=round(rho0, 3), rho_inf=round(rho_inf, 4), sigma=sigma,
                e_max=round(float(far * rho_inf * rng.uniform(1.5, 6.0)), 4),
                deadline=round(float(rng.uniform(0.3, 2.0)), 3))


def _violation(rng) -> dict:
    n_joints, dt, T = 3, 1e-3, 2.0
    t = np.arange(int(round(T / dt)) + 1) * dt
    rho0, rho_inf, l_ = 0.2, 0.01, float(rng.uniform(2.0, 4.0))
    rho = (rho0 - rho_inf) * np.exp(-l_ * t) + rho_inf
    e0 = rng.uniform(-0.15, 0.15, n_joints)
    e = e0[None, :] * np.exp(-np.outer(t, rng.uniform(3.0, 6.0, n_joints)))
    e += 0.002 * np.sin(np.outer(t, rng.uniform(20, 40, n_joints)))
    sgn = np.where(e0 >= 0, 1.0, -1.0)       # the near bound on the side of e(0), far = 2 rho
    lo = np.where(sgn > 0, -2.0, -1.0)[None, :] * rho[:, None]
    hi = np.where(sgn > 0, 1.0, 2.0)[None, :] * rho[:, None]
    # one disturbance (a bump of the error on one joint) large enough to cross its bound
    j, t_b, width = int(rng.integers(n_joints)), float(rng.uniform(0.6, 1.6)), float(rng.uniform(0.03, 0.08))
    side = float(rng.choice([-1, 1]))
    kb = int(round(t_b / dt))
    bound = hi[kb, j] if side > 0 else -lo[kb, j]
    e[:, j] += side * bound * float(rng.uniform(1.3, 2.5)) * np.exp(-((t - t_b) / width) ** 2)
    return dict(t=t, e=e, lo=lo, hi=hi)


def _steady(rng) -> dict:
    return dict(rho_inf=round(float(rng.uniform(0.003, 0.012)), 4),     # rad
                k1=round(float(rng.uniform(2.0, 8.0)), 2),              # 1/s
                k2=round(float(rng.uniform(10.0, 30.0)), 2),            # N m s/rad
                load=round(float(rng.choice([-1, 1]) * rng.uniform(0.3, 2.0)), 3),  # N m
                sigma=5.0, e0=0.2)


def _tuning(rng) -> dict:
    # the drive: a velocity-loop gain k2 and a joint whose inertia puts that loop's bandwidth
    # k2/J at 40-70 rad/s (fast against the position loop, slow enough to matter); a load a few
    # per mille of k2 (N m), so a position gain that settles in the window holds it inside 6 mrad
    k2 = float(rng.uniform(10.0, 18.0))
    kw = dict(J=round(k2 / float(rng.uniform(40.0, 70.0)), 3),             # kg m²
              k2=round(k2, 2),                                             # N m s/rad
              load=round(k2 * float(rng.uniform(0.005, 0.01)), 3),         # N m
              e0=round(float(rng.choice([-1, 1]) * rng.uniform(0.12, 0.2)), 3),  # rad
              settling_time=round(float(rng.uniform(0.35, 0.7)), 3))       # s, the window's end
    # the funnel's shape: its ratio sigma (near bound rho, far bound sigma rho) and a start rho0
    # whose far bound holds e(0) with room
    sigma = float(rng.choice([0.5, 1.0, 2.0, 5.0]))
    kw["sigma"] = sigma
    kw["rho0"] = round(abs(kw["e0"]) * max(1.0, 1.0 / sigma) * float(rng.uniform(1.4, 2.0)), 3)  # rad
    return kw


def _lagged_friction(rng) -> dict:
    from .plants import friction_run

    r3 = lambda lo, hi: tuple(round(float(x), 3) for x in rng.uniform(lo, hi, 2))  # noqa: E731
    seed, viscous, coulomb = int(rng.integers(2**31)), r3(0.3, 1.2), r3(0.1, 0.9)
    bias, rate = r3(-0.3, 0.3), round(float(rng.uniform(20.0, 50.0)), 1)
    d = friction_run(seed=seed, viscous=viscous, coulomb=coulomb, bias=bias, observer_rate=rate)
    return dict(qd=d["qd"], residual=d["residual"], v_s=d["v_s"], dt=0.002, observer_rate=rate,
                _seed=seed, _viscous=np.array(viscous), _coulomb=np.array(coulomb), _bias=np.array(bias))


def sines(amplitude, frequency, phase, offset, t):
    """A sum of sines per joint and its two derivatives: ``q_k(t) = o_k + Σ_i a_ki sin(2π f_ki t + φ_ki)``
    (``amplitude``, ``frequency``, ``phase``: (n, m) arrays, rad, Hz, rad; ``offset``: (n,), rad)."""
    a, f, ph = (np.asarray(v, dtype=float) for v in (amplitude, frequency, phase))
    w = 2 * np.pi * f                                         # (n, m)
    arg = w[None] * np.asarray(t, dtype=float)[:, None, None] + ph[None]
    q = np.asarray(offset, dtype=float) + (a * np.sin(arg)).sum(axis=2)
    qd = (a * w * np.cos(arg)).sum(axis=2)
    qdd = -(a * w**2 * np.sin(arg)).sum(axis=2)
    return q, qd, qdd


#: the order of a two-link arm's parameters in :func:`two_link_torque`'s ``plant``
TWO_LINK = ("m1", "c1x", "c1y", "I1", "m2", "c2x", "c2y", "I2", "Ia1", "Ia2", "Fv1", "Fv2", "Fc1", "Fc2")


def two_link_torque(plant, length: float, v_s: float, q, qd, qdd) -> np.ndarray:
    """Joint torques (N, 2) of a two-link arm in a vertical plane, in the textbook form
    ``M(q) q̈ + C(q, q̇) q̇ + G(q) + I_a q̈ + F_v q̇ + F_c tanh(q̇ / v_s)``.

    Joint 1 at the origin, joint 2 at ``length`` along link 1, both axes normal to the plane,
    ``q`` from the horizontal, gravity ``-g`` along the vertical; ``plant`` holds :data:`TWO_LINK`:
    each link's mass, centre of mass ``(c_x, c_y)`` in its own frame and inertia about that
    centre, each motor's reflected rotor inertia ``I_a``, viscous and Coulomb friction."""
    m1, c1x, c1y, I1, m2, c2x, c2y, I2, Ia1, Ia2, Fv1, Fv2, Fc1, Fc2 = (float(v) for v in plant)
    q, qd, qdd = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (q, qd, qdd))
    l1, g = float(length), GRAVITY
    c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
    k = c2x * c2 - c2y * s2                                   # the second centre along link 1
    M11 = I1 + m1 * (c1x**2 + c1y**2) + I2 + m2 * (l1**2 + c2x**2 + c2y**2 + 2 * l1 * k) + Ia1
    M12 = I2 + m2 * (c2x**2 + c2y**2 + l1 * k)
    M22 = I2 + m2 * (c2x**2 + c2y**2) + Ia2
    h = -m2 * l1 * (c2x * s2 + c2y * c2)                      # ∂M11/∂q2 = 2h, ∂M12/∂q2 = h
    a1, a12 = q[:, 0], q[:, 0] + q[:, 1]
    G2 = g * m2 * (c2x * np.cos(a12) - c2y * np.sin(a12))
    G1 = g * (m1 * (c1x * np.cos(a1) - c1y * np.sin(a1)) + m2 * l1 * np.cos(a1)) + G2
    tau1 = M11 * qdd[:, 0] + M12 * qdd[:, 1] + h * (2 * qd[:, 0] * qd[:, 1] + qd[:, 1] ** 2) + G1
    tau2 = M12 * qdd[:, 0] + M22 * qdd[:, 1] - h * qd[:, 0] ** 2 + G2
    tau = np.stack([tau1, tau2], axis=1)
    return tau + np.array([Fv1, Fv2]) * qd + np.array([Fc1, Fc2]) * np.tanh(qd / v_s)


def _armature(rng) -> dict:
    plant = np.array([rng.uniform(1.5, 3.0), rng.uniform(0.10, 0.22), rng.uniform(-0.03, 0.03), rng.uniform(0.01, 0.05),
                      rng.uniform(0.8, 2.0), rng.uniform(0.08, 0.20), rng.uniform(-0.03, 0.03), rng.uniform(0.005, 0.03),
                      rng.uniform(0.02, 0.06), rng.uniform(0.02, 0.06),
                      rng.uniform(0.1, 0.6), rng.uniform(0.1, 0.6), rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.4)])
    length, v_s = round(float(rng.uniform(0.3, 0.5)), 3), 0.02
    t = np.arange(1000) / 250.0                               # 4 s at 250 Hz

    offset = rng.uniform(-0.6, 0.6, 2)                        # rad, the middle of both motions

    def motion(a_lo, a_hi, f_lo, f_hi):
        return sines(rng.uniform(a_lo, a_hi, (2, 2)), rng.uniform(f_lo, f_hi, (2, 2)), rng.uniform(0, 2 * np.pi, (2, 2)),
                     offset, t)

    q, qd, qdd = motion(0.4, 0.7, 0.3, 1.0)                   # the excitation: wide and rich
    q_new, qd_new, qdd_new = motion(0.15, 0.4, 0.4, 1.2)      # another motion inside its range
    noise = float(rng.uniform(0.005, 0.02))                   # N m, the torque's measurement noise
    tau = two_link_torque(plant, length, v_s, q, qd, qdd) + rng.normal(0.0, noise, (t.size, 2))
    return dict(q=q, qd=qd, qdd=qdd, tau=tau, q_new=q_new, qd_new=qd_new, qdd_new=qdd_new, length=length, v_s=v_s,
                _plant=plant, _noise=noise)


#: per graded exercise with a drawn problem: the drawing function (rng -> keyword arguments)
PROBLEMS = {
    "ex01_noise.angle_jitter": _jitter,
    "ex02_payload.payload_mass": _payload,
    "ex03_riccati_symbolic.closed_form_gain": _handle,
    "ex03_weights.riccati_weights": _weights,
    "ex03_observer_fix.longest_period": _period,
    "ex05_rbfnn.smallest_leak": _leak,
    "ex04_push.peak_bend": _bend,
    "ex05_centres.fewest_centres": _centres,
    "ex06_funnel.funnel_rate": _rate,
    "ex07_diagnose.first_violation": _violation,
    "ex08_push.steady_error": _steady,
    "ex08_tuning.funnel_gains": _tuning,
    "ex09_friction.fit_friction": _lagged_friction,
    "ex10_armature.predict_torque": _armature,
}


def problem(exercise: str, salt: str = "", sid: str | None = None, private: bool = False) -> dict:
    """The problem of student ``sid`` (default: the current one) in ``exercise``.

    Keys starting with ``_`` describe the plant behind a run (the check's simulation needs
    them); they are left out unless ``private``. A payload run's data (``t, q, qd, tau``) is
    simulated here.
    """
    if exercise not in PROBLEMS:
        raise ValueError(f"no drawn problem for exercise {exercise!r}; known: {sorted(PROBLEMS)}")
    kw = PROBLEMS[exercise](student_rng(exercise, salt, sid))
    if exercise == "ex02_payload.payload_mass":
        t, q, qd, tau = pendulum_run(kw["_payload"], kw["link_mass"], kw["link_com"],
                                     kw["link_inertia"], kw["length"], kw["amplitude"],
                                     kw["period"], kw["damping"])
        kw = {**{k: v for k, v in kw.items() if k not in ("amplitude", "period")},
              "t": t, "q": q, "qd": qd, "tau": tau,
              "_amplitude": kw["amplitude"], "_period": kw["period"]}
    if not private:
        kw = {k: v for k, v in kw.items() if not k.startswith("_")}
    return kw


def my_problem(exercise: str) -> dict:
    """The current student's problem (:func:`problem` with the id of
    :func:`~admit_course.grading.students.student_id`), printed briefly."""
    kw = problem(exercise)
    shown = {k: (f"array{np.shape(v)}" if isinstance(v, np.ndarray) else v) for k, v in kw.items()}
    print(f"student {student_id()!r}, {exercise}: {shown}")
    return kw
