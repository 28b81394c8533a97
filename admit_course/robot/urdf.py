"""Locate, parse and specialise the real Baxter URDF shipped by ``example-robot-data``.

The Baxter description (Rethink Robotics' ``baxter_description``, BSD licence) is not
vendored: it is resolved from the installed ``example-robot-data`` wheel, under
``cmeel.prefix/share/example-robot-data/robots/baxter_description``.

Two things are done to it here, both plain data transformations:

* :func:`parse_urdf` reads links (mass, centre of mass, inertia) and joints (type, origin,
  axis, limits, damping) into dataclasses; :mod:`admit_course.robot.dynamics` builds the nominal
  model from them, independently of PyBullet.
* :func:`specialise_urdf` writes a copy in which every joint that is not *active* becomes a
  ``fixed`` joint whose origin already contains its posture angle, ``package://`` mesh paths
  become absolute paths, and (optionally) collision geometry is removed. Fixing a joint this
  way keeps every link's inertia exactly; it only removes the degree of freedom, so PyBullet
  integrates exactly the dynamics of the active joints with no motors holding locked joints.
"""
from __future__ import annotations


import functools
import sysconfig
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = [
    "ARM_JOINTS", "check_active_joints", "Link", "Joint", "Robot", "baxter_description_dir", "baxter_urdf_path",
    "parse_urdf", "specialise_urdf", "origin_matrix", "joint_limits",
]

#: Baxter's seven arm joints, shoulder to wrist, in the order of the paper's Section IV.
ARM_JOINTS = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")

_ERD_REL = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots" / "baxter_description"


def check_active_joints(active) -> tuple[str, ...]:
    """``active`` as a tuple of Baxter joint names (:data:`ARM_JOINTS`), at least one, distinct
    and listed base to tip (the order of the robot's joints, which its vectors follow), or a
    ``ValueError`` saying which rule is broken."""
    if isinstance(active, str):
        raise ValueError(f"active must be a sequence of Baxter joint names, got the string {active!r}")
    active = tuple(active)
    if not active:
        raise ValueError("active must name at least one Baxter joint")
    bad = [a for a in active if a not in ARM_JOINTS]
    if bad:
        raise ValueError(f"unknown Baxter joint {bad[0]!r} in active (unknown joint names: {bad}); "
                         f"expected names from {ARM_JOINTS}")
    if len(set(active)) != len(active):
        raise ValueError(f"repeated joint names in active: {active}")
    if list(active) != sorted(active, key=ARM_JOINTS.index):
        raise ValueError(f"active joints must be listed base to tip ({', '.join(ARM_JOINTS)}), as the robot's "
                         f"active joints are: got {active}")
    return active


def baxter_description_dir() -> Path:
    """Directory of the installed ``baxter_description`` (from ``example-robot-data``).

    Raises
    ------
    RuntimeError
        If ``example-robot-data`` is not installed in this environment.
    """
    candidates = []
    for key in ("purelib", "platlib"):
        candidates.append(Path(sysconfig.get_paths()[key]) / _ERD_REL)
    try:  # an editable or user install may live elsewhere: ask the import system
        import importlib.metadata as md

        dist = md.distribution("example-robot-data")
        candidates.append(Path(dist.locate_file("")) / _ERD_REL)
    except Exception:  # noqa: BLE001 - any failure means "not found here"
        pass
    for c in candidates:
        if (c / "urdf" / "baxter.urdf").is_file():
            return c
    raise RuntimeError(
        "example-robot-data is not installed (baxter_description not found under "
        f"{candidates[0]}); install it with `pip install -r environment.txt`"
    )


def baxter_urdf_path() -> Path:
    """Path of the installed, unmodified ``baxter.urdf``."""
    return baxter_description_dir() / "urdf" / "baxter.urdf"


@dataclass(frozen=True)
class Link:
    """A URDF link's inertial data, in the link frame."""

    name: str
    mass: float  #: kg
    com: np.ndarray  #: (3,) m, centre of mass in the link frame
    inertia: np.ndarray  #: (3, 3) kg m^2, about the COM, expressed in the link frame


@dataclass(frozen=True)
class Joint:
    """A URDF joint: ``T_parent_child(q) = origin @ Rot(axis, q)`` (revolute)."""

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray  #: (4, 4) homogeneous transform parent -> joint frame
    axis: np.ndarray  #: (3,) unit axis in the joint frame
    lower: float = -np.inf  #: rad
    upper: float = np.inf  #: rad
    effort: float = np.inf  #: N m
    velocity: float = np.inf  #: rad/s
    damping: float = 0.0  #: N m s/rad (URDF <dynamics damping>)


@dataclass(frozen=True)
class Robot:
    """Parsed URDF: links and joints by name, plus the child->joint map of the tree."""

    links: dict[str, Link]
    joints: dict[str, Joint]
    parent_joint: dict[str, str] = field(default_factory=dict)  #: child link -> joint name

    def children(self, link: str) -> list[Joint]:
        return [j for j in self.joints.values() if j.parent == link]

    def subtree_links(self, link: str) -> list[str]:
        """``link`` and every link below it."""
        out, stack = [], [link]
        while stack:
            l = stack.pop()
            out.append(l)
            stack.extend(j.child for j in self.children(l))
        return out

    def chain_joints(self, link: str) -> list[str]:
        """The movable (non-fixed) joints between ``link`` and the root, ``link``'s side first:
        the joints that move it. A ``KeyError`` for a link the URDF does not have."""
        if link not in self.links:
            raise KeyError(link)
        out, seen = [], set()
        while link in self.parent_joint and link not in seen:
            seen.add(link)
            j = self.joints[self.parent_joint[link]]
            if j.type != "fixed":
                out.append(j.name)
            link = j.parent
        return out


def _floats(text: str | None, n: int, default: float = 0.0) -> np.ndarray:
    if text is None:
        return np.full(n, default)
    vals = np.array([float(v) for v in text.split()])
    if vals.shape != (n,):
        raise ValueError(f"expected {n} numbers in URDF attribute, found {text!r}")
    return vals


@functools.lru_cache(maxsize=4096)
def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (read-only), remembered per angle triple: a URDF repeats the
    same few hundred origins in every parse, and SciPy's rotation costs about 0.1 ms a call, most
    of the time a plant's construction spends reading its URDFs."""
    R = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()
    R.setflags(write=False)
    return R


def origin_matrix(xyz, rpy) -> np.ndarray:
    """URDF origin ``(xyz, rpy)`` as a 4x4 transform; rpy is ``Rz(y) Ry(p) Rx(r)``."""
    angles = tuple(float(a) for a in np.ravel(rpy))
    if len(angles) != 3:
        raise ValueError(f"origin rpy must be three angles (rad), got {rpy!r}")
    T = np.eye(4)
    T[:3, :3] = _rpy_matrix(*angles)
    T[:3, 3] = xyz
    return T


def _origin(el) -> np.ndarray:
    o = el.find("origin") if el is not None else None
    if o is None:
        return np.eye(4)
    return origin_matrix(_floats(o.get("xyz"), 3), _floats(o.get("rpy"), 3))


def parse_urdf(path: str | Path | None = None) -> Robot:
    """Parse a URDF (default: the installed Baxter) into :class:`Robot`."""
    path = Path(path) if path is not None else baxter_urdf_path()
    root = ET.parse(path).getroot()
    links: dict[str, Link] = {}
    for el in root.findall("link"):
        inert = el.find("inertial")
        if inert is None:
            links[el.get("name")] = Link(el.get("name"), 0.0, np.zeros(3), np.zeros((3, 3)))
            continue
        T = _origin(inert)
        mass = inert.find("mass")
        if mass is None or mass.get("value") is None:
            raise ValueError(f"URDF link {el.get('name')!r} has an <inertial> without a <mass value=...>")
        m = float(mass.get("value"))
        i = inert.find("inertia")
        ixx, ixy, ixz, iyy, iyz, izz = (float(i.get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
        I_local = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        R = T[:3, :3]
        links[el.get("name")] = Link(el.get("name"), m, T[:3, 3].copy(), R @ I_local @ R.T)
    joints: dict[str, Joint] = {}
    for el in root.findall("joint"):
        lim = el.find("limit")
        dyn = el.find("dynamics")
        ax = el.find("axis")
        # URDF default axis: (1, 0, 0), also for an <axis/> without xyz
        axis = _floats(ax.get("xyz"), 3) if ax is not None and ax.get("xyz") else np.array([1.0, 0.0, 0.0])
        if not np.all(np.isfinite(axis)) or np.linalg.norm(axis) == 0:
            raise ValueError(f"URDF joint {el.get('name')!r} has a zero or non-finite axis {axis}")
        joints[el.get("name")] = Joint(
            name=el.get("name"),
            type=el.get("type"),
            parent=el.find("parent").get("link"),
            child=el.find("child").get("link"),
            origin=_origin(el),
            axis=axis / np.linalg.norm(axis),
            lower=float(lim.get("lower", -np.inf)) if lim is not None else -np.inf,
            upper=float(lim.get("upper", np.inf)) if lim is not None else np.inf,
            effort=float(lim.get("effort", np.inf)) if lim is not None else np.inf,
            velocity=float(lim.get("velocity", np.inf)) if lim is not None else np.inf,
            damping=float(dyn.get("damping", 0.0)) if dyn is not None else 0.0,
        )
    parent_joint = {j.child: j.name for j in joints.values()}
    return Robot(links, joints, parent_joint)


def joint_limits(arm: str = "right", robot: Robot | None = None) -> dict[str, tuple[float, float]]:
    """``{"s0": (lower, upper), ...}`` in rad for one arm, read from the URDF."""
    if arm not in ("right", "left"):
        raise ValueError(f"arm must be 'right' or 'left', got {arm!r}")
    robot = robot or parse_urdf()
    return {n: (robot.joints[f"{arm}_{n}"].lower, robot.joints[f"{arm}_{n}"].upper) for n in ARM_JOINTS}


def _rot_about(axis: np.ndarray, angle: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(axis * angle).as_matrix()
    return T


def fixed_origin(joint: Joint, angle: float) -> np.ndarray:
    """Origin of ``joint`` frozen at ``angle``: ``origin @ Rot(axis, angle)`` (revolute)
    or ``origin @ Trans(axis * angle)`` (prismatic)."""
    if joint.type in ("revolute", "continuous"):
        return joint.origin @ _rot_about(joint.axis, angle)
    if joint.type == "prismatic":
        T = np.eye(4)
        T[:3, 3] = joint.axis * angle
        return joint.origin @ T
    return joint.origin


def rpy_from_matrix(R: np.ndarray) -> np.ndarray:
    """URDF ``rpy`` (fixed axes x, y, z: ``R = Rz(yaw) Ry(pitch) Rx(roll)``) of rotation ``R``.

    ``pitch = atan2(−R20, hypot(R00, R10))`` keeps full precision near ±π/2, where the
    decomposition is not unique (gimbal lock); roll then comes from the residual rotation, so
    the three angles reproduce ``R`` whatever yaw was picked. The result is checked: it must reproduce ``R`` to 1e-13.
    """
    R = np.asarray(R, float)
    c = np.hypot(R[0, 0], R[1, 0])
    pitch = np.arctan2(-R[2, 0], c)
    yaw = np.arctan2(R[1, 0], R[0, 0]) if c > 1e-12 else 0.0
    # roll from the residual Rx(roll) = Ry(pitch)^T Rz(yaw)^T R: exact for the chosen yaw, pitch
    X = Rotation.from_euler("xyz", [0.0, pitch, yaw]).as_matrix().T @ R
    roll = np.arctan2(X[2, 1], X[1, 1])
    rpy = np.array([roll, pitch, yaw])
    back = Rotation.from_euler("xyz", rpy).as_matrix()
    err = np.max(np.abs(back - R))
    if err > 1e-13:
        raise ValueError(f"rpy {rpy} does not reproduce the rotation (error {err:.2e})")
    return rpy


def specialise_urdf(
    src: Path,
    dst: Path,
    fixed_angles: dict[str, float],
    *,
    strip_collisions: bool = True,
    strip_visuals: bool = False,
    zero_damping: bool = True,
    keep_links=None,
) -> None:
    """Write ``dst``: ``src`` with the joints in ``fixed_angles`` frozen at those values.

    Every joint named in ``fixed_angles`` (URDF joint names) becomes ``type="fixed"`` with
    its angle folded into its origin (see :func:`fixed_origin`); ``package://`` mesh URIs
    become absolute paths of the installed package; with ``strip_collisions`` the
    ``<collision>`` elements are dropped (no contacts are simulated, and mesh collision
    shapes dominate PyBullet's step time); with ``strip_visuals`` the ``<visual>`` elements too
    (loading the visual meshes takes seconds; only rendering needs them); with ``zero_damping``
    the ``<dynamics>`` damping of every joint is set to 0 (the plant then obeys eq. (4) exactly,
    with no friction term).
    With ``keep_links`` (link names), only those links and the links between them and the root
    are written, with the joints that hold them: for a fixed base without contacts, a link fixed
    to the base with no link of ``keep_links`` below it moves never and loads nothing the kept
    links feel, while PyBullet's step still computes its kinematics (the rest of Baxter, 34 of
    its 56 joints for one arm's elbow and wrist, costs about 40 % of the step).
    Inertial data are copied unchanged.
    """
    tree = ET.parse(src)
    root = tree.getroot()
    robot = parse_urdf(src)
    share = baxter_description_dir().parent.parent.parent  # .../share
    for mesh in root.iter("mesh"):
        fn = mesh.get("filename", "")
        if fn.startswith("package://"):
            mesh.set("filename", str(share / fn[len("package://"):]))
    for tag, strip in (("collision", strip_collisions), ("visual", strip_visuals)):
        if strip:
            for link in root.findall("link"):
                for c in link.findall(tag):
                    link.remove(c)
    for el in root.findall("joint"):
        name = el.get("name")
        if zero_damping and el.find("dynamics") is not None:
            el.find("dynamics").set("damping", "0.0")
            el.find("dynamics").set("friction", "0.0")
        if name not in fixed_angles:
            continue
        T = fixed_origin(robot.joints[name], float(fixed_angles[name]))
        el.set("type", "fixed")
        for tag in ("mimic", "limit", "axis"):
            for sub in el.findall(tag):
                el.remove(sub)
        o = el.find("origin")
        if o is None:
            o = ET.SubElement(el, "origin")
        rpy = rpy_from_matrix(T[:3, :3])
        o.set("xyz", " ".join(repr(float(v)) for v in T[:3, 3]))
        o.set("rpy", " ".join(repr(float(v)) for v in rpy))
    if keep_links is not None:
        _keep_only(root, robot, set(keep_links))
    # transmission / gazebo blocks reference joints by name only; they are ignored by PyBullet
    tree.write(dst)


def _keep_only(root, robot: Robot, keep: set[str]) -> None:
    """Remove from the URDF tree ``root`` every link that is neither in ``keep`` nor between one
    of them and the root link, and the joints whose child it is."""
    unknown = keep - set(robot.links)
    if unknown:
        raise ValueError(f"keep_links: {sorted(unknown)} are not links of the URDF")
    kept = set()
    for link in keep:
        while link not in kept:
            kept.add(link)
            if link not in robot.parent_joint:      # the root link
                break
            link = robot.joints[robot.parent_joint[link]].parent
    for el in root.findall("link"):
        if el.get("name") not in kept:
            root.remove(el)
    for el in root.findall("joint"):
        if el.find("child").get("link") not in kept:
            root.remove(el)
