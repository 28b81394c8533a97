"""The catalogue model: the URDF as a robot's published model, not the robot in front of you.

A manufacturer's URDF lists every link's mass, centre of mass and inertia, but the robot on
the bench differs from it: cables, covers, motors and gearboxes of another batch, a centre of
mass measured once. A model-based observer built from the URDF therefore never has the
simulator's exact numbers. :func:`perturb_robot` makes that model: a copy of the parsed URDF
(:class:`~admit_course.robot.urdf.Robot`) with each link's inertial data perturbed, seeded,
by a stated amount; :func:`catalogue_model` builds the nominal
:class:`~admit_course.robot.dynamics.RigidBodyModel` from it
(:func:`~admit_course.robot.dynamics.build_model`), and :func:`catalogue_model_for` does so for
the active joints and frozen posture of a :class:`~admit_course.robot.baxter.Baxter` plant, so
an observer can be given this model instead of the plant's own ``plant.model``.

The perturbation of one link (mass ``m``, centre ``c``, inertia ``I`` about ``c``)::

    m' = (1 + ε_m) m,                        ε_m ~ U(−mass, mass)
    c' = c + δ,                              δ_i ~ U(−com, com) m, each axis
    I  = R diag(I_1, I_2, I_3) Rᵀ            principal axes R, principal moments I_i
    L_i = (I_1 + I_2 + I_3)/2 − I_i          second moments ∫ x_i² dm ≥ 0 (principal frame)
    L_i' = (m'/m) (1 + ε_i) L_i,             ε_i ~ U(−inertia, inertia)  (i by ascending I_i)
    I' = R diag(L_2'+L_3', L_1'+L_3', L_1'+L_2') Rᵀ

The inertia scales with the mass (a body of the same shape, ``m'/m`` heavier) and its shape
changes by at most ``inertia`` in each second moment. Because every ``L_i' ≥ 0`` the new
inertia is a physically valid one: symmetric, positive semi-definite (definite where the
URDF's is) and its principal moments satisfy the triangle inequality
``I_i' ≤ I_j' + I_k'`` (their difference is ``2 L_i' ≥ 0``). Links without mass (the URDF's
``base``) are left as they are. With ``mass = com = inertia = 0`` the copy is the URDF exactly
(every number equal, not merely close).

Examples
--------
>>> from admit_course.robot.urdf import parse_urdf
>>> robot = parse_urdf()
>>> cat = perturb_robot(robot, seed=1)
>>> bool(abs(cat.links["right_upper_elbow"].mass / robot.links["right_upper_elbow"].mass - 1) <= 0.10)
True
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from admit_course.robot.dynamics import GRAVITY, RigidBodyModel, build_model
from admit_course.robot.urdf import Link, Robot, parse_urdf

__all__ = ["Perturbation", "perturb_link", "perturb_robot", "catalogue_model", "catalogue_model_for",
           "model_mismatch"]


@dataclass(frozen=True)
class Perturbation:
    """How far the catalogue's inertial data may lie from the robot's (uniform, seeded).

    Attributes
    ----------
    mass : float
        Relative bound of each link's mass error: ``m' / m − 1 ∈ [−mass, mass]`` (0.10 = ±10 %).
    com : float
        Bound of each coordinate of the centre-of-mass shift, m (0.01 = ±1 cm per axis).
    inertia : float
        Relative bound of each principal second moment's change beyond the mass scaling.
    seed : int
        Seed of :func:`numpy.random.default_rng`; the same seed gives the same catalogue.
    """

    mass: float = 0.10
    com: float = 0.01
    inertia: float = 0.10
    seed: int = 0

    def __post_init__(self):
        for name in ("mass", "com", "inertia"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v):
                raise ValueError(f"Perturbation.{name} must be a finite number, got {v!r}")
            if v < 0:
                raise ValueError(f"Perturbation.{name} must be >= 0, got {v}")
        if self.mass >= 1:
            raise ValueError(f"Perturbation.mass must be < 1 (a mass error of -100 % leaves no body), got {self.mass}")
        if self.inertia >= 1:
            raise ValueError(f"Perturbation.inertia must be < 1 (a second moment must stay >= 0), got {self.inertia}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"Perturbation.seed must be an integer >= 0, got {self.seed!r}")

    @classmethod
    def from_config(cls, section: dict) -> "Perturbation":
        """From a ``[catalogue]`` configuration section (keys ``mass``, ``com``, ``inertia``, ``seed``;
        missing ones take the defaults, unknown ones are an error)."""
        unknown = set(section) - {"mass", "com", "inertia", "seed"}
        if unknown:
            raise ValueError(f"unknown key(s) {sorted(unknown)} in the catalogue section; "
                             "expected mass, com, inertia, seed")
        return cls(**section)


def perturb_link(link: Link, eps_mass: float, shift, eps_moments) -> Link:
    """``link`` with mass ``(1 + eps_mass) m``, centre ``c + shift`` and the second moments of its
    inertia scaled by ``(1 + eps_mass)(1 + eps_moments[i])`` in its principal frame (module
    docstring). A link without mass is returned unchanged."""
    if link.mass == 0:
        return link
    shift = np.asarray(shift, float)
    eps_moments = np.asarray(eps_moments, float)
    scale = 1.0 + float(eps_mass)
    if not scale > 0:
        raise ValueError(f"link {link.name!r}: mass factor 1 + {eps_mass} must be > 0")
    if np.any(1.0 + eps_moments < 0):
        raise ValueError(f"link {link.name!r}: second-moment factors 1 + {eps_moments} must be >= 0")
    I = link.inertia
    moments, R = np.linalg.eigh(I)                      # I = R diag(I_i) Rᵀ
    second = np.clip(0.5 * moments.sum() - moments, 0.0, None)   # L_i = ∫ x_i² dm, >= 0 for a valid inertia
    dL = eps_moments * second                           # the shape change of each second moment
    dI = np.array([dL[1] + dL[2], dL[0] + dL[2], dL[0] + dL[1]])
    change = R @ np.diag(dI) @ R.T
    inertia = scale * (I + 0.5 * (change + change.T))   # I' = (m'/m) R diag(L_j + L_k + dL_j + dL_k) Rᵀ
    return replace(link, mass=scale * link.mass, com=link.com + shift, inertia=inertia)


def perturb_robot(robot: Robot, perturbation: Perturbation | None = None, **kwargs) -> Robot:
    """A copy of ``robot`` whose links' masses, centres and inertias are perturbed (module docstring).

    Parameters
    ----------
    robot : Robot
        The parsed URDF (:func:`admit_course.robot.urdf.parse_urdf`); not modified.
    perturbation : Perturbation, optional
        The bounds and seed; default ``Perturbation(**kwargs)`` (±10 % masses, ±1 cm centres,
        ±10 % second moments, seed 0).

    Returns
    -------
    Robot
        Same joints and tree; every link with mass drawn anew, in the order of the sorted link
        names (so the draw does not depend on the URDF's element order).
    """
    if perturbation is None:
        perturbation = Perturbation(**kwargs)
    elif kwargs:
        raise TypeError("give either a Perturbation or its fields as keywords, not both")
    p = perturbation
    rng = np.random.default_rng(p.seed)
    links = dict(robot.links)
    for name in sorted(robot.links):
        u = rng.uniform(-1.0, 1.0, size=7)       # drawn for every link, so a link's draw never depends on another's mass
        links[name] = perturb_link(robot.links[name], p.mass * u[0], p.com * u[1:4], p.inertia * u[4:7])
    return Robot(links, dict(robot.joints), dict(robot.parent_joint))


def catalogue_model(robot: Robot, active, frozen: dict, perturbation: Perturbation | None = None,
                    gravity=GRAVITY, **kwargs) -> RigidBodyModel:
    """The nominal :class:`RigidBodyModel` of ``active`` (URDF joint names) built from the catalogue
    ``perturb_robot(robot, perturbation, **kwargs)`` with the other joints at ``frozen``
    (:func:`admit_course.robot.dynamics.build_model`)."""
    return build_model(perturb_robot(robot, perturbation, **kwargs), list(active), frozen, gravity)


def catalogue_model_for(plant, perturbation: Perturbation | None = None, **kwargs) -> RigidBodyModel:
    """The catalogue model of a :class:`~admit_course.robot.baxter.Baxter` plant's active joints, in
    its frozen posture: what an observer is given in place of ``plant.model``. It reads only the
    plant's joint names and posture (``urdf_active``, ``frozen``), never its inertial data or payload."""
    return catalogue_model(parse_urdf(), plant.urdf_active, plant.frozen, perturbation, plant.model.gravity, **kwargs)


def model_mismatch(model: RigidBodyModel, reference: RigidBodyModel, qs) -> dict:
    """How far ``model`` lies from ``reference`` over the postures ``qs`` (k, n): the largest relative
    error of the gravity torque ``‖G − G_ref‖ / ‖G_ref‖`` and of the mass matrix
    ``‖M − M_ref‖_F / ‖M_ref‖_F``, and the largest relative body-mass error."""
    qs = np.atleast_2d(np.asarray(qs, float))
    g = max(np.linalg.norm(model.G(q) - reference.G(q)) / np.linalg.norm(reference.G(q)) for q in qs)
    m = max(np.linalg.norm(model.M(q) - reference.M(q)) / np.linalg.norm(reference.M(q)) for q in qs)
    return {"gravity_rel_max": float(g), "mass_matrix_rel_max": float(m),
            "body_mass_rel_max": float(np.max(np.abs(model.mass / reference.mass - 1.0)))}
