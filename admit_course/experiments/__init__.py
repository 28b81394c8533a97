"""Registry of the course's experiments (the paper's §IV on the simulated Baxter).

Each experiment is a module ``admit_course.experiments.<name>`` exposing

- ``NAME``: its name on the command line,
- ``CONFIG``: its default configuration, a TOML file relative to the repository
  (``data/experiments/<name>.toml``),
- ``run(config: dict, out: Path, progress: bool = True) -> dict``: runs it, writes its figures
  and ``out/metrics.json`` and returns the metrics.

Modules are discovered, so adding an experiment needs no edit here.
"""
from __future__ import annotations

import importlib
import pkgutil
import tomllib
from pathlib import Path
from types import ModuleType

__all__ = ["REPO_ROOT", "available", "get", "config_path", "load_config"]

#: root of the repository (the folder holding ``data/``)
REPO_ROOT = Path(__file__).resolve().parents[2]


def available() -> dict[str, ModuleType]:
    """All experiment modules by ``NAME``, sorted by name."""
    found = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(mod, "run") and hasattr(mod, "NAME"):
            found[mod.NAME] = mod
    return dict(sorted(found.items()))


def get(name: str) -> ModuleType:
    exps = available()
    if name not in exps:
        raise ValueError(f"unknown experiment {name!r}; available: {sorted(exps)}")
    return exps[name]


def config_path(name: str) -> Path:
    """Path of the default TOML configuration of experiment ``name``."""
    return REPO_ROOT / get(name).CONFIG


def load_config(name_or_path: str | Path) -> dict:
    """Read an experiment configuration: an experiment name or a TOML path."""
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = config_path(str(name_or_path))
    if not path.is_file():
        raise FileNotFoundError(f"experiment configuration not found: {path}")
    with open(path, "rb") as fh:
        return tomllib.load(fh)
