"""The configuration reference and the option declarations it is generated from."""

import dataclasses
import re

import pytest

from conftest import PAPER_TOML, ROOT
from fuzzysmc._options import Key, keys_of
from fuzzysmc.analysis._claims import Claim
from fuzzysmc.analysis._compare import CompareOptions
from fuzzysmc.analysis._report import PaperSpec
from fuzzysmc.cli import main
from fuzzysmc.config import config_from_dict, config_reference
from fuzzysmc.config._reference import SECTION_DOCS
from fuzzysmc.control._options import ControllerOptions
from fuzzysmc.control._switching import SWITCHING, Switching
from fuzzysmc.design._result import DesignOptions
from fuzzysmc.errors import ConfigError
from fuzzysmc.sim._options import SimulationOptions

OPTION_CLASSES = (DesignOptions, ControllerOptions, SimulationOptions, CompareOptions, PaperSpec,
                  Claim)

MATRICES = {
    "model": {"source": "matrices", "premises": ["x1"], "rules": [
        {"name": "a", "A": [[0, 1], [-1, -1]], "B": [[0], [1]],
         "memberships": [{"type": "sigmf", "params": [2, 0]}]},
        {"name": "b", "A": [[0, 1], [-2, -1]], "B": [[0], [2]],
         "memberships": [{"type": "complement", "rule": "a"}]}]},
}


def test_docs_config_md_is_current():
    text = (ROOT / "docs" / "config.md").read_text()
    assert text == config_reference(), (
        "docs/config.md is stale: regenerate it with `fuzzysmc config-reference > docs/config.md`")


def test_cli_prints_the_reference(capsys):
    assert main(["config-reference"]) == 0
    assert capsys.readouterr().out == config_reference()


@pytest.mark.parametrize("cls", OPTION_CLASSES, ids=lambda c: c.__name__)
def test_every_field_is_declared_and_documented(cls):
    names = [f.name for f in dataclasses.fields(cls)]
    keys = keys_of(cls)
    assert [k.name for k in keys] == names
    for k in keys:
        assert k.doc.strip(), f"{cls.__name__}.{k.name} has no documentation"
        # the generated docstring lists the field with its expectation and default
        assert f"{k.name} : {k.expectation()}, default {k.default_text()}" in cls.__doc__


def test_every_documented_key_appears_in_the_reference():
    text = config_reference()
    for heading, _, keys in SECTION_DOCS:
        section = text.split(f"## {heading}\n", 1)[1].split("\n## ", 1)[0]
        for k in keys:
            assert f"| `{k.name}` |" in section, (heading, k.name)


def _unknown_key_names(raw) -> list[str]:
    with pytest.raises(ConfigError) as err:
        config_from_dict(raw)
    match = re.search(r"unknown key; expected one of (.*)$", str(err.value))
    assert match, str(err.value)
    return [s.strip() for s in match.group(1).split(",")]


@pytest.mark.parametrize("section, cls", [("design", DesignOptions),
                                          ("controller", ControllerOptions),
                                          ("simulation", SimulationOptions),
                                          ("compare", CompareOptions), ("paper", PaperSpec)])
def test_parser_accepts_exactly_the_declared_keys(section, cls):
    expected = [k.name for k in keys_of(cls)]
    if section == "simulation":  # the nested [simulation.disturbance] table
        expected.append("disturbance")
    raw = dict(MATRICES, **{section: {"no_such_key": 1}})
    with pytest.raises(ConfigError) as err:
        config_from_dict(raw)
    text = str(err.value)
    if "listed in docs/config.md" in text:  # too many keys to spell out on one line
        assert f"has {len(expected)} keys" in text
        # a near miss is answered with the key meant
        near = dict(MATRICES, **{section: {expected[-1] + "s": 1}})
        with pytest.raises(ConfigError, match=f"did you mean .*{expected[-1]}"):
            config_from_dict(near)
        # and every declared key passes the key check (its value is then checked on its own)
        from fuzzysmc.config._parse import check_keys

        check_keys({name: 1 for name in expected}, tuple(expected), section)
        return
    assert sorted(_unknown_key_names(raw)) == sorted(expected)


def test_claims_and_campaign_parsers_use_the_declarations():
    from fuzzysmc.campaign._spec import CAMPAIGN_KEYS

    raw = dict(MATRICES, claims=[{"metric": "iae", "comparison": "<", "value": 1, "page": 3}])
    assert _unknown_key_names(raw) == [k.name for k in keys_of(Claim)]
    raw = dict(MATRICES, campaign={"rounds": 3})
    assert _unknown_key_names(raw) == [k.name for k in CAMPAIGN_KEYS]


@pytest.mark.parametrize("table, key, message", [
    ({"design": {"polish_fraction": 1.0}}, "design.polish_fraction", "in (0, 1)"),
    ({"design": {"x_min": 0}}, "design.x_min", "> 0"),
    ({"controller": {"gamma0": -1}}, "controller.gamma0", ">= 0"),
    ({"simulation": {"record_every": 0}}, "simulation.record_every", ">= 1"),
    ({"compare": {"lqr_q": 0}}, "compare.lqr_q", "> 0"),
    ({"controller": {"switching": "sgn"}}, "controller.switching", "sign, sat, tanh"),
    ({"design": {"fallback_solvers": ["scs", "gurobi"]}}, "design.fallback_solvers", "gurobi"),
    ({"simulation": {"disturbance": {"noise": {"hold": 0}}}}, "simulation.disturbance.noise.hold",
     "> 0"),
    ({"claims": [{"metric": "iae", "comparison": "~", "value": 1}]}, "claims[0].comparison",
     "within"),
])
def test_declared_ranges_and_choices_are_enforced(table, key, message):
    with pytest.raises(ConfigError) as err:
        config_from_dict(dict(MATRICES, **table))
    assert err.value.key == key and message in str(err.value)


def test_inf_only_where_declared():
    cfg = config_from_dict(dict(MATRICES, controller={"umax": "inf"}))
    assert cfg.controller.umax == float("inf")
    with pytest.raises(ConfigError) as err:
        config_from_dict(dict(MATRICES, simulation={"horizon": float("inf")}))
    assert err.value.key == "simulation.horizon"


def test_a_registry_entry_added_later_is_accepted(monkeypatch):
    """Choices given by a registry are read at check time (docs/architecture.md)."""
    entry = Switching("cubic", lambda S, w: S**3, "(s * s * s)", "S^3")
    monkeypatch.setitem(SWITCHING, "cubic", entry)
    assert ControllerOptions(switching="cubic").switching == "cubic"
    assert "`cubic`" in config_reference()


def test_key_range_text():
    assert Key("a", "float", 1.0, "x", low=0.0, low_open=True).range_text() == "> 0"
    assert Key("a", "float", 1.0, "x", low=0.0, high=1.0, high_open=True).range_text() == \
        "in [0, 1)"
    assert Key("a", "int", 1, "x").range_text() == ""


def test_model_command_prints_memberships_region_and_no_negative_zero(capsys, tmp_path):
    assert main(["model", str(PAPER_TOML)]) == 0
    out = capsys.readouterr().out
    assert "membership of x1: psigmf(a1=7, c1=-0.5236, a2=-7, c2=0.5236)" in out
    assert "membership of x1: 1 - psigmf" in out
    assert "validity region: x1 in [-1.047, 1.047]" in out
    f = tmp_path / "m.toml"
    f.write_text("""
[model]
source = "matrices"
premises = ["x1"]
[[model.rules]]
A = [[-1e-9, 1], [-1, -1]]
B = [[0], [1]]
memberships = [{ type = "sigmf", params = [2, 0] }]
""")
    assert main(["model", str(f)]) == 0
    out = capsys.readouterr().out
    assert "-0." not in out and "validity region: not declared" in out
