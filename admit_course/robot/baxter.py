"""The plant: the real Baxter (``example-robot-data``'s ``baxter_description``) in PyBullet.

``Baxter(arm="right", active=("e1", "w0"))`` loads the URDF in a private PyBullet client
(``p.DIRECT``, headless) with ``URDF_USE_INERTIA_FROM_FILE`` and a fixed step (1 kHz by
default). Only the *active* joints move; every other joint — the rest of the arm, the other
arm, the head and the gripper fingers — is frozen at a configured posture **in the URDF
itself** (see :func:`admit_course.robot.urdf.specialise_urdf`): the link inertias are unchanged,
there are no motors holding locked joints, no collision meshes (no contact is simulated) and
no visual meshes (:meth:`Baxter.render` loads a visual copy in its own client on first use),
so PyBullet integrates exactly

    M(q) q̈ + C(q, q̇) q̇ + G(q) + τ_ext = τ                                    eq. (4)

for the active joints, and :attr:`Baxter.model` (:mod:`admit_course.robot.dynamics`, computed from
the URDF without PyBullet) is its exact nominal model.

Joint damping: the URDF gives every joint ``damping="0.7"``. Eq. (4) has no friction term,
so the plant **removes it** (URDF damping, PyBullet's joint, linear and angular damping all
set to 0; friction, when wanted, is a :class:`JointFriction` of known form); the momentum observer then reads ~0 with no external force, which the tests of
:mod:`admit_course.estimation.observer` check. Joint torques are clipped to Baxter's effort limits from
the URDF (50 N m for s*, e*; 15 N m for w*) and every clipping is counted.

Joint limits: PyBullet enforces the URDF's position limits of the active joints as hard stops,
as the real arm's mechanical stops do (``e1`` cannot go below −0.05 rad). The nominal model
knows nothing of them: a reference must stay inside the limits, and a torque observer sees
a stop's reaction as an external torque. :meth:`Baxter.limit_contacts` says which joints touch
a stop; the runner counts these joint-stop contacts per joint, with the first time.

An uncertain plant: a :class:`Payload` (extra mass at a link) and a :class:`JointFriction`
(viscous + Coulomb per joint, as the real Baxter's joints have) act in the plant only;
:attr:`Baxter.model` stays the URDF's nominal model.

The default posture is the paper's experiment (§IV): the right arm held horizontal, active
``e1`` (elbow pitch) and ``w0`` (wrist roll). With ``s1 = 0`` the upper arm is horizontal and
``e0 = π/2`` turns the elbow so that ``e1``'s axis is vertical: ``e1`` moves the forearm in a
horizontal plane, and a vertical force at the end-effector produces no torque on it, while the
bent wrist (``w1 = 1 rad``) puts the gripper off the ``w0`` axis, so the same force gives a
clearly non-zero torque on ``w0`` (the discussion of Fig. 14).
"""
from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from admit_course.checks import ArgumentError, integer, number, numbers, vector
from admit_course.robot.dynamics import RigidBodyModel, build_model
from admit_course.robot.urdf import ARM_JOINTS, Robot, check_active_joints, baxter_urdf_path, parse_urdf, specialise_urdf

__all__ = ["Baxter", "ExternalForce", "JointFriction", "Payload", "LIMIT_CONTACT_TOL", "SimulationDiverged", "DEFAULT_POSTURE", "OTHER_ARM_POSTURE"]

#: The paper's experiment posture of the working arm (rad), §IV.
DEFAULT_POSTURE = {"s0": 0.0, "s1": 0.0, "e0": np.pi / 2, "e1": 0.0, "w0": 0.1, "w1": 1.0, "w2": 0.0}
#: Posture of the idle arm (rad): tucked forward, well inside the joint limits.
OTHER_ARM_POSTURE = {"s0": 0.0, "s1": -0.55, "e0": 0.0, "e1": 0.75, "w0": 0.0, "w1": 1.26, "w2": 0.0}


@contextlib.contextmanager
def _quiet_stdout(stream: str = "stdout"):
    """Silence C-level ``stream`` ("stdout" or "stderr") for the block: PyBullet's URDF importer
    warns on stdout that the fixed ``base`` link has no inertial data (irrelevant for a fixed
    base), and importing it prints its build time on stderr."""
    py = getattr(sys, stream)
    try:
        py.flush()
        orig = getattr(sys, f"__{stream}__")
        fd = orig.fileno() if orig is not None else (1 if stream == "stdout" else 2)
        saved = os.dup(fd)
    except (OSError, ValueError, AttributeError):
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


with _quiet_stdout("stderr"):   # PyBullet prints its build time on stderr when imported
    import pybullet as p  # noqa: E402


class SimulationDiverged(RuntimeError):
    """The simulated state became non-finite or faster than the configured bound."""


def _numbers(x, shape: tuple, name: str, what: str) -> np.ndarray:
    """``x`` as a finite float array of ``shape``, or a ``ValueError`` ``"{name} must be {what},
    got ..."``; a string, ``None`` or a bool is refused, never converted."""
    a = numbers(x, name, what, error=ValueError)
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be {what}, got {x!r}")
    return a


def _number_or_inf(x, name: str, **bounds) -> float:
    """:func:`~admit_course.checks.number`, but ``inf`` (no bound, no end) is accepted."""
    if isinstance(x, (float, np.floating)) and x == math.inf:
        return math.inf
    try:
        return number(x, name, **bounds)
    except ArgumentError as exc:
        raise ArgumentError(str(exc).replace("a finite number", "a finite number (or inf)", 1)) from None


def _link_name(x, name: str) -> str:
    if not isinstance(x, str) or not x:
        raise TypeError(f"{name} must be a URDF link name (a str), got {x!r} ({type(x).__name__})")
    return x


@dataclass(frozen=True)
class ExternalForce:
    """A force (world frame, N) applied at ``point`` (m, in the frame of URDF link ``link``)
    from ``t_start`` to ``t_end`` (s, half-open window ``[t_start, t_end)``; ``t_end = inf``:
    no end). :meth:`Baxter.add_force` refuses a link that no active joint moves."""

    force: tuple[float, float, float]
    t_start: float = 0.0
    t_end: float = np.inf
    link: str = "right_gripper"
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        f = _numbers(self.force, (3,), "ExternalForce.force", "3 finite numbers (N)")
        pt = _numbers(self.point, (3,), "ExternalForce.point", "3 finite numbers (m)")
        t0 = number(self.t_start, "ExternalForce.t_start")
        t1 = _number_or_inf(self.t_end, "ExternalForce.t_end")
        _link_name(self.link, "ExternalForce.link")
        if not t1 > t0:
            raise ValueError(f"ExternalForce window must have t_end > t_start, got [{t0}, {t1})")
        object.__setattr__(self, "force", tuple(f.tolist()))
        object.__setattr__(self, "point", tuple(pt.tolist()))
        object.__setattr__(self, "t_start", t0)
        object.__setattr__(self, "t_end", t1)

    def active(self, t: float) -> bool:
        return self.t_start <= t < self.t_end


@dataclass(frozen=True)
class Payload:
    """An unknown point-like mass rigidly attached to ``link`` (plant only, not in ``model``).
    :class:`Baxter` refuses a link that no active joint moves (the payload would change nothing)."""

    mass: float = 1.0  #: kg
    link: str = "right_gripper"
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  #: m, COM in the link frame
    inertia: float = 1e-4  #: kg m^2, about each axis at the COM

    def __post_init__(self):
        object.__setattr__(self, "mass", number(self.mass, "Payload.mass", minimum=0.0, exclusive=True))
        object.__setattr__(self, "inertia", number(self.inertia, "Payload.inertia", minimum=0.0, exclusive=True))
        off = _numbers(self.offset, (3,), "Payload.offset", "3 finite numbers (m)")
        object.__setattr__(self, "offset", tuple(off.tolist()))
        _link_name(self.link, "Payload.link")


@dataclass(frozen=True)
class JointFriction:
    """Joint friction of the plant only (the nominal model and the observer know nothing of it).

    Per active joint (base to tip), the torque opposing the motion::

        τ_f(q̇) = F_v q̇ + F_c tanh(q̇ / v_s)

    viscous : (n,) N m s/rad, ``F_v ≥ 0``; coulomb : (n,) N m, ``F_c ≥ 0``;
    v_s : rad/s, the velocity over which the Coulomb term changes sign (a smooth sign: an
    explicit-torque simulation with a discontinuous sign chatters at rest).
    """

    viscous: tuple = (0.0,)
    coulomb: tuple = (0.0,)
    v_s: float = 0.01

    def __post_init__(self):
        for name in ("viscous", "coulomb"):
            raw = getattr(self, name)
            what = "a list of finite numbers"
            v = np.atleast_1d(numbers(raw, f"JointFriction.{name}", what, error=ValueError))
            if v.ndim != 1 or not np.all(np.isfinite(v)):
                raise ValueError(f"JointFriction.{name} must be {what}, got {raw!r}")
            if np.any(v < 0):
                raise ValueError(f"JointFriction.{name} must be >= 0 (friction dissipates), got {v.tolist()}")
            object.__setattr__(self, name, tuple(v.tolist()))
        if len(self.viscous) != len(self.coulomb):
            raise ValueError(f"JointFriction.viscous and .coulomb must have the same length, got "
                             f"{len(self.viscous)} and {len(self.coulomb)}")
        object.__setattr__(self, "v_s", number(self.v_s, "JointFriction.v_s", minimum=0.0, exclusive=True))

    def torque(self, qd) -> np.ndarray:
        """``τ_f(q̇)`` (n,), N m."""
        qd = np.asarray(qd, float)
        return np.asarray(self.viscous) * qd + np.asarray(self.coulomb) * np.tanh(qd / self.v_s)


#: a joint within this distance (rad) of a position limit, or beyond it, is in contact with its stop
LIMIT_CONTACT_TOL = 1e-4


class _Push:
    """What applying an :class:`ExternalForce` needs at every step, computed once: the link's
    index (−1: the base), the force as a list and as an array, its point in the two frames
    PyBullet takes (both constant in the link): ``point_com``, in the link's COM (inertial)
    frame, for the world position; ``point_jacobian``, the link-frame point in the COM frame's
    axes, for ``calculateJacobian``; and ``exact``, the force on the plant's exact model
    (:class:`~admit_course.robot._fast_rigid_body.PointForce`: its joint torque, compiled)."""

    __slots__ = ("force", "link", "force_list", "force_array", "point_com", "point_jacobian", "exact")

    def __init__(self, force: ExternalForce, link: int, point_com: np.ndarray, point_jacobian: list, exact):
        self.force, self.link, self.point_com, self.point_jacobian = force, link, point_com, point_jacobian
        self.force_list = list(map(float, force.force))
        self.force_array = np.asarray(force.force, float)
        #: the force's joint torque from the plant's exact model, compiled (a PointForce)
        self.exact = exact


def _check_posture(posture: dict, defaults: dict, limits: dict[str, tuple[float, float]], what: str) -> dict[str, float]:
    """``posture`` over ``defaults`` (joints it does not name keep their default), checked."""
    if not isinstance(posture, dict):
        raise TypeError(f"{what} must be a dict of joint angles (rad) by name, got {posture!r}")
    unknown = set(posture) - set(ARM_JOINTS)
    if unknown:
        raise ValueError(f"unknown joint names in {what}: {sorted(unknown)}; expected {ARM_JOINTS}")
    out = {}
    for name in ARM_JOINTS:
        v = number(posture.get(name, defaults[name]), f"{what}[{name!r}] (rad)")
        lo, hi = limits[name]
        if not np.isfinite(v) or not lo <= v <= hi:
            raise ValueError(f"{what}[{name!r}] = {v} is outside the joint limits [{lo}, {hi}]")
        out[name] = v
    return out


def _add_payload_xml(urdf: Path, payload: Payload) -> None:
    import xml.etree.ElementTree as ET

    tree = ET.parse(urdf)
    root = tree.getroot()
    link = ET.SubElement(root, "link", name="payload")
    inert = ET.SubElement(link, "inertial")
    ET.SubElement(inert, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inert, "mass", value=repr(float(payload.mass)))
    i = repr(float(payload.inertia))
    ET.SubElement(inert, "inertia", ixx=i, iyy=i, izz=i, ixy="0", ixz="0", iyz="0")
    joint = ET.SubElement(root, "joint", name="payload_fixed", type="fixed")
    ET.SubElement(joint, "origin", xyz=" ".join(repr(float(v)) for v in payload.offset), rpy="0 0 0")
    ET.SubElement(joint, "parent", link=payload.link)
    ET.SubElement(joint, "child", link="payload")
    tree.write(urdf)


class Baxter:
    """PyBullet plant of one Baxter arm with a chosen set of active joints.

    Parameters
    ----------
    arm : {"right", "left"}
    active : sequence of str
        Active joints by Baxter's names (``s0 s1 e0 e1 w0 w1 w2``), base to tip.
    posture : dict, optional
        Angles (rad) of the working arm's joints; active joints start there. Joints it does
        not name keep :data:`DEFAULT_POSTURE` (the paper's horizontal posture).
    other_arm : dict, optional
        Posture of the idle arm, over :data:`OTHER_ARM_POSTURE`.
    dt : float
        Fixed time step, s (default 1e-3, i.e. 1 kHz).
    payload : Payload, optional
        Extra mass in the plant only (``model`` stays nominal, ``true_model`` includes it), on a
        link an active joint moves (one that none moves is refused: it would change nothing).
    friction : JointFriction, optional
        Joint friction in the plant only (one value per active joint); ``step`` applies
        ``τ − τ_f(q̇)`` to the joints, and returns the motor torque ``τ`` (what a controller and
        an observer know).
    max_speed : float
        Divergence bound on ``|q̇|``, rad/s (> 0; ``inf``: none).

    Forces (:meth:`add_force`) and the payload must act on a link that an active joint moves:
    on any other (the head, the other arm, a link before the first active joint) they would
    change nothing the simulated joints feel, so they are refused, naming the link and the
    active joints. PyBullet simulates those links alone, with the chain that holds them (the
    body :attr:`body`): the other links are fixed to the fixed base, with no contacts simulated,
    so the active joints move the same bit for bit without them, and each step costs less;
    :meth:`render` draws the whole robot from a copy of its own.
    """

    def __init__(
        self,
        arm: str = "right",
        active=("e1", "w0"),
        posture: dict | None = None,
        other_arm: dict | None = None,
        dt: float = 1e-3,
        payload: Payload | None = None,
        max_speed: float = 50.0,
        friction: JointFriction | None = None,
    ):
        if arm not in ("right", "left"):
            raise ValueError(f"arm must be 'right' or 'left', got {arm!r}")
        active = check_active_joints(active)
        dt = number(dt, "Baxter dt", minimum=0.0, exclusive=True)
        max_speed = _number_or_inf(max_speed, "Baxter max_speed", minimum=0.0, exclusive=True)
        if payload is not None and not isinstance(payload, Payload):
            raise TypeError(f"payload must be a Payload (mass, link, offset, inertia), got {payload!r} "
                            f"({type(payload).__name__})")
        if friction is not None and not isinstance(friction, JointFriction):
            raise TypeError(f"friction must be a JointFriction (viscous, coulomb, v_s), got {friction!r} "
                            f"({type(friction).__name__})")
        self.arm, self.active, self.dt, self.max_speed = arm, active, dt, max_speed
        self._n = len(active)
        self._where = f"for active joints {active}"   # what the argument checks' messages add
        self.payload = payload
        if friction is not None and len(friction.viscous) != len(active):
            raise ValueError(f"friction has {len(friction.viscous)} values per term, expected one per active joint "
                             f"{active}")
        self.friction = friction
        # (F_v, F_c) per joint as plain floats, for step's hot path
        self._friction_terms = list(zip(friction.viscous, friction.coulomb)) if friction is not None else None
        src = baxter_urdf_path()
        robot: Robot = parse_urdf(src)
        other = "left" if arm == "right" else "right"
        self.limits = {n: (robot.joints[f"{arm}_{n}"].lower, robot.joints[f"{arm}_{n}"].upper) for n in ARM_JOINTS}
        self._posture = _check_posture(posture or {}, DEFAULT_POSTURE, self.limits, "posture")
        other_limits = {n: (robot.joints[f"{other}_{n}"].lower, robot.joints[f"{other}_{n}"].upper) for n in ARM_JOINTS}
        other_posture = _check_posture(other_arm or {}, OTHER_ARM_POSTURE, other_limits, "other_arm")
        self.urdf_active = [f"{arm}_{n}" for n in active]
        # the joints between each link and the base; a link is moved when one of them is active
        self._chains = {link: robot.chain_joints(link) for link in robot.links}
        self._moved_links = {link for link, chain in self._chains.items() if set(chain) & set(self.urdf_active)}
        if payload is not None:
            if payload.link not in robot.links:
                raise ValueError(f"Payload.link {payload.link!r} is not a link of the URDF")
            self._check_moved(payload.link, "Payload.link", "a payload there would change nothing the "
                                                            "simulated joints feel")
            self._chains["payload"] = self._chains[payload.link]
            self._moved_links.add("payload")   # the link the payload becomes in the simulated URDF
        frozen: dict[str, float] = {}
        for name, j in robot.joints.items():
            if j.type == "fixed" or name in self.urdf_active:
                continue
            side, _, short = name.partition("_")
            if side == arm and short in ARM_JOINTS:
                frozen[name] = self._posture[short]
            elif side == other and short in ARM_JOINTS:
                frozen[name] = other_posture[short]
            else:  # head pan, gripper fingers: held at 0 (head forward, fingers closed)
                frozen[name] = 0.0
        self.frozen = frozen
        self.effort = np.array([robot.joints[n].effort for n in self.urdf_active])
        self._effort_list = self.effort.tolist()
        self.lower = np.array([self.limits[n][0] for n in active])
        self.upper = np.array([self.limits[n][1] for n in active])
        #: nominal model of the active joints (no payload), from the URDF alone
        self.model: RigidBodyModel = build_model(robot, self.urdf_active, frozen)
        self._fast_model = None

        self._client = p.connect(p.DIRECT)
        with tempfile.TemporaryDirectory(prefix="admit_course_") as tmp:
            path = Path(tmp) / "baxter_specialised.urdf"
            # no visual meshes in the simulated body: loading them takes seconds, and only
            # render() needs them (it loads a visual copy on first use, in its own client)
            # and only the links an active joint moves, with the chain that holds them: the rest of
            # Baxter (the other arm, the head, the torso's fittings) is fixed to the fixed base and
            # changes nothing the active joints feel, bit for bit, but costs PyBullet's step its
            # kinematics
            specialise_urdf(src, path, frozen, strip_visuals=True,
                            keep_links={link for link in self._moved_links if link in robot.links})
            if payload is not None:
                _add_payload_xml(path, payload)
            #: model of what is simulated (with the payload, if any)
            self.true_model: RigidBodyModel = (
                build_model(parse_urdf(path), self.urdf_active, {}) if payload is not None else self.model
            )
            with _quiet_stdout():
                self.body = p.loadURDF(
                    str(path), useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=self._client
                )
        cid = self._client
        p.setGravity(*self.model.gravity, physicsClientId=cid)
        p.setTimeStep(self.dt, physicsClientId=cid)
        p.setPhysicsEngineParameter(numSubSteps=0, physicsClientId=cid)
        self._link_index = {p.getBodyInfo(self.body, physicsClientId=cid)[0].decode(): -1}
        joint_index = {}
        for i in range(p.getNumJoints(self.body, physicsClientId=cid)):
            info = p.getJointInfo(self.body, i, physicsClientId=cid)
            joint_index[info[1].decode()] = i
            self._link_index[info[12].decode()] = i
        self.joint_indices = [joint_index[n] for n in self.urdf_active]
        for i in range(-1, p.getNumJoints(self.body, physicsClientId=cid)):
            p.changeDynamics(self.body, i, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0, physicsClientId=cid)
        # disable the default velocity motors: torque control only
        p.setJointMotorControlArray(
            self.body, self.joint_indices, p.VELOCITY_CONTROL, forces=[0.0] * len(active), physicsClientId=cid
        )
        self.forces: list[ExternalForce] = []
        self._pushes: dict[int, _Push] = {}   # per force (by id): what applying it needs, see _push
        self.clip_count = 0
        self._render_client = None
        self._render_body = None
        self._render_joints: list[int] = []
        self.reset()

    @property
    def fast_model(self):
        """The nominal model compiled to closed form (:func:`admit_course.robot.dynamics_symbolic.compile_dynamics`):
        same ``M``, ``C``, ``G``, ``terms`` to ~1e-15, about 10x faster; built on first use
        (about a second for two joints). For more than three active joints it is
        :attr:`model` itself."""
        if self._fast_model is None:
            from admit_course.robot.dynamics_symbolic import compile_dynamics

            self._fast_model = compile_dynamics(self.model) if self.n <= 3 else self.model
        return self._fast_model

    # ----------------------------------------------------------------- lifecycle
    def close(self) -> None:
        for attr in ("_client", "_render_client"):
            cid = getattr(self, attr, None)
            if cid is not None and p.isConnected(cid):
                p.disconnect(cid)
            setattr(self, attr, None)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass

    @property
    def n(self) -> int:
        return len(self.active)

    def reset(self, q=None, qd=None) -> None:
        """Set the active joints to ``q`` (default: the posture) and ``q̇`` (default 0); t = 0."""
        q = np.array([self._posture[n] for n in self.active]) if q is None else self._vec(q, "q")
        qd = np.zeros(self.n) if qd is None else self._vec(qd, "qd")
        for name, v, lo, hi in zip(self.active, q, self.lower, self.upper):
            if not lo <= v <= hi:
                raise ValueError(f"reset: q[{name!r}] = {v} is outside the joint limits [{lo}, {hi}]")
        for i, qi, qdi in zip(self.joint_indices, q, qd):
            p.resetJointState(self.body, i, float(qi), float(qdi), physicsClientId=self._client)
        self.t = 0.0
        self.steps = 0
        self.clip_count = 0
        self._q, self._qd = q.copy(), qd.copy()
        self._q.flags.writeable = self._qd.flags.writeable = False
        self._qd_list = self._qd.tolist()   # q̇ as plain floats, for step's friction

    def _vec(self, x, name: str) -> np.ndarray:
        """``x`` as a finite (n,) float vector, or :class:`~admit_course.checks.ArgumentError`
        (a ``ValueError``) naming it and the active joints."""
        return vector(x, self._n, name, where=self._where)

    # --------------------------------------------------------------------- state
    @property
    def q(self) -> np.ndarray:
        """Active joint angles (n,), rad (a read-only array, replaced at every step)."""
        return self._q

    @property
    def qd(self) -> np.ndarray:
        """Active joint velocities (n,), rad/s (read-only, replaced at every step)."""
        return self._qd

    @property
    def posture(self) -> dict[str, float]:
        """All seven joint angles of the working arm (rad); active ones from the state."""
        out = dict(self._posture)
        out.update({n: float(v) for n, v in zip(self.active, self._q)})
        return out

    # --------------------------------------------------------------- external force
    def _check_moved(self, link: str, what: str, effect: str) -> None:
        """Refuse ``link`` (``what``: the argument) when no active joint moves it."""
        if link in self._moved_links:
            return
        chain = self._chains.get(link, [])
        between = (f"the joints between it and the base are {chain}, all frozen" if chain
                   else "it is fixed to the base (no joint between them)")
        raise ValueError(f"{what} {link!r} is moved by no active joint: {between}, and the active joints are "
                         f"{self.urdf_active}; {effect}. Use a link the active joints move, e.g. "
                         f"'{self.arm}_gripper'")

    def add_force(self, force: ExternalForce) -> None:
        """Apply ``force`` from now on (in its window); its link must be one an active joint moves."""
        if not isinstance(force, ExternalForce):
            raise TypeError(f"force must be an ExternalForce, got {force!r} ({type(force).__name__})")
        if force.link not in self._chains:
            raise ValueError(f"unknown link {force.link!r} for ExternalForce")
        self._check_moved(force.link, "ExternalForce.link", "a force there gives no joint torque")
        self.forces.append(force)

    def clear_forces(self) -> None:
        self.forces = []
        self._pushes.clear()

    def _com_frame(self, link: str):
        """World pose of the link's COM (inertial) frame (double precision) and the point
        transform link frame -> COM frame. PyBullet's URDF-link-frame output of
        ``getLinkState`` is single precision, so everything goes through the COM frame."""
        idx = self._link_index[link]
        cid = self._client
        if idx < 0:
            pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=cid)
            lpos, lorn = p.getDynamicsInfo(self.body, -1, physicsClientId=cid)[3:5]
        else:
            st = p.getLinkState(self.body, idx, computeForwardKinematics=True, physicsClientId=cid)
            pos, orn, lpos, lorn = st[0], st[1], st[2], st[3]
        R = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        R_loc = np.array(p.getMatrixFromQuaternion(lorn)).reshape(3, 3)
        return np.asarray(pos), R, np.asarray(lpos), R_loc

    def _push(self, f: ExternalForce) -> "_Push":
        """The constant part of applying ``f``, computed once per force (its link's inertial
        frame does not move in the link): see :class:`_Push`."""
        push = self._pushes.get(id(f))
        if push is None or push.force is not f:
            _, _, lpos, R_loc = self._com_frame(f.link)
            point = np.asarray(f.point, float)
            from admit_course.robot._fast_rigid_body import PointForce

            exact = PointForce(self.true_model, f.link, point, f.force)
            push = _Push(f, self._link_index[f.link], R_loc.T @ (point - lpos), (R_loc.T @ point).tolist(), exact)
            self._pushes[id(f)] = push
        return push

    def _point_world(self, push: "_Push") -> list:
        """World position (a list) of the point of ``push`` now: the link's COM frame from
        PyBullet (one forward-kinematics call per step), then the constant point in it.

        The call's forward kinematics also places the force: ``applyExternalForce`` in
        ``WORLD_FRAME`` takes the point relative to the link's pose as PyBullet has stored it,
        which ``computeForwardKinematics=True`` brings to the current joint positions. The same
        point from the plant's exact model (within 2e-15 m of this one) without this call is
        applied against a stored pose that is not the current one: the capstone's run differs
        from 2 ms after the push's onset (``q`` by 9e-10 rad at once, 1e-3 rad by its end); with
        the call made and the model's point applied, ``q`` stays within 5e-15 rad."""
        cid = self._client
        if push.link < 0:
            pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=cid)
        else:
            pos, orn = p.getLinkState(self.body, push.link, computeForwardKinematics=True, physicsClientId=cid)[:2]
        R = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return (R @ push.point_com + np.asarray(pos)).tolist()

    def _pybullet_jacobian(self, link: str, point) -> np.ndarray:
        """PyBullet's own linear Jacobian (3, n) of a point on ``link`` (link frame); zeros for a
        link no active joint moves (fixed to the base: not in the simulated body)."""
        if link not in self._link_index and link in self._chains:
            return np.zeros((3, self.n))
        idx = self._link_index[link]
        if idx < 0:
            return np.zeros((3, self.n))
        _, _, _, R_loc = self._com_frame(link)
        # PyBullet's localPosition is measured from the URDF link origin but expressed in the
        # axes of the link's inertial (COM) frame: rotate the link-frame point by R_loc^T
        # (found and checked against finite differences in tests/test_baxter.py).
        local = R_loc.T @ np.asarray(point, float)
        zeros = [0.0] * self.n
        Jv, _ = p.calculateJacobian(self.body, idx, local.tolist(), self._q.tolist(), zeros, zeros, physicsClientId=self._client)
        return np.asarray(Jv)

    def external_torque(self, t: float | None = None) -> np.ndarray:
        """True external joint torque (n,), N m, of the forces active at ``t`` (default: now),
        in the sign convention of eq. (4): ``τ_ext = −Σ Jᵀ F``, with ``J`` the linear Jacobian
        of the force's point at the current ``q`` on the plant's exact model (:attr:`true_model`:
        the URDF simulated, with the payload), compiled
        (:class:`~admit_course.robot._fast_rigid_body.PointForce`; equal to PyBullet's
        ``calculateJacobian``, :meth:`_pybullet_jacobian`, to rounding)."""
        t = self.t if t is None else number(t, "external_torque t (s)")
        tau = np.zeros(self.n)
        for f in self.forces:
            if f.active(t):
                self._push(f).exact.torque_into(self._q, tau)
        return tau

    def _external_torque_into(self, t: float, out: np.ndarray) -> None:
        """The runner's hot path of :meth:`external_torque`: ``out`` (a zeroed (n,) row of the
        log) += the torque of the forces active at ``t`` (unchecked), at the current ``q``."""
        for f in self.forces:
            if f.t_start <= t < f.t_end:
                self._push(f).exact.torque_into(self._q, out)

    def friction_torque(self, qd=None) -> np.ndarray:
        """The plant's joint friction ``τ_f(q̇)`` (n,), N m, at ``qd`` (default: now); zeros without friction."""
        qd = self._qd if qd is None else self._vec(qd, "qd")
        return np.zeros(self.n) if self.friction is None else self.friction.torque(qd)

    def limit_contacts(self, q) -> np.ndarray:
        """Which joints of ``q`` ((n,) or (N, n)) are at a position limit, i.e. in contact with
        their stop: within :data:`LIMIT_CONTACT_TOL` of it, or beyond (bool, same shape)."""
        shape = np.shape(q)
        if len(shape) not in (1, 2) or shape[-1] != self._n:
            raise ValueError(f"limit_contacts: q must have shape ({self._n},) or (N, {self._n}) {self._where}, "
                             f"got {shape}")
        q = vector(q, self._n, "q", where=self._where) if len(shape) == 1 else \
            _numbers(q, shape, "limit_contacts: q", f"finite angles (rad) of shape (N, {self._n})")
        return (q <= self.lower + LIMIT_CONTACT_TOL) | (q >= self.upper - LIMIT_CONTACT_TOL)

    # ---------------------------------------------------------------------- step
    def clip(self, tau) -> np.ndarray:
        """Torque clipped to the effort limits (n,), N m."""
        return np.clip(tau, -self.effort, self.effort)

    def step(self, tau) -> np.ndarray:
        """Apply joint torque ``tau`` (n,), N m (clipped to the effort limits), plus any
        external force active now, for one step ``dt``. Returns the applied (clipped) torque."""
        # the hot path: a finite float (n,) ndarray, checked on the plain floats the clipping needs
        tl = tau.tolist() if type(tau) is np.ndarray and tau.ndim == 1 else None
        if tl is None or len(tl) != self._n or type(tl[0]) is not float or not math.isfinite(sum(tl)):
            tl = self._vec(tau, "tau").tolist()  # converts a sequence, or raises with the full message
        # clip to the effort limits (plain floats: this is the hot path)
        cl = [e if x > e else -e if x < -e else x for x, e in zip(tl, self._effort_list)]
        if cl != tl:
            self.clip_count += 1
        applied = np.array(cl)
        cid = self._client
        if self._friction_terms is not None:   # the joints receive the motor torque less the friction τ_f(q̇)
            vs = self.friction.v_s
            cl = [c - fv * v - fc * math.tanh(v / vs)
                  for c, (fv, fc), v in zip(cl, self._friction_terms, self._qd_list)]
        p.setJointMotorControlArray(self.body, self.joint_indices, p.TORQUE_CONTROL, forces=cl, physicsClientId=cid)
        t = self.t
        for f in self.forces:
            if f.t_start <= t < f.t_end:            # f.active(t)
                push = self._push(f)
                p.applyExternalForce(self.body, push.link, push.force_list, self._point_world(push), p.WORLD_FRAME,
                                     physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)
        self.steps += 1
        self.t = self.steps * self.dt
        joints = zip(*p.getJointStates(self.body, self.joint_indices, physicsClientId=cid))
        qs, qds = next(joints), next(joints)   # positions, velocities (tuples of floats)
        x = qs + qds
        state = np.array(x)
        state.setflags(write=False)
        n = self._n
        self._q, self._qd = state[:n], state[n:]   # read-only views of one array
        self._qd_list = qds
        if not (math.isfinite(sum(x)) and max(map(abs, qds)) <= self.max_speed):
            raise SimulationDiverged(
                f"simulation diverged at step {self.steps} (t = {self.t:.3f} s): q = {self._q}, qd = {self._qd} "
                f"(bound |qd| <= {self.max_speed} rad/s)"
            )
        return applied

    # -------------------------------------------------------------------- render
    def _load_render_copy(self) -> None:
        """A copy of the robot *with* its visual meshes, in a client of its own (never stepped),
        posed like the plant before each image."""
        cid = p.connect(p.DIRECT)
        with tempfile.TemporaryDirectory(prefix="admit_course_") as tmp:
            path = Path(tmp) / "baxter_visual.urdf"
            specialise_urdf(baxter_urdf_path(), path, self.frozen)
            with _quiet_stdout():
                body = p.loadURDF(str(path), useFixedBase=True, physicsClientId=cid)
        names = {p.getJointInfo(body, i, physicsClientId=cid)[1].decode(): i
                 for i in range(p.getNumJoints(body, physicsClientId=cid))}
        self._render_client, self._render_body = cid, body
        self._render_joints = [names[n] for n in self.urdf_active]

    def render(self, width: int = 640, height: int = 480, distance: float = 2.2, yaw: float = 60.0,
               pitch: float = -20.0, target=(0.4, -0.3, 0.3), q=None) -> np.ndarray:
        """RGB image (height, width, 3) uint8 of the robot in its current state (or with the
        active joints at ``q``, e.g. a logged sample; the simulation is not touched), from
        PyBullet's TinyRenderer (headless). The first call loads the visual meshes (a few seconds)."""
        width, height = integer(width, "render width (px)", minimum=1), integer(height, "render height (px)", minimum=1)
        distance, yaw, pitch = (number(x, f"render {nm}") for x, nm in ((distance, "distance"), (yaw, "yaw"), (pitch, "pitch")))
        target = _numbers(target, (3,), "render target", "3 finite numbers (m)").tolist()
        q = self._q if q is None else self._vec(q, "q")
        if self._render_client is None:
            self._load_render_copy()
        cid = self._render_client
        for i, qi in zip(self._render_joints, q):
            p.resetJointState(self._render_body, i, float(qi), physicsClientId=cid)
        view = p.computeViewMatrixFromYawPitchRoll(list(target), distance, yaw, pitch, 0.0, 2, physicsClientId=cid)
        proj = p.computeProjectionMatrixFOV(50.0, width / height, 0.05, 10.0, physicsClientId=cid)
        img = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=cid)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return rgba[:, :, :3].copy()
