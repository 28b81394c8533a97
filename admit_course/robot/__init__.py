"""The robot: the real Baxter model (URDF), its PyBullet plant and its nominal rigid-body dynamics (eq. 4).

``FastRigidBodyModel`` is the compiled form of the nominal dynamics (the same recursive
Newton–Euler algorithm as :mod:`admit_course.robot.dynamics`, tested equal to it); it is
imported on first use, so importing this package compiles nothing.
"""

__all__ = ["FastRigidBodyModel"]


def __getattr__(name):
    if name == "FastRigidBodyModel":
        from ._fast_rigid_body import FastRigidBodyModel

        return FastRigidBodyModel
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
