"""Registry of the course's experiments (the paper's §IV on the simulated Baxter).

Each experiment is a module ``admit_course.experiments.<name>`` exposing

- ``NAME``: its name on the command line,
- ``CONFIG``: its default configuration, a TOML file relative to the repository
  (``data/experiments/<name>.toml``),
- ``run(config: dict, out: Path, progress: bool = True) -> dict``: runs it, writes its figures
  and ``out/metrics.json`` and returns the metrics.

Modules are discovered, so adding an experiment needs no edit here; its configuration schema
(every key, type, range and default) is in :mod:`admit_course.experiments.schema`, and
:func:`load_config` validates every configuration against it before anything runs.
"""
from __future__ import annotations

import importlib
import os
import pkgutil
import tomllib
from pathlib import Path
from types import ModuleType

from admit_course.experiments.schema import ConfigError

__all__ = ["REPO_ROOT", "available", "get", "config_path", "load_config", "job_size", "ConfigError"]

#: root of the repository (the folder holding ``data/``)
REPO_ROOT = Path(__file__).resolve().parents[2]


def available() -> dict[str, ModuleType]:
    """All experiment modules by ``NAME``, sorted by name."""
    found = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_") or info.name == "schema":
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


def _looks_like_path(name_or_path) -> bool:
    if isinstance(name_or_path, os.PathLike):
        return True
    s = str(name_or_path)
    return "/" in s or os.sep in s or "." in s or Path(s).is_file()


def load_config(name_or_path: str | Path, experiment: str | None = None) -> dict:
    """Read and validate an experiment configuration (:mod:`admit_course.experiments.schema`).

    ``name_or_path``: an experiment name (its shipped ``data/experiments/<name>.toml``) or the path
    of a ``.toml`` file. ``experiment`` names the schema to check a path against; by default the
    file's stem if it is an experiment's name (``tracking.toml``), else the one experiment whose
    sections the file has. Returns the configuration with every default filled in.

    Raises
    ------
    FileNotFoundError
        No such file.
    ConfigError
        (a ``ValueError``) The file is not ``.toml``, is not valid TOML (line and column), or
        does not fit the schema; the message starts with the file name.
    """
    from admit_course.experiments import schema

    if _looks_like_path(name_or_path):
        path = Path(name_or_path)
        if path.suffix != ".toml":
            raise ConfigError(path, f"a configuration must be a TOML file named *.toml (got "
                                    f"{path.suffix or 'no suffix'!s}); or name an experiment: {', '.join(available())}")
    else:
        path = config_path(str(name_or_path))
        experiment = experiment or str(name_or_path)
    if not path.is_file():
        raise FileNotFoundError(f"experiment configuration not found: {path}")
    try:
        raw = tomllib.loads(path.read_bytes().decode("utf-8-sig"))   # a byte-order mark is dropped
    except UnicodeDecodeError as exc:
        raise ConfigError(path, f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path, f"TOML syntax error: {exc}") from None
    if experiment is None:
        experiment = path.stem if path.stem in available() else schema.guess_experiment(raw)
        if experiment is None:
            raise ConfigError(path, f"cannot tell which experiment this configures (not named <experiment>.toml, "
                                    f"and its sections fit none exactly); experiments: {', '.join(schema.SCHEMAS)}")
    return schema.validate(raw, experiment, path)


def job_size(config: dict, full: bool, name: str = "NAME") -> tuple[dict, dict]:
    """The configuration a study runs in the main job, and the record of its size.

    A study's ``[main_job]`` table (:data:`admit_course.experiments.schema.SIZED`) holds some of its
    keys with smaller values (fewer runs, draws or points). Without ``full`` they replace the
    configuration's own; with ``full``, or without the table, the configuration runs as written.
    The record (saved beside the study's metrics as ``size``) says which: ``{"size": "main job",
    "changed": {key: {"main_job": value, "full": value}}, "full_size": how to run it}`` or
    ``{"size": "full"}`` (``name``: the experiment's, in ``full_size``)."""
    from admit_course.experiments.schema import merged

    main = config.get("main_job") or {}
    own = {k: v for k, v in config.items() if k != "main_job"}
    if full or not main:
        return own, {"size": "full"}
    changed = {}

    def walk(part, cfg, prefix):
        for k, v in part.items():
            if isinstance(v, dict):
                walk(v, cfg[k], f"{prefix}{k}.")
            elif cfg.get(k) != v:
                changed[f"{prefix}{k}"] = {"main_job": v, "full": cfg.get(k)}

    walk(main, own, "")
    return merged(own, main), {"size": "main job", "changed": changed,
                               "full_size": f"python -m admit_course reproduce --full (or experiment {name})"}
