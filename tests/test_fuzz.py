"""Property-based fuzzing (Hypothesis) of the equations grammar and of config mutations.

Every case ends in a result or a clean, short error naming the file and the key, within a
bounded time, never a traceback. The example budgets keep this file to a few seconds.
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import PAPER_TOML, key_paths
from fuzzysmc.cli import main
from fuzzysmc.config import config_from_dict
from fuzzysmc.errors import ConfigError

PLANT2 = """
[plant]
type = "equations"
states = ["x1", "x2"]
inputs = ["u"]
[plant.params]
a = 2.0
[plant.equations]
dx1 = "x2"
dx2 = {expr}
[model]
source = "jacobian"
premises = ["x1"]
[[model.rules]]
name = "only"
point = [0.3, 0.1]
memberships = [{{ type = "gaussmf", params = [1, 0] }}]
"""

TOKENS = ["x1", "x2", "u", "a", "t", "pi", "1", "0", "2.5", "1e308", "1e-308", "9", "99999",
          "+", "-", "*", "/", "**", "(", ")", "sin(", "cos(", "exp(", "log(", "sqrt(", "abs(",
          "tanh(", ",", " ", "lambda", "__import__", "'", "[", "]", ".", "x1**x2", "0/0",
          "1/(x1-x1)", "e", "inf", "nan", "ｘ1", "\u00e9", "\\", "#", "@"]

expressions = st.one_of(
    st.lists(st.sampled_from(TOKENS), min_size=1, max_size=40).map("".join),
    st.text(max_size=60),
    st.builds(lambda k, op: op.join(["x1"] * k), st.integers(1, 3000), st.sampled_from(["+", "*"])),
    st.builds(lambda k, s: s * k + "x1", st.integers(1, 400), st.sampled_from(["-", "+", "("])),
)


def _check_exit(code: int, err: str, path) -> None:
    assert code in (0, 1, 2)  # an exception escaping main() fails the test by itself
    if code == 2:
        lines = err.strip().splitlines()
        assert 1 <= len(lines) <= 3 and all(len(line) < 400 for line in lines)
        assert str(path) in err and "key '" in err


SCALE = int(os.environ.get("FUZZYSMC_FUZZ", "1"))


@settings(max_examples=60 * SCALE, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                 HealthCheck.too_slow])
@given(expr=expressions)
def test_equations_grammar(tmp_path_factory, capsys, expr):
    path = tmp_path_factory.mktemp("eq") / "fuzz.toml"
    path.write_text(PLANT2.format(expr=json.dumps(expr)), encoding="utf-8")
    t0 = time.perf_counter()
    code = main(["model", str(path)])
    elapsed = time.perf_counter() - t0
    err = capsys.readouterr().err
    if "not valid TOML" in err:  # the expression broke the TOML itself: no key to name
        assert code == 2 and str(path) in err
        return
    _check_exit(code, err, path)
    assert elapsed < 10.0


BASE = tomllib.loads(PAPER_TOML.read_text())
BASE.pop("campaign")  # the campaign section is checked where it is used
PATHS = key_paths(BASE)

values = st.one_of(
    st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=True,
                                                                       allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0, -1, 10**400, 1e-320]),
    st.text(max_size=30), st.sampled_from(["pi/3", "9**9**9", "1/0", "", "x", "inf", "nan"]),
    st.lists(st.integers(-3, 3), max_size=6), st.lists(st.lists(st.floats(-5, 5), max_size=5),
                                                       max_size=5),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3), st.binary(max_size=10),
)


@settings(max_examples=150 * SCALE, deadline=None)
@given(where=st.sampled_from(PATHS), value=values, drop=st.booleans())
def test_config_mutations(where, value, drop):
    raw = copy.deepcopy(BASE)
    node = raw
    for k in where[:-1]:
        node = node[k]
    last = where[-1]
    if drop and isinstance(node, dict):
        del node[last]
    else:
        node[last] = value
    t0 = time.perf_counter()
    try:
        config_from_dict(raw, path="mutated.toml")
    except ConfigError as exc:
        text = str(exc)
        assert "\n" not in text and len(text) < 400
        assert "key '" in text or "section" in text
    assert time.perf_counter() - t0 < 10.0


@settings(max_examples=25 * SCALE, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=300))
def test_random_bytes_files(tmp_path_factory, capsys, data):
    path = tmp_path_factory.mktemp("bytes") / "random.toml"
    path.write_bytes(data)
    code = main(["model", str(path)])
    err = capsys.readouterr().err
    assert code in (0, 2)
    if code == 2:
        assert str(path) in err and len(err.strip().splitlines()) <= 3


@pytest.mark.parametrize("old, new, key", [
    ('solver = "clarabel"', 'solver = "clarabel"\ngain_bound = -1', "design.gain_bound"),
    ("rho0 = [0.0, 0.0]", "rho0 = [1]", "controller.rho0"),
    ("step = 1e-4", "step = 0", "simulation.step"),
])
def test_bad_options_through_the_cli(tmp_path, capsys, old, new, key):
    text = PAPER_TOML.read_text()
    assert old in text
    path = tmp_path / "opt.toml"
    path.write_text(text.replace(old, new, 1))
    code = main(["design", str(path)])
    err = capsys.readouterr().err
    assert code == 2 and str(path) in err and f"'{key}'" in err, err
