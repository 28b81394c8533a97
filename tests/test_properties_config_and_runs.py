"""Property tests (Hypothesis) of the configuration schema and of ``SimResult.load``: a damaged
configuration is accepted only as a complete, valid one or refused in one line naming the file; a
damaged saved run is refused or read back exactly as saved. About 1000 cases each at the ``ci``
budget (:mod:`hypothesis_profiles`)."""
from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hypothesis_profiles import examples

from admit_course import experiments
from admit_course.experiments.schema import SCHEMAS, ConfigError, validate
from admit_course.loop.simulate import ResultFileError, SimResult

_RAW = {name: tomllib.loads(experiments.config_path(name).read_text()) for name in ("tracking", "admittance")}


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    """The folder the cases write their files into (pytest's temporary folder, kept for the last runs only)."""
    return tmp_path_factory.mktemp("config_and_runs")


def _leaves(d: dict, prefix=()):
    for k, v in d.items():
        yield prefix + (k,)
        if isinstance(v, dict):
            yield from _leaves(v, prefix + (k,))


values = st.one_of(
    st.integers(-10**20, 10**20), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6),
    st.booleans(), st.lists(st.floats(-1e3, 1e3), max_size=8), st.lists(st.integers(-5, 5), min_size=1, max_size=4),
    st.lists(st.text(max_size=3), max_size=3), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    st.sampled_from([0, 0.0, -1.0, 1e-300, 1e300, 3600.0, 3600.1, "inf", "tracking", "admittance", [], {}]),
)
edit = st.tuples(st.sampled_from(("set", "delete", "unknown")), st.floats(0.0, 1.0), values)


def _apply(raw: dict, e) -> dict:
    op, where, value = e
    paths = list(_leaves(raw))
    path = paths[int(where * (len(paths) - 1))]
    node = raw
    for k in path[:-1]:
        node = node[k]
    if op == "set":
        node[path[-1]] = value
    elif op == "delete":
        del node[path[-1]]
    else:
        node[path[-1] + "_x"] = value
    return raw


def _complete(cfg: dict, schema: dict, where=""):
    """Every key of the schema is in ``cfg`` and no other."""
    assert set(cfg) == set(schema), (where, set(cfg) ^ set(schema))
    for k, spec in schema.items():
        if isinstance(spec, dict):
            assert isinstance(cfg[k], dict)
            _complete(cfg[k], spec, f"{where}{k}.")
        elif cfg[k] is not None and spec.kind == "float" and cfg[k] not in spec.text:
            assert isinstance(cfg[k], float) and (math.isfinite(cfg[k]) or spec.inf), (k, cfg[k])
        elif cfg[k] is not None and spec.kind == "int":
            assert isinstance(cfg[k], int) and not isinstance(cfg[k], bool), (k, cfg[k])


@pytest.mark.parametrize("name", sorted(_RAW))
@examples(350)
@given(edits=st.lists(edit, min_size=1, max_size=3))
def test_an_edited_configuration_is_valid_and_complete_or_refused_in_one_line(name, edits):
    raw = copy.deepcopy(_RAW[name])
    for e in edits:
        raw = _apply(raw, e)
    try:
        cfg = validate(raw, name, "cfg.toml")
    except ConfigError as exc:
        msg = str(exc)
        assert msg.startswith("cfg.toml: ") and "\n" not in msg, msg
        return
    _complete(cfg, SCHEMAS[name])


_TOML_JUNK = st.sampled_from(list("=[]\"'#.,\n 0123456789abcdefinx{}") + ["\ufeff", "\x00", "\\u", '"""', "nan", "inf"])


@examples(300)
@given(cut=st.floats(0.0, 1.0), junk=st.lists(_TOML_JUNK, max_size=6).map("".join), bom=st.booleans())
def test_a_damaged_toml_file_is_read_or_refused_naming_it(work, cut, junk, bom):
    text = experiments.config_path("tracking").read_text()
    i = int(cut * len(text))
    data = (b"\xef\xbb\xbf" if bom else b"") + (text[:i] + junk + text[i:]).encode("utf-8", "surrogatepass")
    path = work / "tracking.toml"
    path.write_bytes(data)
    try:
        cfg = experiments.load_config(path)
    except ConfigError as exc:
        assert str(exc).startswith(str(path)) and "\n" not in str(exc), str(exc)
        return
    _complete(cfg, SCHEMAS["tracking"])


# ----------------------------------------------------------------------------- SimResult.load
@st.composite
def results(draw):
    n = draw(st.integers(1, 6))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    signals = {}
    for k in range(draw(st.integers(1, 3))):
        shape = (n,) + tuple(draw(st.lists(st.integers(1, 3), max_size=2)))
        signals[f"s{k}"] = (rng.random(shape) < 0.5) if draw(st.booleans()) else rng.normal(0, 1e3, shape)
    meta = {"dt": 1e-3, "steps": n, "label": draw(st.text(max_size=8)), "gain": draw(st.floats(-1e6, 1e6))}
    return SimResult(t=np.arange(n) * 1e-3, signals=signals, meta=meta)


def _same(a: SimResult, b: SimResult) -> None:
    assert a.meta == b.meta and set(a.signals) == set(b.signals)
    np.testing.assert_array_equal(a.t, b.t)
    for k in a.signals:
        assert a.signals[k].dtype == b.signals[k].dtype
        np.testing.assert_array_equal(a.signals[k], b.signals[k])


@examples(300)
@given(res=results())
def test_a_saved_run_loads_back_exactly(work, res):
    res.save(work / "run")
    _same(SimResult.load(work / "run"), res)


damage = st.tuples(st.sampled_from(("npz_flip", "npz_truncate", "npz_insert", "json_edit", "json_truncate")),
                   st.floats(0.0, 1.0), st.integers(1, 255), st.text(max_size=4))


@examples(700)
@given(res=results(), d=damage)
def test_a_damaged_saved_run_is_refused_or_read_exactly_as_saved(work, res, d):
    npz, js = res.save(work / "dmg")
    op, where, byte, text = d
    target = npz if op.startswith("npz") else js
    data = bytearray(target.read_bytes())
    i = int(where * (len(data) - 1))
    if op == "npz_flip":
        data[i] ^= byte
    elif op in ("npz_truncate", "json_truncate"):
        del data[i:]
    elif op == "npz_insert":
        data[i:i] = bytes([byte])
    else:
        data[i:i] = text.encode()
    target.write_bytes(bytes(data))
    try:
        got = SimResult.load(work / "dmg")
    except ResultFileError as exc:
        assert ("dmg.npz" in str(exc) or "dmg.json" in str(exc)) and "\n" not in str(exc), str(exc)
        return
    _same(got, res)     # read only if nothing that matters changed (e.g. a space inserted in the JSON)
