"""«integrity»: Hypothesis mutations of the state files fuzzysmc reads back.

A saved design (design.json), a campaign's manifest.json and plan.json, and an output folder's
ownership record are never trusted: whatever a mutation does to them (a value replaced by a
hostile one, an entry dropped, the nesting deepened), reading them ends in a checked object or
in one clean error line naming the file, never a traceback, and never in a verdict the recheck
does not prove. Budgets keep this file to a few seconds (FUZZYSMC_FUZZ=N runs N times more).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import key_paths
from fuzzysmc._io import OWNER_FILE, RECORD_FORMAT, OutputFolder
from fuzzysmc.campaign import CampaignStore
from fuzzysmc.campaign._store import FORMAT, check_manifest
from fuzzysmc.design import DesignResult, for_model
from fuzzysmc.errors import FuzzySMCError, InputError, OutputError

SCALE = int(os.environ.get("FUZZYSMC_FUZZ", "1"))


def fast(examples: int):
    """Hypothesis settings of this file: ``examples`` times FUZZYSMC_FUZZ, no deadline."""
    return settings(max_examples=examples * SCALE, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])

hostile = st.one_of(
    st.none(), st.booleans(), st.integers(-10**30, 10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -1.0, 0, 1e308, 10**400, "banana", "", [], {},
                     [[1.0]], [[[1.0]]], {"$float": "inf"}, "0" * 65, "a" * 64]),
    st.text(max_size=20), st.lists(st.floats(-3, 3), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=3),
)


def _paths(obj):
    return key_paths(obj, first=3)  # the first entries of long matrices are enough


def _mutate(doc, where, value, how):
    doc = copy.deepcopy(doc)
    node = doc
    for k in where[:-1]:
        node = node[k]
    last = where[-1]
    if how == "drop" and isinstance(node, dict):
        del node[last]
    elif how == "nest":
        inner = node[last]
        for _ in range(200):
            inner = [inner]
        node[last] = inner
    else:
        node[last] = value
    return doc


def _one_line(exc: Exception) -> None:
    text = str(exc)
    assert "\n" not in text and len(text) < 400, text


# -- design.json ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def saved_design(corrected_design):
    return json.loads(json.dumps(corrected_design.to_dict()))


@fast(40)
@given(data=st.data(), value=hostile, how=st.sampled_from(["set", "drop", "nest"]))
def test_mutated_design_files(saved_design, paper_config, tmp_path_factory, data, value, how):
    paths = _paths(saved_design)
    where = data.draw(st.sampled_from(paths))
    doc = _mutate(saved_design, where, value, how)
    path = tmp_path_factory.mktemp("design") / "design.json"
    path.write_text(json.dumps(doc, allow_nan=True))
    model = paper_config.model
    try:
        res = for_model(DesignResult.load(path), model.A, model.B, source=str(path))
    except InputError as exc:
        _one_line(exc)
        assert str(path) in str(exc)
        return
    # accepted: then it is this model's design, and certified only if the recheck proves it
    assert res.A.shape == model.A.shape and np.array_equal(res.A, model.A)
    if res.certified:
        assert res.certificate is not None and res.certificate.passed


def test_a_design_nested_too_deeply_is_refused(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(InputError, match="nested deeper"):
        DesignResult.load(path)


# -- the ownership record --------------------------------------------------------------------
def _record(files: dict) -> dict:
    return {"format": RECORD_FORMAT, "kind": "simulate", "files": files}


@fast(60)
@given(data=st.data(), value=hostile, how=st.sampled_from(["set", "drop", "nest"]))
def test_mutated_ownership_records(tmp_path_factory, data, value, how):
    """A mutated record is refused, or read; either way no user file is ever replaced: the
    user's trajectory.npz stays as it is."""
    out = tmp_path_factory.mktemp("rec")
    user = b"the user's own file"
    (out / "trajectory.npz").write_bytes(user)
    good = _record({"trajectory.npz": {"size": 7, "sha256": hashlib.sha256(b"theirs!").hexdigest(),
                                       "kind": "simulate"}})
    where = data.draw(st.sampled_from(_paths(good)))
    (out / OWNER_FILE).write_text(json.dumps(_mutate(good, where, value, how), allow_nan=True))
    try:
        with OutputFolder(out, "simulate", outputs=("trajectory.npz",)) as folder:
            folder.write(out / "trajectory.npz", b"fuzzysmc's")
    except (OutputError, InputError) as exc:
        _one_line(exc)
    assert (out / "trajectory.npz").read_bytes() == user
    assert sorted(p.name for p in out.iterdir()) == [OWNER_FILE, "trajectory.npz"]


# -- manifest.json and plan.json ---------------------------------------------------------------
HEADER = {"key": "0123456789abcdef", "runs": 6, "seed": 1, "chunk_size": 2, "n_chunks": 3,
          "controllers": ["adaptive_smc"], "designs": {}, "step": 1e-3, "horizon": 1.0}
MANIFEST = {"format": FORMAT, **HEADER, "config": "c.toml",
            "chunks": {"0": {"rows": 2, "sha256": "a" * 64}}, "pending": {"1": "b" * 64},
            "complete": False}


@fast(120)
@given(data=st.data(), value=hostile, how=st.sampled_from(["set", "drop", "nest"]))
def test_mutated_manifests(data, value, how):
    """check_manifest accepts a manifest only when every field it relies on is this
    campaign's and well typed; anything else is one InputError naming the file."""
    where = data.draw(st.sampled_from(_paths(MANIFEST)))
    doc = _mutate(MANIFEST, where, value, how)
    try:
        out = check_manifest(doc, HEADER, "manifest.json")
    except InputError as exc:
        _one_line(exc)
        assert "manifest.json" in str(exc)
        return
    for name in ("key", "seed", "runs", "chunk_size", "n_chunks", "controllers"):
        assert out[name] == HEADER[name]
    for k, v in out["chunks"].items():
        assert int(k) < HEADER["n_chunks"] and len(v["sha256"]) == 64


@fast(30)
@given(data=st.data(), value=hostile, how=st.sampled_from(["set", "drop", "nest"]))
def test_mutated_plans(tmp_path_factory, data, value, how):
    """A plan.json that differs in any way from the plan the config gives is refused, whether
    or not the ownership record was updated to match it."""
    plan = {"key": "k", "config_path": "c.toml", "config_raw": {"design": {"alpha": 0.0}},
            "controllers": [{"name": "adaptive_smc", "W": [[1.0, 0.0], [0.0, 1.0]],
                             "options": {"epsilon": 0.5}}],
            "simulation": {"step": 1e-3, "x0": [0.1, 0.0]}}
    where = data.draw(st.sampled_from([p for p in _paths(plan) if p[0] != "config_path"]))
    doc = _mutate(plan, where, value, how)
    out = tmp_path_factory.mktemp("plan")
    with OutputFolder(out, "campaign", outputs=("plan.json",)) as folder:
        folder.write(out / "plan.json", json.dumps(doc, allow_nan=True).encode())
        store = CampaignStore(folder)
        changed = json.dumps(doc, sort_keys=True) != json.dumps(plan, sort_keys=True)
        try:
            store.check_plan(plan)
        except FuzzySMCError as exc:
            _one_line(exc)
            assert changed
            return
        assert not changed


def test_a_finished_chunk_given_as_a_bare_hash_is_refused():
    """Found by test_mutated_manifests: ``"chunks": {"0": "<sha>"}`` (the pending table's
    shape) passed the check and failed later with a TypeError."""
    doc = {**MANIFEST, "chunks": {"0": "a" * 64}}
    with pytest.raises(InputError, match=r"manifest.json.*chunks\.0"):
        check_manifest(doc, HEADER, "manifest.json")
