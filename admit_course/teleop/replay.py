"""An interactive 3-D replay of a run in the browser: one self-contained HTML page (meshcat), offline.

:func:`write_replay_html` draws the arm of a logged run as one cylinder per moving body (from the
joint it turns to the next joint, the last one to the gripper), animated at the logged joint angles,
with the gripper's desired and actual paths as lines, and writes a page that embeds meshcat's
viewer (three.js, from the installed ``meshcat`` package) and the scene's commands: it needs no
server and no network. Orbit, zoom and the animation's play/scrub controls are meshcat's own.

The scene is built with meshcat's command objects (:mod:`meshcat.commands`, :mod:`meshcat.animation`)
and packed as msgpack, exactly as meshcat's server does for its static export, so no meshcat server
process is started.
"""
from __future__ import annotations

import base64
from pathlib import Path

import numpy as np

from admit_course import atomic

__all__ = ["replay_commands", "write_replay_html"]


def _segment(p: np.ndarray, radius: float):
    """A meshcat cylinder from the body origin to ``p`` (body frame) and its transform (meshcat's
    cylinder lies along its ``y`` axis, centred)."""
    import meshcat.geometry as g

    length = float(np.linalg.norm(p))
    y = p / length if length > 0 else np.array([0.0, 1.0, 0.0])
    x = np.cross(y, [0.0, 0.0, 1.0])
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-9 else np.array([1.0, 0.0, 0.0])
    z = np.cross(x, y)
    T = np.eye(4)
    T[:3, :3] = np.c_[x, y, z]
    T[:3, 3] = 0.5 * p
    return g.Cylinder(max(length, 1e-3), radius), T


def replay_commands(model, t, q, q_d, gripper: str, fps: float = 15.0) -> list:
    """meshcat commands (objects with ``lower()``) of the replay: the arm's bodies, the gripper's
    paths and the animation of the bodies' world transforms at ``fps`` frames per second."""
    import meshcat.geometry as g
    from meshcat.animation import Animation
    from meshcat.commands import SetAnimation, SetObject, SetTransform
    from meshcat.path import Path as MPath

    t, q, q_d = np.asarray(t, float), np.asarray(q, float), np.asarray(q_d, float)
    root = MPath(("meshcat", "run"))
    b_grip, T_grip = model.link_body[gripper]
    cmds = []
    colours = [0xB22222, 0xCD5C5C, 0xB22222, 0xCD5C5C, 0x696969, 0x808080, 0x696969]
    for k in range(model.n):
        tip = model.fixed[k + 1][:3, 3] if k + 1 < model.n else T_grip[:3, 3]
        geom, T = _segment(np.asarray(tip, float), 0.05 if k < 4 else 0.035)
        body = root.append(f"body{k}")
        cmds.append(SetObject(geom, g.MeshLambertMaterial(color=colours[k % len(colours)]), body.append("link")))
        cmds.append(SetTransform(T, body.append("link")))
        cmds.append(SetObject(g.Sphere(0.06 if k < 4 else 0.045), g.MeshLambertMaterial(color=0x333333),
                              body.append("joint")))
    every = max(1, len(t) // 800)
    for name, series, colour in (("desired", q_d, 0x1F77B4), ("actual", q, 0xD62728)):
        pts = np.array([model.link_pose(x, gripper)[:3, 3] for x in series[::every]]).T
        cmds.append(SetObject(g.Line(g.PointsGeometry(pts.astype(np.float32)), g.LineBasicMaterial(color=colour)),
                              path=root.append(f"gripper_path_{name}")))

    class _Root:
        path = root

    anim = Animation(default_framerate=fps)
    n_frames = int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    idx = np.clip(np.searchsorted(t, t[0] + np.arange(n_frames) / fps), 0, len(t) - 1)
    for f, i in enumerate(idx):
        frames = model.frames(q[i])
        with anim.at_frame(_Root, f) as frame:
            for k in range(model.n):
                frame[f"body{k}"].set_transform(frames[k])
    cmds.append(SetAnimation(anim, play=True, repetitions=1000))
    return cmds


def write_replay_html(path, model, res, gripper: str, fps: float = 15.0) -> dict:
    """Write the replay of the run ``res`` (its ``q`` and ``q_d``) to ``path`` (``.html``), self-contained.

    Returns ``path``, ``bytes``, ``frames`` and ``commands`` (the number of embedded scene commands)."""
    import meshcat
    import umsgpack

    path = Path(path)
    if path.suffix.lower() != ".html":
        raise ValueError(f"path {str(path)!r} must end in .html")
    if not path.parent.is_dir():
        raise ValueError(f"path {str(path)!r}: the folder {str(path.parent)!r} does not exist")
    cmds = replay_commands(model, res.t, res["q"], res["q_d"], gripper, fps)
    js = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text()
    calls = "".join(
        'fetch("data:application/octet-binary;base64,{}").then(r => r.arrayBuffer())'
        '.then(b => viewer.handle_command_bytearray(new Uint8Array(b)));\n'.format(
            base64.b64encode(umsgpack.packb(c.lower())).decode("ascii")) for c in cmds)
    html = ("<!DOCTYPE html>\n<html><head><meta charset=utf-8><title>admit-course: capstone replay</title>"
            "<style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}</style>"
            "</head><body><div id=\"meshcat-pane\"></div>\n<script>\n" + js + "\n</script>\n<script>\n"
            "var viewer = new MeshCat.Viewer(document.getElementById(\"meshcat-pane\"));\n" + calls +
            "</script></body></html>\n")
    atomic.write_text(path, html)
    frames = sum(1 for c in cmds if type(c).__name__ == "SetAnimation")
    return {"path": str(path), "bytes": path.stat().st_size, "commands": len(cmds),
            "frames": int(np.floor((res.t[-1] - res.t[0]) * fps + 1e-9)) + 1 if frames else 0}
