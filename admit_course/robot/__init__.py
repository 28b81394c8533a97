"""The robot: the real Baxter model (URDF), its PyBullet plant and its nominal rigid-body dynamics (eq. 4)."""
