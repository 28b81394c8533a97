"""A chapter's interactive 3-D replay: written by the notebook, rebuilt by the book from the stored run.

A notebook shows a run's replay (:func:`admit_course.teleop.replay.write_replay_html`: one
self-contained meshcat page, offline) with :func:`show_replay`. It samples the run's joint angles
``q`` and the operator's ``q_d`` at ``rate`` Hz, writes the page from those samples into the
package's animation folder (:func:`admit_course.notebook.animation_path`), and displays a link to
it whose stored output carries the samples in its metadata (under :data:`REPLAY_KEY`).

The book is built from the notebooks as stored, without executing them: :func:`write_replays`
reads those samples back from a chapter's stored outputs and writes the same page (same function,
same samples, same model of the arm) at ``notebooks/replays/<name>`` of the site, where the link
points. So the book's replay is always the run its chapter shows, and the build costs no
simulation. A notebook stripped of its outputs (the student release) has no replay, and no link.

>>> import numpy as np
>>> from admit_course.loop.simulate import SimResult
>>> t = np.arange(0.0, 1.0, 1e-3)
>>> res = SimResult(t, {"q": np.zeros((t.size, 7)), "q_d": np.zeros((t.size, 7))})
>>> data = replay_samples(res, name="demo.html", arm="right", active=["s0", "s1", "e0", "e1", "w0", "w1", "w2"],
...                       gripper="right_gripper")
>>> run = sampled_run(data)
>>> run.t.size, run["q"].shape[1]
(100, 7)
"""
from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np

__all__ = ["REPLAY_KEY", "REPLAY_FOLDER", "ReplayLink", "replay_samples", "sampled_run", "show_replay",
           "replays_in", "write_replays"]

#: key of a replay's samples in a stored output's metadata
REPLAY_KEY = "admit_course_replay"
#: folder of the replay pages, beside the chapters (in the site and in a chapter's link)
REPLAY_FOLDER = "replays"
_FIELDS = ("name", "arm", "active", "gripper", "fps", "rate", "t", "q", "q_d")


def _check_name(name) -> str:
    if not isinstance(name, str) or not name.endswith(".html") or Path(name).name != name or name == ".html":
        raise ValueError(f"name must be a bare file name ending in .html (e.g. 'capstone_replay.html'), got {name!r}")
    return name


def replay_samples(res, name: str, arm: str, active, gripper: str, fps: float = 15.0, rate: float = 100.0) -> dict:
    """The replay's data: ``res``'s ``t``, ``q`` and ``q_d`` at ``rate`` Hz (rounded to 1e-5 s, rad; each
    a line of JSON), the arm's
    name, its active joints, the gripper's link and the replay's frame rate ``fps``.

    ``rate`` must be at least ``fps`` (a frame is the sample at or after its time)."""
    _check_name(name)
    for label, v in (("fps", fps), ("rate", rate)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise ValueError(f"{label} must be a number > 0, got {v!r}")
    if rate < fps:
        raise ValueError(f"rate = {rate} Hz must be at least fps = {fps} (one sample per frame at least)")
    t = np.asarray(res.t, float)
    q, q_d = np.asarray(res["q"], float), np.asarray(res["q_d"], float)
    active = [str(j) for j in active]
    if q.ndim != 2 or q.shape != q_d.shape or q.shape[1] != len(active):
        raise ValueError(f"q and q_d must be (N, {len(active)}) arrays (one column per active joint), "
                         f"got {q.shape} and {q_d.shape}")
    keep = np.unique(np.searchsorted(t, t[0] + np.arange(0.0, t[-1] - t[0] + 1e-12, 1.0 / rate)))
    keep = keep[keep < t.size]
    def compact(x):           # one line of JSON (a notebook stores a list one number per line)
        return json.dumps(np.round(x, 5).tolist(), separators=(",", ":"))

    return {"name": name, "arm": str(arm), "active": active, "gripper": str(gripper), "fps": float(fps),
            "rate": float(rate), "t": compact(t[keep]), "q": compact(q[keep]), "q_d": compact(q_d[keep])}


def sampled_run(data: dict, where: str = "replay"):
    """The :class:`~admit_course.loop.simulate.SimResult` of a replay's samples (``t``, ``q``, ``q_d``);
    ``ValueError`` naming ``where`` and the field for data that are not a replay's."""
    from admit_course.loop.simulate import SimResult

    if not isinstance(data, dict) or set(_FIELDS) - set(data):
        missing = sorted(set(_FIELDS) - set(data)) if isinstance(data, dict) else list(_FIELDS)
        raise ValueError(f"{where}: not a replay's samples (missing {', '.join(missing)})")
    _check_name(data["name"])
    try:
        t, q, q_d = (np.asarray(json.loads(data[k]) if isinstance(data[k], str) else data[k], float)
                     for k in ("t", "q", "q_d"))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: t, q, q_d must be numbers ({exc})") from None
    n = len(data["active"])
    if t.ndim != 1 or t.size < 2 or q.shape != (t.size, n) or q_d.shape != (t.size, n):
        raise ValueError(f"{where}: t must be (N,) with N >= 2 and q, q_d (N, {n}); got {t.shape}, {q.shape}, {q_d.shape}")
    res = SimResult(t, {"q": q, "q_d": q_d})
    res.check(where)
    return res


class ReplayLink:
    """What a notebook displays for a replay: a link to the page (HTML), a line of text, and the
    replay's samples in the output's metadata (for the book)."""

    def __init__(self, data: dict, info: dict):
        self.data, self.info = data, info

    def _text(self) -> str:
        return (f"3-D replay {self.data['name']}: {self.info['frames']} frames at {self.data['fps']:g} fps, "
                f"{self.info['bytes'] / 1e6:.1f} MB, one self-contained page")

    def _repr_mimebundle_(self, include=None, exclude=None):
        href = f"{REPLAY_FOLDER}/{self.data['name']}"
        page = (f'<p><a class="admit-course-replay" href="{html.escape(href)}">Open the interactive 3-D replay</a> '
                f"({self.info['frames']} frames at {self.data['fps']:g} fps, {self.info['bytes'] / 1e6:.1f} MB, works "
                f"offline): drag to orbit, scroll to zoom, and play or scrub the run in the panel's Animations "
                f"menu.</p>")
        return ({"text/html": page, "text/plain": self._text()}, {REPLAY_KEY: self.data})

    def __repr__(self) -> str:
        return self._text()


def _model(arm: str, active):
    from admit_course.robot.baxter import Baxter

    with Baxter(arm=arm, active=tuple(active)) as robot:
        return robot.model


def show_replay(name: str, res, arm: str, active, gripper: str, fps: float = 15.0, rate: float = 100.0,
                model=None) -> ReplayLink:
    """Write the 3-D replay of the run ``res`` to the animation folder as ``name`` and return the
    link to display (its output carries the samples the page is drawn from).

    ``model`` is the arm's URDF model (default: Baxter's ``arm`` with joints ``active``); the page
    shows ``q`` and ``q_d`` at ``rate`` Hz, ``fps`` frames per second."""
    from admit_course.notebook import animation_path
    from admit_course.teleop.replay import write_replay_html

    data = replay_samples(res, name, arm, active, gripper, fps, rate)
    model = _model(arm, active) if model is None else model
    info = write_replay_html(animation_path(name), model, sampled_run(data), gripper, fps=fps)
    return ReplayLink(data, info)


def replays_in(notebook: dict, rel: str = "notebook") -> list[tuple[str, dict]]:
    """The replays stored in a notebook's outputs: ``(where, samples)``, ``where`` naming the cell."""
    found = []
    for i, cell in enumerate(notebook.get("cells", [])):
        for out in cell.get("outputs", []) if cell.get("cell_type") == "code" else []:
            data = out.get("metadata", {}).get(REPLAY_KEY) if isinstance(out.get("metadata"), dict) else None
            if data is not None:
                found.append((f"{rel}, cell {i + 1}", data))
    return found


def write_replays(nb_path: Path, dest: Path, rel: str | None = None) -> list[dict]:
    """Write every replay stored in the notebook ``nb_path`` into the folder ``dest`` (created);
    returns what :func:`~admit_course.teleop.replay.write_replay_html` returned for each.

    ``ValueError`` naming the notebook and cell for samples that are not a replay's, or two replays
    of one name."""
    from admit_course.teleop.replay import write_replay_html

    rel = rel or str(nb_path)
    nb = json.loads(Path(nb_path).read_text(encoding="utf-8"))
    written, names = [], {}
    for where, data in replays_in(nb, rel):
        res = sampled_run(data, where)
        if data["name"] in names:
            raise ValueError(f"{where}: a second replay named {data['name']!r} (the first in {names[data['name']]})")
        names[data["name"]] = where
        Path(dest).mkdir(parents=True, exist_ok=True)
        written.append(write_replay_html(Path(dest) / data["name"], _model(data["arm"], data["active"]), res,
                                         data["gripper"], fps=data["fps"]))
    return written
