import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from admit_course.robot import urdf


def test_baxter_urdf_resolves_from_installed_package():
    path = urdf.baxter_urdf_path()
    assert path.is_file() and path.name == "baxter.urdf"
    robot = urdf.parse_urdf(path)
    assert robot.joints["right_e1"].effort == 50 and robot.joints["right_w0"].effort == 15
    lim = urdf.joint_limits("right", robot)
    assert lim["e1"] == pytest.approx((-0.05, 2.618))


def test_specialised_urdf_has_absolute_meshes_no_collisions(tmp_path):
    out = tmp_path / "b.urdf"
    robot = urdf.parse_urdf()
    frozen = {n: 0.0 for n, j in robot.joints.items() if j.type != "fixed" and n != "right_e1"}
    urdf.specialise_urdf(urdf.baxter_urdf_path(), out, frozen)
    text = out.read_text()
    assert "package://" not in text and "<collision" not in text
    spec = urdf.parse_urdf(out)
    assert [n for n, j in spec.joints.items() if j.type != "fixed"] == ["right_e1"]
    assert all(j.damping == 0.0 for j in spec.joints.values())
    # inertias copied unchanged
    for name, link in robot.links.items():
        assert spec.links[name].mass == link.mass


@pytest.mark.parametrize("rpy", [(0.1, 0.2, 0.3), (np.pi, -np.pi / 2, 0.0), (0.3, np.pi / 2, -1.0), (0, 0, 0)])
def test_rpy_from_matrix_round_trips_including_gimbal_lock(rpy):
    R = Rotation.from_euler("xyz", rpy).as_matrix()
    back = Rotation.from_euler("xyz", urdf.rpy_from_matrix(R)).as_matrix()
    assert np.abs(back - R).max() <= 1e-13


def test_missing_package_gives_clear_error(monkeypatch):
    monkeypatch.setattr(urdf.sysconfig, "get_paths", lambda: {"purelib": "/nonexistent", "platlib": "/nonexistent"})
    import importlib.metadata as md

    def missing(name):
        raise md.PackageNotFoundError(name)

    monkeypatch.setattr(md, "distribution", missing)
    with pytest.raises(RuntimeError, match="example-robot-data"):
        urdf.baxter_description_dir()


def test_axis_default_and_missing_mass(tmp_path):
    src = urdf.baxter_urdf_path().read_text()
    bad_axis = src.replace('<axis xyz="0 0 1"/>', "<axis/>", 1)
    (tmp_path / "a.urdf").write_text(bad_axis)
    robot = urdf.parse_urdf(tmp_path / "a.urdf")
    assert any(np.array_equal(j.axis, [1.0, 0.0, 0.0]) for j in robot.joints.values())
    no_mass = re.sub(r'<mass value="[^"]*"\s*/>', "", src, count=1)
    (tmp_path / "b.urdf").write_text(no_mass)
    with pytest.raises(ValueError, match="without a <mass"):
        urdf.parse_urdf(tmp_path / "b.urdf")


def test_chain_joints_are_the_movable_joints_to_the_root():
    robot = urdf.parse_urdf(urdf.baxter_urdf_path())
    assert robot.chain_joints("right_gripper") == [f"right_{j}" for j in reversed(urdf.ARM_JOINTS)]
    assert robot.chain_joints("right_upper_shoulder") == ["right_s0"]
    assert robot.chain_joints("head") == ["head_pan"]
    assert robot.chain_joints("base") == [] and robot.chain_joints("pedestal") == []
    with pytest.raises(KeyError):
        robot.chain_joints("no_link")


def test_origin_matrix_is_scipys_rotation_bit_for_bit_and_its_memory_cannot_be_altered():
    """The origin transform is SciPy's ``Rotation.from_euler("xyz", rpy)`` with the translation
    beside it, bit for bit, however often an origin repeats; a caller changing the matrix it got
    changes nothing the next caller gets."""
    from scipy.spatial.transform import Rotation

    from admit_course.robot.urdf import origin_matrix

    rng = np.random.default_rng(3)
    for _ in range(200):
        xyz, rpy = rng.normal(size=3), rng.uniform(-np.pi, np.pi, 3)
        want = np.eye(4)
        want[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
        want[:3, 3] = xyz
        for _ in range(2):
            T = origin_matrix(xyz, rpy)
            assert np.array_equal(T, want) and T.flags.writeable
            T[:] = 7.0                                  # the caller's own copy
    with pytest.raises(ValueError, match="three angles"):
        origin_matrix([0, 0, 0], [0.1, 0.2])
