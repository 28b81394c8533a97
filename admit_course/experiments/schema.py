"""The configuration schema of each experiment: every key, its type, range, unit and default.

:func:`validate` checks a configuration read from TOML (``data/experiments/<name>.toml``) against
the schema of its experiment (:data:`SCHEMAS`) *before anything runs*, and returns it with every
optional key filled with its default, so that what runs is exactly what the returned dict says:

- an unknown key is an error naming it and the closest valid key (``difflib``): a typo never
  silently leaves a setting at its default;
- a missing required key, a value of the wrong type (a string where a number belongs, a float
  where an integer belongs, a list of the wrong length), a value out of range, or inconsistent
  values (a push window outside the run, ``rho_inf >= rho0``, a recording that does not exist,
  ``rate <= 0``) is an error;
- a link that is pushed or carries the payload (``force.link``, ``stress.link``,
  ``uncertainty.payload_link``) must be one the configured arm's active joints move: a link of
  the other arm, of no arm (head, torso) or before the first active joint is an error, since a
  push or a payload there would change nothing the simulated joints feel;
- every message starts with the file name and names the key (``section.key``); all problems of a
  file are reported at once, in one line.

``dt`` is rejected wherever it appears: the plant steps at a fixed 1 ms (Baxter's ``dt``; the
observer's discretisation, the controllers' gains and the metrics are tuned for it), so a ``dt``
in a configuration would be silently ignored.

Numbers: a TOML integer is accepted where a float is expected (and converted); a float where an
integer is expected is not. A float is 0 or of magnitude 1e-15 to 1e12 in its key's unit
(:data:`MAGNITUDE`): ``force = [0, 0, -1e308]`` or ``M_d = 1e-308`` is refused naming the key,
before the loop's products of it overflow. ``"joints"``-long lists have one value per active joint (``active``).
Paths of recordings are relative to the repository root (:data:`admit_course.experiments.REPO_ROOT`).

A study of :data:`SIZED` may have a ``[main_job]`` table: some of its own keys, nested alike, with
the smaller values the main job runs (``reproduce``; ``reproduce --full`` runs the file as written).
Each is checked like the key it replaces (an unknown key is an error), and the configuration with
them in place must be valid as a whole; the returned configuration holds them as ``main_job``.

Keys marked *unused* are accepted because the shipped file has them (the capstone's file keeps
Experiment C's layout) but that experiment does not read them.

A new experiment adds its schema to :data:`SCHEMAS` (or as ``SCHEMA`` in its module); until it
does, its configuration is loaded unchecked, with a warning.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

__all__ = ["ConfigError", "Key", "SCHEMAS", "SIZED", "schema_of", "validate", "merged", "defaults", "describe",
           "guess_experiment"]


class ConfigError(ValueError):
    """An invalid configuration; the message names the file and every bad key."""

    def __init__(self, source, problems):
        self.source = str(source)
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        n = len(self.problems)
        body = self.problems[0] if n == 1 else f"{n} problems: " + "; ".join(self.problems)
        super().__init__(f"{self.source}: {body}")


_REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One key of a schema.

    kind : "float" | "int" | "str" | "bool" | "floats" | "strs"
    default : the value used when the key is absent (absent from the dataclass: required)
    gt, ge, lt, le : bounds (every element of a list)
    choices : allowed values (str)
    length : list length: an int, or "joints" (one per active joint); None: any (>= 1)
    scalar : a "floats" key that also takes one number (for every joint)
    inf : infinity allowed (a float) ; text : the strings also allowed ("inf")
    doc : unit and meaning ; unused : why the experiment ignores it (accepted all the same)
    """

    kind: str
    default: object = _REQUIRED
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple | None = None
    length: int | str | None = None
    scalar: bool = False
    inf: bool = False
    text: tuple = ()
    doc: str = ""
    unused: str = ""

    @property
    def required(self) -> bool:
        return self.default is _REQUIRED


def _f(doc="", **kw) -> Key:
    return Key("float", doc=doc, **kw)


def _vec(doc="", length="joints", **kw) -> Key:
    return Key("floats", doc=doc, length=length, **kw)


# ----------------------------------------------------------------------------- shared sections
_ACTIVE = Key("strs", doc="Baxter joints driven, base to tip (s0 s1 e0 e1 w0 w1 w2)")
_ARM = Key("str", choices=("right", "left"), doc="Baxter's arm")

_FUNNEL = {
    "rho0": _f("rad, rho(0) of eq. (26); > rho_inf", gt=0),
    "rho_inf": _f("rad, rho(inf); > 0", gt=0),
    "sigma": _f("far bound / near bound (eqs. 27b, 28)", gt=0),
    "p": _f("1/s, convergence rate of rho", gt=0),
    "near": Key("str", default="initial", choices=("initial", "opposite"),
                doc="which case of eq. (28): 'initial' as printed, 'opposite' the overshoot side"),
}
_GAINS = {
    "k1": _vec("1/s, gain of v^d (eq. 31)", gt=0, scalar=True),
    "k2": _vec("N m s/rad, velocity-error gain; > 1/2 (eq. 44)", gt=0.5, scalar=True),
}
_NETWORK = {
    "q_low": _vec("rad, low corner of the RBF centres' grid"),
    "q_high": _vec("rad, high corner (> q_low)"),
    "qd_max": _vec("rad/s, q-dot range of the C network's centres", gt=0, scalar=True),
    "nodes_q": Key("int", ge=1, le=20, doc="centres per q axis (nodes_q^n x nodes_qd^n centres in all: "
                                        "at most MAX_NETWORK_NODES)"),
    "nodes_qd": Key("int", ge=1, le=20, doc="centres per q-dot axis"),
    "width_scale": _f("width = this x the grid spacing", default=1.0, gt=0),
    "theta_M": _vec("adaptation gain of W_M (scalar or per joint)", gt=0, scalar=True),
    "theta_C": _vec("adaptation gain of W_C", gt=0, scalar=True),
    "theta_G": _vec("adaptation gain of W_G", gt=0, scalar=True),
    "gamma_M": _f("sigma-modification of W_M", gt=0),
    "gamma_C": _f("sigma-modification of W_C", gt=0),
    "gamma_G": _f("sigma-modification of W_G", gt=0),
}
_PAYLOAD = {
    "payload_mass": _f("kg, unknown payload", gt=0),
    "payload_link": Key("str", doc="URDF link carrying it (on the configured arm, moved by an active joint)"),
    "payload_offset": _vec("m, its centre of mass in the link frame", length=3),
}
_FORCE = {
    "force": _vec("N, world frame", length=3),
    "t_start": _f("s, the push starts (> 0)", gt=0),
    "t_end": _f("s, the push ends (> t_start)", gt=0),
    "link": Key("str", doc="URDF link pushed (on the configured arm, moved by an active joint)"),
    "point": _vec("m, point of application in the link frame", length=3, default=[0.0, 0.0, 0.0]),
}
_DISCRETIZATION = Key("str", default="foh", choices=("foh", "zoh", "euler"), doc="observer discretisation")


def _scheme_sections(unused_in_teleop: bool) -> dict:
    """The sections Experiment C and the capstone share (same meaning, same checks)."""
    un = "not read by the capstone (its runs do not use it)" if unused_in_teleop else ""
    return {
        "force": dict(_FORCE),
        "observer": {
            "omega": _f("rad/s, Butterworth bandwidth of the Riccati observer", gt=0),
            "R": _f("measurement weight; only Q_tau / R matters", default=1.0, gt=0),
            "A_tau": _f("random-walk model of the torque (eq. 10)", default=0.0),
            "discretization": _DISCRETIZATION,
        },
        "baseline": {
            "K_O": _f("1/s, gain of the classic momentum residual", gt=0, unused=un),
            "discretization": Key("str", default="foh", choices=("foh", "zoh", "euler"), unused=un),
        },
        "admittance": {
            "model": Key("str", default="mdk", choices=("mdk",),
                         doc="the proposed scheme's eq. (19); the runs fix which model each uses "
                             "('printed'/'static_guarded' run the static one), so only 'mdk' is meaningful"),
            "K_d": _vec("N m/rad, stiffness", gt=0),
            "M_d": _vec("kg m^2, inertia", gt=0),
            "D_d": _vec("N m s/rad, damping", ge=0),
        },
        "guard": {
            "margin": _f("rad kept inside the URDF joint limits", ge=0, lt=0.5),
            "max_speed": _vec("rad/s, rate bound of q_r", gt=0, scalar=True, inf=True),
            "static_max_speed": _vec("rad/s, rate bound of the static-model row", gt=0, scalar=True, inf=True,
                                     unused=un),
        },
        "control_estimate": {
            "cutoff": _f("rad/s, low-pass of tau_hat into eq. (35); inf or \"inf\": unfiltered", gt=0, inf=True,
                         text=("inf",)),
        },
        "controller": {"gains": dict(_GAINS), "funnel": dict(_FUNNEL), "network": dict(_NETWORK)},
        "computed_torque": {
            "kp": _vec("1/s^2", gt=0, scalar=True, unused=un),
            "kd": _vec("1/s", gt=0, scalar=True, unused=un),
        },
        "noise": {
            "q_std": _f("rad, measurement noise of q", ge=0),
            "qd_std": _f("rad/s, measurement noise of q-dot", ge=0),
            "seed": Key("int", ge=0, doc="noise seed"),
        },
        "uncertainty": dict(_PAYLOAD) | {
            "payload_inertia": _f("kg m^2 about each axis", gt=0),
            "viscous": _vec("N m s/rad, joint friction", ge=0, unused=un),
            "coulomb": _vec("N m, joint friction", ge=0, unused=un),
            "v_s": _f("rad/s, smooth sign's scale", gt=0, unused=un),
        },
        "remedies": {
            "tare": _vec("s, [start, end) of the no-contact window (before the push)", length=2, ge=0),
            "dead_band": _vec("N m", ge=0, scalar=True, unused=un),
            "identification_duration": _f("s, the friction-identification run (at most an hour)", gt=0, le=3600,
                                          unused=un),
            "min_speed": _f("rad/s, slower samples are left out of the fit", ge=0, unused=un),
            "v_s": _f("rad/s, the friction model's smooth-sign scale (the identification's own choice)", gt=0,
                      unused=un),
        },
        "metrics": {
            "steady_window": _vec("s, [start, end] of the steady estimate error (inside the push)", length=2, ge=0),
            "rise_window": _f("s after the push starts, to find the 90 % rise", gt=0),
            "min_torque": _f("N m, below this a joint has no % metrics", ge=0),
            "return_delay": _f("s after the push, from which q_r must be back", ge=0),
        },
    }


def _teleop_schema() -> dict:
    """The capstone's (:mod:`admit_course.experiments.teleop`): seven joints, a recording with its
    mapping, the catalogue model, the uncertain plant, the remedy, the ablation and the animation."""
    def f(doc="", **kw):
        return Key("float", doc=doc, **kw)

    def vec(doc="", length="joints", **kw):
        return Key("floats", doc=doc, length=length, **kw)

    mapping = {"scale": vec("q_d = scale * mapped angle + offset, per joint", length=7, gt=0),
               "offset": vec("rad, per joint", length=7)}
    network = {
        "nodes_q": Key("int", ge=1, le=500, doc="centres of s_M = s_G (k-means of q_d)"),
        "nodes_C": Key("int", ge=1, le=500, doc="centres of s_C (k-means of (q_d, q-dot_d))"),
        "width_q": f("rad", gt=0), "width_C": f("rad and rad/s", gt=0),
        "seed": Key("int", default=0, ge=0, doc="k-means seed"),
        "theta_M": vec("adaptation gain of W_M", gt=0, scalar=True),
        "theta_C": vec("adaptation gain of W_C", gt=0, scalar=True),
        "theta_G": vec("adaptation gain of W_G", gt=0, scalar=True),
        "gamma_M": f("", gt=0), "gamma_C": f("", gt=0), "gamma_G": f("", gt=0),
    }
    return {
        "arm": Key("str", choices=("right", "left"), doc="Baxter's arm"),
        "operator_arm": Key("str", choices=("right", "left"), doc="the operator's arm mapped onto it"),
        "active": Key("strs", doc="all seven joints, base to tip"),
        "duration": f("s, simulated time (at most the recording's length)", gt=0, le=3600),
        "backend": Key("str", default="numba", choices=("numba", "numpy"), doc="the controller's and observer's step"),
        "recording": {"name": Key("str", doc="a recording with a [mapping.NAME] section (data/kinect/NAME.csv)"),
                      "rate": f("Hz", default=1000.0, gt=0, le=100_000),
                      "min_hand_travel": f("m: a hand moving less is warned about", default=0.1, ge=0)},
        "mapping": {"Ges01_wavehand": dict(mapping), "Ges06_chickenwing": dict(mapping)},
        "force": {"force": vec("N, world frame", length=3), "t_start": f("s", gt=0), "t_end": f("s", gt=0),
                  "link": Key("str", doc="URDF link pushed"),
                  "point": vec("m, in the link frame", length=3, default=[0.0, 0.0, 0.0])},
        "observer": {"omega": f("rad/s", gt=0), "R": f("", default=1.0, gt=0), "A_tau": f("", default=0.0),
                     "discretization": Key("str", default="foh", choices=("foh", "zoh", "euler"))},
        "admittance": {"K_d": vec("N m/rad", gt=0), "M_d": vec("kg m^2", gt=0), "D_d": vec("N m s/rad", ge=0)},
        "guard": {"margin": f("rad inside the URDF limits", ge=0, lt=0.5),
                  "max_speed": vec("rad/s", gt=0, scalar=True, inf=True)},
        "control_estimate": {"cutoff": f("rad/s, low-pass of tau_hat into eq. (35)", gt=0, inf=True, text=("inf",))},
        "controller": {
            "gains": {"k1": vec("1/s", gt=0, scalar=True), "k2": vec("N m s/rad, > 1/2", gt=0.5, scalar=True)},
            "funnel": {"rho0": f("rad", gt=0), "rho_inf": f("rad", gt=0), "sigma": f("", gt=0), "p": f("1/s", gt=0),
                       "near": Key("str", default="initial", choices=("initial", "opposite"))},
            "network": network,
        },
        "noise": {"q_std": f("rad", ge=0), "qd_std": f("rad/s", ge=0), "seed": Key("int", ge=0)},
        "catalogue": {"mass": f("relative bound of each link's mass error", ge=0, lt=1),
                      "com": f("m, bound of each coordinate of the COM shift", ge=0),
                      "inertia": f("relative bound of each principal second moment", ge=0, lt=1),
                      "seed": Key("int", ge=0)},
        "uncertainty": {"payload_mass": f("kg", gt=0), "payload_link": Key("str"),
                        "payload_offset": vec("m", length=3), "payload_inertia": f("kg m^2", gt=0),
                        "viscous": vec("N m s/rad", ge=0), "coulomb": vec("N m", ge=0),
                        "v_s": f("rad/s, the plant's smooth-sign scale", gt=0)},
        "remedies": {
            "tare": vec("s, [start, end) of the no-contact window", length=2, ge=0),
            "v_s": f("rad/s, the identification's smooth-sign scale (its own choice)", gt=0),
            "cutoff_hz": f("Hz, the identification's zero-phase low-pass", gt=0),
            "stride": Key("int", ge=1, doc="every stride-th sample is fitted"),
            "regularization": f("weight of the pull towards the catalogue", gt=0),
            "excitation": {
                "sinusoid": Key("bool", default=True, doc="run the designed excitation below"),
                "recordings": Key("strs", default=["others"],
                                  doc="other recordings run without contact; 'others': all but the evaluated one"),
                "duration": f("s, of the designed excitation", gt=0),
                "offset": vec("rad", length=7), "amplitude": vec("rad", length=7), "period": vec("s", length=7, gt=0),
            },
        },
        "sensitivity": {"mismatch": Key("floats", doc="catalogue mass bounds (com: 0.1 m per unit)", ge=0, lt=1),
                        "duration": f("s", gt=0)},
        "bandwidth": {"omega": Key("floats", doc="rad/s, the observer's bandwidths of the study", gt=0),
                      "duration": f("s, each run (past the steady window)", gt=0)},
        "ablation": {"duration": f("s", gt=0), "rho_inf": Key("floats", doc="rad, the sweep", gt=0),
                     "theta_off": f("adaptation gain of the row without learning", gt=0),
                     "contact_force": vec("N, the sustained push", length=3),
                     "contact_cutoff": f("rad/s, its tau_hat low-pass", gt=0),
                     "contact_k1_scale": Key("floats", doc="factors of k1 in the contact study's moving rows", gt=0),
                     "contact_still": Key("bool", doc="a contact study row with the operator holding still"),
                     "contact_measurable": f("fraction: a change of max |e| this large is measurable", gt=0, lt=1)},
        "animation": {"fps": f("", default=15.0, gt=0, le=60), "width": Key("int", default=960, ge=16, le=4096),
                      "height": Key("int", default=540, ge=16, le=4096), "gif_fps": f("", default=8.0, gt=0, le=50),
                      "gif_width": Key("int", default=480, ge=16, le=4096)},
        "metrics": {
            "steady_window": vec("s", length=2, ge=0), "rise_window": f("s", gt=0), "min_torque": f("N m", ge=0),
            "return_delay": f("s", ge=0), "bend_min": f("rad", gt=0),
            "unpushed_bend_max": f("rad", gt=0), "unpushed_bend_max_noisy": f("rad", gt=0),
            "return_max": f("rad", gt=0), "return_max_noisy": f("rad", gt=0),
            "steady_error_max_pct": f("%", gt=0), "gripper_travel_min": f("m", gt=0),
            "weight_growth_max": f("fraction, growth of ||W|| over the last quarter of a run", gt=0),
            "joint_travel_min": f("rad", gt=0), "joints_moving_min": Key("int", ge=1),
        },
    }


#: the schema of each experiment: key -> :class:`Key`, or a section (a dict of the same)
SCHEMAS: dict[str, dict] = {
    "tracking": {
        "duration": _f("s, simulated time (at most an hour)", gt=0, le=3600),
        "t_steady": _f("s, start of the steady window of the metrics (< duration)", ge=0),
        "settling_band": _f("settling to within this fraction of |e(0)|", gt=0, lt=1),
        "q0": _vec("rad, initial joint angles"),
        "qd0": _vec("rad/s, initial joint velocities"),
        "arm": Key("str", default="right", choices=("right", "left"), doc="Baxter's arm"),
        "active": _ACTIVE,
        "backend": Key("str", default="numba", choices=("numba", "numpy"), doc="the controllers' step"),
        "reference": {
            "kind": Key("str", default="sinusoid", choices=("teleop", "sinusoid"),
                        doc="'teleop': the front end on a recording; 'sinusoid': offset + amplitude sin(...)"),
            "recording": Key("str", default=None, doc="kind = 'teleop': skeleton recording (repository-relative)"),
            "rate": _f("Hz, kind = 'teleop': the recording resampled to this rate", default=1000.0, gt=0, le=100_000),
            "start": _vec("rad, kind = 'teleop': q_d(0) (the recording is shifted to start there)", default=None),
            "stop_at_end": Key("bool", default=True, doc="kind = 'teleop': the run stops at the recording's end"),
            "offset": _vec("rad, kind = 'sinusoid'"),
            "amplitude": _vec("rad"),
            "period": _vec("s; > 2 ms: more than two of the plant's 1 ms steps per period (Nyquist)", gt=0.002),
            "phase": _vec("rad"),
        },
        "funnel": dict(_FUNNEL),
        "gains": dict(_GAINS),
        "network": dict(_NETWORK),
        "pid": {
            "kp": _vec("N m/rad", gt=0, scalar=True),
            "ki": _vec("N m/(rad s)", ge=0, scalar=True),
            "kd": _vec("N m s/rad", gt=0, scalar=True),
            "integral_limit": _f("rad s, anti-windup bound", gt=0),
        },
        "uncertainty": dict(_PAYLOAD) | {
            "payload_inertia": _f("kg m^2 about each axis", default=1e-4, gt=0),
        },
        "stress": {
            "force": _vec("N, world frame: the operator's push of the stress scenario", length=3),
            "t_start": _f("s, the push starts (inside the run)", gt=0),
            "t_end": _f("s, the push ends (> t_start, at most duration)", gt=0),
            "link": Key("str", default="right_gripper",
                        doc="URDF link pushed (on the configured arm, moved by an active joint); "
                            "absent: the configured arm's gripper (right_gripper or left_gripper)"),
            "point": _vec("m, point of application in the link frame", length=3, default=[0.0, 0.0, 0.0]),
        },
        "acceptance": {
            "max_weight_growth": _f("weights bounded: largest growth of each joint's weight norm over the "
                                    "last quarter of the run, a fraction of its value", default=0.01, gt=0),
        },
    },
    "admittance": {
        "duration": _f("s, simulated time (at most an hour)", gt=0, le=3600),
        "arm": Key("str", default="right", choices=("right", "left"), doc="Baxter's arm"),
        "active": _ACTIVE,
        "q0": _vec("rad, initial joint angles (default: Baxter's posture)", default=None),
        "qd0": _vec("rad/s, initial joint velocities (default: at rest)", default=None),
        "backend": Key("str", default="numba", choices=("numba", "numpy"), doc="the controller's and observer's step"),
        "reference": {
            "offset": _vec("rad"), "amplitude": _vec("rad"), "period": _vec("s; > 2 ms: more than two of the plant's 1 ms steps per period (Nyquist)", gt=0.002),
            "phase": _vec("rad"),
        },
        **_scheme_sections(False),
    },
    "teleop": _teleop_schema(),
    "robustness": {
        "base": Key("str", default="tracking", doc="the experiment configuration each run perturbs (a name or a .toml path)"),
        "controller": Key("str", default="proposed", choices=("proposed", "no_transformation", "pid"),
                          doc="which of Experiment B's controllers"),
        "runs": Key("int", ge=1, doc="number of runs (--runs replaces it)"),
        "seed": Key("int", default=0, ge=0, doc="run i draws from default_rng([seed, i])"),
        "workers": Key("int", default=2, ge=1, le=256, doc="processes of the LocalCluster"),
        "duration": _f("s, each run (at most an hour)", gt=0, le=3600),
        "t_steady": _f("s, start of the steady window (< duration)", ge=0),
        "payload_mass": _vec("kg, [low, high] of the payload's mass", length=2, ge=0),
        "e0_abs": _vec("rad, [low, high] of |e(0)| per joint", length=2),
        "gain_scale": _vec("[low, high] of the factor on k1, k2", length=2),
        "q_std": _f("rad, measurement noise of q", ge=0),
        "qd_std": _f("rad/s, measurement noise of q-dot", ge=0),
    },
    "ablation": {
        "base": Key("str", default="tracking", doc="the experiment configuration each variant changes one thing of"),
        "workers": Key("int", default=2, ge=1, le=256, doc="processes of the LocalCluster"),
        "duration": _f("s, each run (at most the base's duration; absent: the base's)", default=None, gt=0),
        "learning_off": {"theta": _f("adaptation gain of every network: Theta -> this (W-hat stays ~0)", gt=0)},
        "sigma_off": {"gamma": _f("sigma-modification of every network: gamma -> this (no leak)", gt=0)},
        "observer": {
            "omega": _f("rad/s, bandwidth of the Riccati momentum observer feeding tau-hat into eq. (35)", gt=0),
            "discretization": _DISCRETIZATION,
            "cutoff": _f("rad/s, first-order low-pass of tau-hat into eq. (35); inf: unfiltered", default=float("inf"),
                         gt=0, inf=True),
        },
        "sweep": {
            "rho_inf": _vec("rad, the prescribed rho_inf of each run of the sweep", length=None, gt=0),
            "p": _vec("1/s, the prescribed convergence rates of the sweep", length=None, gt=0),
        },
    },
    "observers": {
        "duration": _f("s, each run (the push starts at push.t_start)", gt=0),
        "arm": _ARM,
        "active": _ACTIVE,
        "observers": Key("strs", doc="the observers compared (admit_course.experiments.observers.OBSERVERS)"),
        "scenarios": Key("strs", doc="the scenarios run (admit_course.experiments.observers.SCENARIOS)"),
        "workers": Key("int", default=2, ge=1, le=256, doc="processes of the LocalCluster"),
        "tuning": {
            "omega": _f("rad/s, the one bandwidth of every observer", gt=0),
            "kalman_P0_tau": _f("(N m)^2, the Kalman filter's initial torque variance", gt=0),
            "super_twisting_L": _f("N m/s, the torque rate the sliding terms are sized for", ge=0),
        },
        "push": {
            "force": _vec("N, world frame", length=3),
            "t_start": _f("s, the push starts (inside the run)", gt=0),
            "link": Key("str", doc="URDF link pushed (on the configured arm, moved by an active joint)"),
        },
        "contact": {
            "ramp_time": _f("s, the ramp's rise", gt=0),
            "frequency": _f("Hz, the oscillating contact", gt=0),
            "piece": _f("s, a varying push is held constant over pieces of this length", gt=0),
        },
        "controller": {
            "kp": _vec("N m/rad, PD + gravity", gt=0, scalar=True),
            "kd": _vec("N m s/rad", gt=0, scalar=True),
        },
        "motion": {
            "amplitude": _vec("rad, of the moving scenarios' sinusoid", ge=0, scalar=True),
            "period": _vec("s; > 2 ms", gt=0.002, scalar=True),
        },
        "uncertainty": dict(_PAYLOAD) | {
            "viscous": _vec("N m s/rad, joint friction", ge=0),
            "coulomb": _vec("N m, joint friction", ge=0),
            "v_s": _f("rad/s, smooth sign's scale", gt=0),
        },
        "mismatch": {
            "mass": _f("relative bound of each link's mass error in the catalogue", ge=0, lt=1),
            "com": _f("m, bound of each coordinate of a link's centre-of-mass shift", ge=0),
            "inertia": _f("relative bound of each second moment's change beyond the mass scaling", ge=0, lt=1),
            "seed": Key("int", ge=0, doc="the catalogue's seed"),
        },
        "noise": {
            "low_q_std": _f("rad", ge=0), "low_qd_std": _f("rad/s", ge=0),
            "high_q_std": _f("rad", ge=0), "high_qd_std": _f("rad/s", ge=0),
            "seed": Key("int", ge=0, doc="noise seed"),
        },
        "metrics": {
            "steady_time": _f("s, the steady window is the run's last steady_time seconds", gt=0),
            "min_torque": _f("N m, below this a joint has no % metrics", ge=0),
            "steady_limit_pct": _f("%, the steady error every observer must meet on the step push", gt=0),
        },
        "detection": {
            "noise": Key("str", choices=("low", "high"), doc="noise level of the detection runs"),
            "duration": _f("s, each detection run", gt=0),
            "false_alarm": _f("per-sample false-alarm rate of the threshold", gt=0, lt=1),
            "settle": _f("s, samples before this are not counted", ge=0),
            "window_delay": _f("s after the push starts, from which the alarm is counted", ge=0),
            "required_probability": _f("detection probability that counts as detected", gt=0, le=1),
            "magnitudes": _vec("N, the pushes of the sweep", length=None, gt=0),
            "seeds": _vec("noise seeds: calibration, validation, first push run (integers)", length=3, ge=0),
        },
    },
}

#: the studies that are not the paper's figures, whose configuration may hold a ``[main_job]`` table:
#: the size ``python -m admit_course reproduce`` runs them at (some of the configuration's own keys
#: with smaller values: fewer runs, draws or points), so that the main job keeps its time;
#: ``reproduce --full`` and ``experiment NAME`` run the configuration as written
#: (:func:`admit_course.experiments.job_size`)
SIZED = ("ablation", "observers", "robustness", "teleop")

#: experiments a robustness or ablation configuration can be based on (``base``): their runs are
#: Experiment B's tracking runs, perturbed or changed one thing at a time
BASES = ("tracking",)
#: most centres of one network (the C network's grid has ``nodes_q^n * nodes_qd^n``): its centres,
#: weights and per-step features stay near 100 MB, and a step stays within milliseconds
MAX_NETWORK_NODES = 200_000

_DT_MESSAGE = ("'{path}': dt is not a configuration key: the plant steps at a fixed dt = 1 ms (Baxter's; the "
               "observer's discretisation, the controllers' gains and the metrics are tuned for it), so it would be "
               "ignored; remove it")


# ----------------------------------------------------------------------------- checking one value
def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


#: the magnitudes a number of a configuration may have (0 aside), in the key's SI unit: the shipped
#: files span 1e-12 (a learning rate switched off) to 1.6e3 (a computed-torque gain), and the loop
#: multiplies and divides such values (gains by errors, forces by lever arms, 1/M_d, squared rates),
#: which stays far from float64's overflow (1.8e308) and underflow only inside this window
MAGNITUDE = (1e-15, 1e12)


def _bounds(key: Key, v: float) -> str | None:
    if math.isnan(v):
        return "is NaN"
    if math.isinf(v) and not key.inf:
        return "must be finite"
    for op, bound, ok in (("> ", key.gt, lambda a, b: a > b), (">= ", key.ge, lambda a, b: a >= b),
                          ("< ", key.lt, lambda a, b: a < b), ("<= ", key.le, lambda a, b: a <= b)):
        if bound is not None and not ok(v, bound):
            return f"must be {op}{bound:g}"
    if math.isfinite(v) and v != 0 and not MAGNITUDE[0] <= abs(v) <= MAGNITUDE[1]:
        zero = "" if _bounds(Key(key.kind, gt=key.gt, ge=key.ge, lt=key.lt, le=key.le), 0.0) else "0 or "
        return (f"must be {zero}of magnitude {MAGNITUDE[0]:g} to {MAGNITUDE[1]:g} (the loop's products of such a value "
                f"would overflow or underflow float64)")
    return None


def _shown(v) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _check_value(key: Key, name: str, v, n_joints: int | None, problems: list):
    """``v`` converted (floats as float), or ``None`` after appending to ``problems``."""
    def bad(msg):
        problems.append(f"{name} {msg}, got {_shown(v)}")

    kind = key.kind
    if kind == "bool":
        if not isinstance(v, bool):
            return bad("must be true or false")
        return v
    if kind == "str":
        if not isinstance(v, str):
            return bad("must be a string (in quotes)")
        if key.choices is not None and v not in key.choices:
            close = difflib.get_close_matches(v, key.choices, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            return bad(f"must be one of {', '.join(repr(c) for c in key.choices)}{hint}")
        return v
    if kind == "int":
        if isinstance(v, bool) or not isinstance(v, int):
            return bad("must be an integer")
        why = _bounds(key, float(v))
        return bad(why) if why else v
    if kind == "float":
        if isinstance(v, str) and v in key.text:
            return v
        if not _is_number(v):
            return bad("must be a number" + (f" (or {', '.join(repr(t) for t in key.text)})" if key.text else ""))
        why = _bounds(key, float(v))
        return bad(why) if why else float(v)
    if kind == "floats":
        want = n_joints if key.length == "joints" else key.length
        if key.scalar and _is_number(v):
            why = _bounds(key, float(v))
            return bad(why) if why else float(v)
        if not isinstance(v, list) or not v:
            what = "a list of numbers" + (" or one number" if key.scalar else "")
            return bad(f"must be {what}" + (f" ({want} values)" if want else ""))
        if not all(_is_number(x) for x in v):
            return bad("must contain only numbers")
        if want is not None and len(v) != want:
            per = " (one per active joint)" if key.length == "joints" else ""
            return bad(f"must have {want} values{per}, not {len(v)}")
        for x in v:
            why = _bounds(key, float(x))
            if why:
                return bad(f"values {why}")
        return [float(x) for x in v]
    if kind == "strs":
        if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
            return bad("must be a non-empty list of strings")
        return list(v)
    raise AssertionError(kind)  # pragma: no cover


def _walk(raw: dict, schema: dict, prefix: str, n_joints: int | None, problems: list) -> dict:
    out = {}
    for k, v in raw.items():
        path = f"{prefix}{k}"
        if k not in schema:
            if k == "dt":
                problems.append(_DT_MESSAGE.format(path=path))
                continue
            close = difflib.get_close_matches(k, list(schema), n=1, cutoff=0.6)
            where = f"in [{prefix[:-1]}]" if prefix else "at the top level"
            hint = f"did you mean {prefix + close[0]!r}?" if close else f"valid keys {where}: {', '.join(schema)}"
            problems.append(f"unknown key {path!r} ({hint})")
            continue
        spec = schema[k]
        if isinstance(spec, dict):
            if not isinstance(v, dict):
                problems.append(f"{path} must be a table ([{path}]), got {_shown(v)}")
                continue
            out[k] = _walk(v, spec, f"{path}.", n_joints, problems)
        else:
            if isinstance(v, dict):
                problems.append(f"{path} must be a value, not a table")
                continue
            checked = _check_value(spec, path, v, n_joints, problems)
            if checked is not None:
                out[k] = checked
    for k, spec in schema.items():
        path = f"{prefix}{k}"
        if k in raw:
            continue
        if isinstance(spec, dict):
            sub: list = []
            out[k] = _walk({}, spec, f"{path}.", n_joints, sub)
            if sub:
                problems.append(f"missing section [{path}] (keys: {', '.join(spec)})")
        elif spec.required:
            problems.append(f"missing key {path!r} ({spec.doc})" if spec.doc else f"missing key {path!r}")
        else:
            d = spec.default
            out[k] = list(d) if isinstance(d, list) else d
    return out


def _walk_part(raw: dict, schema: dict, prefix: str, n_joints: int | None, problems: list) -> dict:
    """The keys ``raw`` has, checked against ``schema`` as :func:`_walk` checks them (unknown keys,
    types, ranges), without filling in or asking for the others: a part of a configuration."""
    out = {}
    for k, v in raw.items():
        path = f"{prefix}{k}"
        spec = schema.get(k)
        if spec is None:
            close = difflib.get_close_matches(k, list(schema), n=1, cutoff=0.6)
            hint = f"did you mean {prefix + close[0]!r}?" if close else f"valid keys: {', '.join(schema)}"
            problems.append(f"unknown key {path!r} ({hint})")
        elif isinstance(spec, dict):
            if not isinstance(v, dict):
                problems.append(f"{path} must be a table ([{path}]), got {_shown(v)}")
            else:
                out[k] = _walk_part(v, spec, f"{path}.", n_joints, problems)
        elif isinstance(v, dict):
            problems.append(f"{path} must be a value, not a table")
        else:
            checked = _check_value(spec, path, v, n_joints, problems)
            if checked is not None:
                out[k] = checked
    return out


def merged(config: dict, part: dict) -> dict:
    """``config`` with the values of ``part`` (a part of a configuration, nested alike) in place of its own."""
    out = dict(config)
    for k, v in part.items():
        out[k] = merged(config[k], v) if isinstance(v, dict) and isinstance(config.get(k), dict) else v
    return out


def _check_main_job(raw: dict, main, experiment: str, n_joints: int | None, problems: list) -> dict:
    """The ``[main_job]`` table of a study (:data:`SIZED`): keys of the experiment's own schema with
    the main job's values, each checked like the key it replaces; the configuration with them in
    place must be valid as a whole."""
    if not isinstance(main, dict):
        problems.append(f"main_job must be a table ([main_job]) of the configuration's own keys, got {_shown(main)}")
        return {}
    part = _walk_part(main, SCHEMAS[experiment], "main_job.", n_joints, problems)
    if problems:
        return part
    sub: list = []
    cfg = _walk(merged(raw, main), SCHEMAS[experiment], "", n_joints, sub)
    if not sub:
        _cross_checks(cfg, experiment, sub)
    problems.extend(f"with [main_job]'s values: {p}" for p in sub)
    return part


# ----------------------------------------------------------------------------- cross-field checks
@lru_cache(maxsize=1)
def _urdf_links() -> frozenset | None:
    try:
        from admit_course.robot.urdf import baxter_urdf_path, parse_urdf

        return frozenset(parse_urdf(baxter_urdf_path()).links)
    except Exception:  # noqa: BLE001 - the existence check is skipped without the URDF
        return None


@lru_cache(maxsize=1)
def _urdf_chains() -> dict | None:
    """Link -> the movable joints between it and the base (``None`` without the URDF)."""
    try:
        from admit_course.robot.urdf import baxter_urdf_path, parse_urdf

        robot = parse_urdf(baxter_urdf_path())
        return {link: tuple(robot.chain_joints(link)) for link in robot.links}
    except Exception:  # noqa: BLE001 - the chain check is skipped without the URDF
        return None


def _link_problem(key: str, link: str, arm, active, what: str) -> str | None:
    """Why ``link`` (the value of ``key``) is no link the arm's active joints move, or ``None``.
    A payload or a push elsewhere (the other arm, the head, the torso, a link before the first
    active joint) would change nothing the simulated joints feel."""
    from admit_course.robot.urdf import ARM_JOINTS

    chains = _urdf_chains()
    if chains is None or link not in chains or arm is None:   # without the URDF: the name's side only
        side = _side(link)
        if arm is not None and side not in (None, arm):
            return f"{key} = {link!r} is on the {side} arm, but arm = {arm!r}"
        return None
    chain = chains[link]
    sides = {j.partition("_")[0] for j in chain if j.partition("_")[2] in ARM_JOINTS}
    other = "left" if arm == "right" else "right"
    use = f"a {what} there changes nothing the simulated joints feel; use a link the active joints move, e.g. '{arm}_gripper'"
    if other in sides or (not sides and _side(link) == other):
        return f"{key} = {link!r} is on the {other} arm, but arm = {arm!r}: {use}"
    if arm not in sides:
        moved = f"moved only by {list(chain)}" if chain else "fixed to the base"
        return f"{key} = {link!r} is moved by no joint of the {arm} arm ({moved}): {use}"
    if isinstance(active, list) and all(isinstance(a, str) and a in ARM_JOINTS for a in active):
        if not {f"{arm}_{a}" for a in active} & set(chain):
            short = [j.partition("_")[2] for j in chain]
            return (f"{key} = {link!r} is moved by none of the active joints {active} (only by {short}, frozen): "
                    f"{use}")
    return None


def _side(link: str) -> str | None:
    for side, heads in (("right", ("right_", "r_")), ("left", ("left_", "l_"))):
        if link.startswith(heads):
            return side
    return None


def _get(cfg: dict, dotted: str):
    node = cfg
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _cross_checks(cfg: dict, experiment: str, problems: list) -> None:
    from admit_course.robot.urdf import ARM_JOINTS

    g = lambda k: _get(cfg, k)  # noqa: E731
    active = g("active")
    if active is not None:
        bad = [a for a in active if a not in ARM_JOINTS]
        if bad:
            problems.append(f"active: unknown joint(s) {bad}; Baxter's are {', '.join(ARM_JOINTS)}")
        elif len(set(active)) != len(active):
            problems.append(f"active lists a joint twice: {active}")
        elif list(active) != sorted(active, key=ARM_JOINTS.index):
            problems.append(f"active must list the joints base to tip ({', '.join(ARM_JOINTS)}), got {active}")
        if experiment in ("admittance", "teleop") and not {"e1", "w0"} <= set(active):
            problems.append(f"active must include e1 and w0 (the acceptance lines are theirs), got {active}")
    arm = g("arm")
    for key, what in (("force.link", "push"), ("stress.link", "push"), ("uncertainty.payload_link", "payload")):
        link = g(key)
        if link is None:
            continue
        links = _urdf_links()
        if links is not None and link not in links:
            close = difflib.get_close_matches(link, sorted(links), n=1)
            problems.append(f"{key}: no link {link!r} in Baxter's URDF" + (f" (did you mean {close[0]!r}?)" if close else ""))
            continue
        why = _link_problem(key, link, arm, active, what)
        if why:
            problems.append(why)
    if experiment == "observers":
        _observer_names(cfg, problems)
    duration = g("duration")
    # the funnel, for each experiment's section
    for sec in ("funnel", "controller.funnel"):
        r0, ri = g(f"{sec}.rho0"), g(f"{sec}.rho_inf")
        if r0 is not None and ri is not None and not ri < r0:
            problems.append(f"{sec}.rho_inf = {ri:g} must be < {sec}.rho0 = {r0:g}")
    for sec in ("network", "controller.network"):
        lo, hi = g(f"{sec}.q_low"), g(f"{sec}.q_high")
        if isinstance(lo, list) and isinstance(hi, list) and len(lo) == len(hi) and not all(a < b for a, b in zip(lo, hi)):
            problems.append(f"{sec}.q_low {lo} must be below {sec}.q_high {hi} on every joint")
    for sec in ("network", "controller.network"):
        nq, nqd = g(f"{sec}.nodes_q"), g(f"{sec}.nodes_qd")
        if isinstance(nq, int) and isinstance(nqd, int) and isinstance(active, list) and active:
            n = len(active)
            nodes = nq ** n * nqd ** n
            if nodes > MAX_NETWORK_NODES:
                gib = nodes * (2 * n + 2 * n * n) * 8 / 2**30   # centres (2n) and weights (n x n) per node
                problems.append(f"{sec}.nodes_q = {nq}, {sec}.nodes_qd = {nqd} with {n} active joints give the C "
                                f"network {nq}^{n} x {nqd}^{n} = {nodes:.3g} centres (about {gib:.3g} GiB), more than "
                                f"{MAX_NETWORK_NODES:,} (MAX_NETWORK_NODES): lower them")
            else:
                _check_network_grid(cfg, sec, n, problems)
    if experiment in ("robustness", "ablation"):
        _check_base(g("base"), experiment, problems)
    if experiment == "tracking":
        ts = g("t_steady")
        if ts is not None and duration is not None and not ts < duration:
            problems.append(f"t_steady = {ts:g} s must be before the end of the run (duration = {duration:g} s)")
        ref = g("reference") or {}
        t0, t1 = g("stress.t_start"), g("stress.t_end")
        if t0 is not None and t1 is not None and duration is not None:
            if not t0 < duration:
                problems.append(f"stress.t_start = {t0:g} s lies outside the run (duration = {duration:g} s)")
            elif not t0 < t1 <= duration:
                problems.append(f"stress.t_end = {t1:g} s must be after stress.t_start = {t0:g} s and at most "
                                f"the run's end (duration = {duration:g} s)")
        if ref.get("kind") == "teleop":
            _check_recording(ref.get("recording"), "reference.recording", problems)
            if ref.get("start") is None:
                problems.append("missing key 'reference.start' (rad, q_d(0), required with kind = 'teleop')")
        q0, rho0, sigma, near = g("q0"), g("funnel.rho0"), g("funnel.sigma"), g("funnel.near")
        if q0 is not None and rho0 is not None and sigma is not None and near is not None:
            if ref.get("kind") == "teleop":
                qd0 = ref.get("start")
            elif all(isinstance(ref.get(k), list) for k in ("offset", "amplitude", "phase")):
                qd0 = [o + a * math.sin(p) for o, a, p in zip(ref["offset"], ref["amplitude"], ref["phase"])]
            else:
                qd0 = None
            if qd0 is not None and len(qd0) == len(q0):
                limit = rho0 if near == "initial" else sigma * rho0
                for j, (a, b) in enumerate(zip(q0, qd0)):
                    if abs(a - b) >= limit:
                        problems.append(f"q0[{j}] - q_d(0)[{j}] = {a - b:.4g} rad lies outside the funnel: with "
                                        f"funnel.near = {near!r} |e(0)| must be < {limit:g} rad")
    else:
        t0, t1 = g("force.t_start"), g("force.t_end")
        if t0 is not None and t1 is not None:
            if not t0 < t1:
                problems.append(f"force.t_end = {t1:g} s must be after force.t_start = {t0:g} s")
            elif duration is not None:
                if not t1 <= duration:
                    problems.append(f"the push [force.t_start, force.t_end] = [{t0:g}, {t1:g}] s must end within the "
                                    f"run (duration = {duration:g} s)")
                delay = g("metrics.return_delay")
                if delay is not None and not t1 + delay < duration:
                    problems.append(f"force.t_end + metrics.return_delay = {t1 + delay:g} s must be before the end of "
                                    f"the run (duration = {duration:g} s): the return check needs samples")
            sw = g("metrics.steady_window")
            if isinstance(sw, list) and len(sw) == 2 and not (t0 <= sw[0] < min(sw[1], t1)):
                problems.append(f"metrics.steady_window {sw} must start inside the push [{t0:g}, {t1:g}) s "
                                f"and before its own end")
            tare = g("remedies.tare")
            if isinstance(tare, list) and len(tare) == 2 and not (tare[0] < tare[1] <= t0):
                problems.append(f"remedies.tare {tare} must be a window [start, end), start < end, "
                                f"before the push (force.t_start = {t0:g} s)")
        if experiment == "admittance":
            ident, tare = g("remedies.identification_duration"), g("remedies.tare")
            if ident is not None and isinstance(tare, list) and len(tare) == 2 and not ident > tare[1]:
                problems.append(f"remedies.identification_duration = {ident:g} s must be longer than the tare "
                                f"window's end ({tare[1]:g} s)")
        if experiment == "teleop":
            name, mapping = g("recording.name"), g("mapping") or {}
            if name is not None and name not in mapping:
                problems.append(f"recording.name = {name!r} has no [mapping.{name}] section; recordings with a "
                                f"mapping: {', '.join(sorted(mapping))}")
            elif name is not None and duration is not None:
                rel = f"data/kinect/{name}.csv"
                if _check_recording(rel, "recording.name", problems):
                    _check_duration_in_recording(rel, g("recording.rate"), duration, problems)


def _check_network_grid(cfg: dict, sec: str, n: int, problems: list) -> None:
    """The network's grid as the run will lay it (:func:`admit_course.control.adaptive.check_grid`):
    degenerate grids (identical nodes, a span or width beyond float64) are refused here, before
    any output is touched, with the key's section named."""
    net = _get(cfg, sec)
    if not isinstance(net, dict) or not all(k in net for k in ("q_low", "q_high", "qd_max", "nodes_q", "nodes_qd")):
        return
    if not (isinstance(net["q_low"], list) and len(net["q_low"]) == n):
        return     # its shape is reported by the key's own check
    from admit_course.control.adaptive import check_grid

    try:
        check_grid(net["q_low"], net["q_high"], net["qd_max"], net["nodes_q"], net["nodes_qd"],
                   net.get("width_scale", 1.0))
    except ValueError as exc:
        problems.append(f"{sec}: {exc}")


def _observer_names(cfg: dict, problems: list) -> None:
    """The observer benchmark: its observers and scenarios must be ones it knows (the valid names in
    the message), each listed once; its push inside the run."""
    from admit_course.experiments.observers import OBSERVERS, SCENARIOS

    for key, valid in (("observers", OBSERVERS), ("scenarios", SCENARIOS)):
        names = cfg.get(key)
        if not isinstance(names, list):
            continue
        bad = [x for x in names if x not in valid]
        if bad:
            problems.append(f"{key}: unknown {', '.join(repr(b) for b in bad)}; valid: {', '.join(valid)}")
        elif len(set(names)) != len(names):
            problems.append(f"{key} lists a name twice: {names}")
    t0, T = _get(cfg, "push.t_start"), cfg.get("duration")
    if t0 is not None and T is not None and not t0 < T:
        problems.append(f"push.t_start = {t0:g} s must be inside the run (duration = {T:g} s)")
    force = _get(cfg, "push.force")
    if isinstance(force, list) and not any(force):
        problems.append("push.force = [0, 0, 0] is no push (the detection sweep pushes along its direction)")
    seeds = _get(cfg, "detection.seeds")
    if isinstance(seeds, list) and not all(float(x).is_integer() for x in seeds):
        problems.append(f"detection.seeds must be integers, got {seeds}")


def _recording_path(rel) -> Path:
    from admit_course.experiments import REPO_ROOT

    path = Path(rel)
    return path if path.is_absolute() else REPO_ROOT / path


def _check_recording(rel, key: str, problems: list) -> bool:
    """Whether the recording ``rel`` (the value of ``key``) exists; a problem appended if not."""
    from admit_course.experiments import REPO_ROOT

    if rel is None:
        problems.append(f"missing key {key!r} (the skeleton recording)")
        return False
    path = _recording_path(rel)
    if not path.is_file():
        problems.append(f"{key}: no such recording {path} (relative paths start at the repository, {REPO_ROOT})")
        return False
    return True


def _check_duration_in_recording(rel, rate, duration: float, problems: list) -> None:
    """``duration`` at most the recording's length on its ``rate`` grid (the last grid point at or
    before its last frame, :func:`admit_course.teleop.conditioning.grid_size`): the recording is
    read here, so a run that would outlast it is refused before anything is written."""
    from admit_course.teleop.conditioning import grid_size
    from admit_course.teleop.skeleton import load_recording

    path = _recording_path(rel)
    try:
        rec = load_recording(path)
    except (ValueError, OSError) as exc:
        problems.append(f"recording.path: {exc}")
        return
    span = float(rec.t[-1] - rec.t[0])
    end = (grid_size(span, rate) - 1) / rate if span > 0 else 0.0
    if duration > end:
        problems.append(f"duration = {duration:g} s is longer than the recording {path.name} ({end:.3f} s at "
                        f"recording.rate = {rate:g} Hz): at most {end:.3f} s")


def _check_base(base, experiment: str, problems: list) -> None:
    """``base`` names an experiment of :data:`BASES`, or a ``.toml`` file that is a valid
    configuration of one."""
    if base is None:
        return
    if base in BASES:
        return
    valid = ", ".join(repr(b) for b in BASES)
    if not base.endswith(".toml"):
        problems.append(f"base = {base!r}: {'an' if experiment[:1] in 'aeiou' else 'a'} {experiment} configuration can be based on {valid} (or the path of a "
                        f".toml configuration of it), not {base!r}")
        return
    from admit_course.experiments import load_config

    path = Path(base)      # as the experiment reads it
    try:
        load_config(path, experiment=BASES[0] if len(BASES) == 1 else None)
    except FileNotFoundError:
        problems.append(f"base = {base!r}: no such configuration {path}")
    except ValueError as exc:
        problems.append(f"base = {base!r} is not a valid configuration of {valid}: {exc}")


# ----------------------------------------------------------------------------- entry points
def schema_of(experiment: str) -> dict | None:
    """The schema of ``experiment``: :data:`SCHEMAS`, else its module's own ``SCHEMA`` (a dict of
    :class:`Key` and sections, the same layout), else ``None``."""
    if experiment in SCHEMAS:
        return SCHEMAS[experiment]
    try:
        from admit_course import experiments

        return getattr(experiments.get(experiment), "SCHEMA", None)
    except ValueError:
        return None


def validate(raw: dict, experiment: str, source="<config>") -> dict:
    """Check ``raw`` (a parsed TOML document) against the schema of ``experiment`` and return it
    with every default filled in; raises :class:`ConfigError` naming ``source`` and every problem.

    An experiment without a schema (:func:`schema_of`; a new one) gets its configuration back
    unchecked, with a one-line warning on stderr saying so."""
    if not isinstance(raw, dict):
        raise ConfigError(source, f"expected a TOML table, got {type(raw).__name__}")
    schema = schema_of(experiment)
    if schema is None:
        import sys

        print(f"admit_course: warning: {source}: experiment {experiment!r} has no configuration schema "
              f"(admit_course.experiments.schema.SCHEMAS or its module's SCHEMA): its keys are not checked",
              file=sys.stderr)
        return raw
    problems: list = []
    active = raw.get("active")
    n = len(active) if isinstance(active, list) and active else None
    main = None
    if experiment in SIZED and "main_job" in raw:
        raw = dict(raw)
        main = raw.pop("main_job")
    cfg = _walk(raw, schema, "", n, problems)
    stress = raw.get("stress")
    if (isinstance(schema.get("stress"), dict) and "link" in schema["stress"] and isinstance(cfg.get("stress"), dict)
            and not (isinstance(stress, dict) and "link" in stress) and cfg.get("arm") in ("right", "left")):
        cfg["stress"]["link"] = f"{cfg['arm']}_gripper"   # the default push is at the configured arm's gripper
    if not problems:
        _cross_checks(cfg, experiment, problems)
    if experiment in SIZED:
        cfg["main_job"] = {} if main is None or problems else _check_main_job(raw, main, experiment, n, problems)
    if problems:
        raise ConfigError(source, problems)
    return cfg


def defaults(experiment: str) -> dict:
    """The optional keys of ``experiment`` and their defaults (nested like the TOML file)."""
    def walk(schema):
        out = {}
        for k, spec in schema.items():
            if isinstance(spec, dict):
                sub = walk(spec)
                if sub:
                    out[k] = sub
            elif not spec.required:
                out[k] = spec.default
        return out

    return walk(SCHEMAS[experiment])


def describe(experiment: str) -> str:
    """The schema of ``experiment`` as text: one line per key (type, range, default, meaning)."""
    lines = []

    def walk(schema, prefix):
        for k, spec in schema.items():
            if isinstance(spec, dict):
                lines.append(f"[{prefix}{k}]")
                walk(spec, f"{prefix}{k}.")
                continue
            rng = " ".join(f"{op}{v:g}" for op, v in ((">", spec.gt), (">=", spec.ge), ("<", spec.lt), ("<=", spec.le))
                           if v is not None)
            kind = spec.kind + (f"[{spec.length}]" if spec.length else "") + (" or float" if spec.scalar else "")
            extra = f" one of {list(spec.choices)}" if spec.choices else ""
            req = "required" if spec.required else f"default {spec.default!r}"
            unused = f" (unused: {spec.unused})" if spec.unused else ""
            lines.append(f"  {prefix}{k}: {kind} {rng}{extra}, {req}; {spec.doc}{unused}".replace("  ,", ","))

    walk(SCHEMAS[experiment], "")
    return "\n".join(lines)


def guess_experiment(raw: dict) -> str | None:
    """The experiment whose schema's tables best match the top-level tables of ``raw`` (a
    configuration file not named ``<experiment>.toml``): tables in common, minus tables the file
    has and the schema does not, minus the schema's tables the file lacks; ``None`` unless one
    experiment scores best, above zero."""
    if not isinstance(raw, dict):
        return None
    tables = {k for k, v in raw.items() if isinstance(v, dict)}
    scores = {}
    for name, schema in SCHEMAS.items():
        own = {k for k, v in schema.items() if isinstance(v, dict)}
        scores[name] = len(tables & own) - len(tables - own) - len(own - tables)
    best = max(scores.values())
    top = [n for n, v in scores.items() if v == best]
    return top[0] if best > 0 and len(top) == 1 else None
