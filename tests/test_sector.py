"""Exact T-S models by sector nonlinearity (Tanaka & Wang, ch. 2) built from equation plants."""

import json
from dataclasses import replace

import numpy as np
import pytest

from conftest import ROOT
from fuzzysmc.cli import main
from fuzzysmc.config import load_config
from fuzzysmc.errors import ModelError
from fuzzysmc.modeling import check_sector_model, sector_model
from fuzzysmc.plants._equations import EquationPlant

EQ_TOML = ROOT / "examples" / "cart_pendulum_equations.toml"
SECTOR_TOML = ROOT / "examples" / "cart_pendulum_sector.toml"
REGION = {"x1": (-np.pi / 3, np.pi / 3), "x2": (-3.0, 3.0)}


@pytest.fixture(scope="module")
def pendulum():
    return load_config(EQ_TOML).plant


@pytest.fixture(scope="module")
def full(pendulum):
    return sector_model(pendulum, REGION)


def test_full_model_is_exact_inside_the_region(full, pendulum):
    # the cart-pendulum's SDC form has 8 entries depending on x; A[1,3] and B[1,0] are the same
    # function of x1 (f0 m l cos x1 / den and -m l cos x1 / den, docs/errata.md section 1), so are A[3,3]
    # and B[3,0] (-(J + m l^2) f0 / den and (J + m l^2) / den): 6 premise variables, 64 rules
    assert full.candidates == 8
    assert len(full.premises) == 6 and not full.fixed and full.model.r == 64
    assert full.check.exact and full.check.max_rel_rhs_error < 1e-12
    assert full.check.max_matrix_error < 1e-10 and full.check.outside_fraction == 0.0
    # an own check, at fresh points with inputs, straight from the plant's equations
    rng = np.random.default_rng(42)
    for _ in range(50):
        x = np.array([rng.uniform(*REGION["x1"]), rng.uniform(*REGION["x2"]),
                      rng.normal(), rng.normal()])
        u = rng.normal(size=1) * 20
        f = pendulum.f(0.0, x, u, np.zeros(1))
        assert np.allclose(full.model.rhs(x, u), f, rtol=1e-12, atol=1e-11)
        h, _ = full.model.memberships(x)
        assert np.all(h >= 0) and abs(h.sum() - 1) < 1e-14


def test_bounds_are_the_papers_vertex_values(full):
    # A[1,0] = (M + m) m g l sinc(x1) / den(x1) falls monotonically in |x1|: its bounds on
    # |x1| <= pi/3 are its values at 0 and pi/3, printed in the paper (Section 4) as A1[1,0] =
    # 29.2529 and A2[1,0] = 22.0587 (4 decimals)
    (z,) = [p for p in full.premises if ("A", 1, 0) in [e[:3] for e in p.entries]]
    assert abs(z.hi - 29.2529) < 1e-4 and abs(z.lo - 22.0587) < 1e-4


def test_failure_is_reported_outside_the_region(full, pendulum):
    wide = {"x1": (-1.5, 1.5), "x2": (-5.0, 5.0)}
    check = check_sector_model(full.model, pendulum, wide, samples=2000)
    assert not check.exact
    assert 0.2 < check.outside_fraction < 1.0
    assert check.max_rel_rhs_error > 1e-3
    assert abs(check.worst_state[0]) > np.pi / 3 or abs(check.worst_state[1]) > 3.0


def test_reduction_reports_its_modelling_error(pendulum, full):
    red = sector_model(pendulum, REGION, max_premises=2)
    assert red.model.r == 4 and len(red.fixed) == 4
    kept = {p.expr for p in red.premises}
    # the two most influential premises of the full model are the ones kept
    ranked = sorted(full.premises, key=lambda p: -p.influence)[:2]
    assert kept == {p.expr for p in ranked}
    assert not red.check.exact and 1e-3 < red.check.max_rel_rhs_error < 0.5
    # a premise fixed at mid-range errs by at most half its range on the entries it drives
    bound = max(0.5 * (p.hi - p.lo) * max(abs(e[4]) for e in p.entries) for p in red.fixed)
    assert red.check.max_matrix_error <= bound * (1 + 1e-6)
    assert all(p.lo <= p.value <= p.hi for p in red.fixed)
    single = sector_model(pendulum, REGION, fix_below=1e9)
    assert single.model.r == 1 and len(single.fixed) == 6


def test_approximate_merge_is_flagged(pendulum):
    merged = sector_model(pendulum, REGION, merge_tol=0.2)
    assert len(merged.premises) < 6
    assert any(p.approximate for p in merged.premises)
    assert not merged.check.exact


def _toy(equations: dict) -> EquationPlant:
    return EquationPlant({"states": ["x1", "x2"], "inputs": ["u"], "params": {"a": 2.0},
                          "define": {}, "equations": equations})


def test_errors():
    plant = _toy({"dx1": "x2", "dx2": "-a*sin(x1) + x2/x1 + u"})
    with pytest.raises(ModelError, match="not finite"):
        sector_model(plant, {"x1": (-1, 1), "x2": (-1, 1)})
    with pytest.raises(ModelError, match="missing bounds for x1"):
        sector_model(_toy({"dx1": "x2", "dx2": "-a*sin(x1) + u"}), {"x2": (-1, 1)})
    # a plant without equations (a T-S model used as the plant) has no SDC form to work from
    from fuzzysmc.plants._ts_plant import TSPlant

    ts = TSPlant(load_config(ROOT / "examples" / "paper.toml").model)
    with pytest.raises(ModelError, match="equations"):
        sector_model(ts, REGION)
    # the built-in cart-pendulum is written as equations: it has one
    built_in = sector_model(load_config(ROOT / "examples" / "paper.toml").plant, REGION)
    assert built_in.check.exact


def test_toy_model_exact_and_input_entry(tmp_path):
    plant = _toy({"dx1": "x2", "dx2": "-a*sin(x1) - x2 + (1 + 0.5*cos(x1))*u"})
    sm = sector_model(plant, {"x1": (-2.0, 2.0)})
    assert [e[:3] for p in sm.premises for e in p.entries] == [("A", 1, 0), ("B", 1, 0)]
    assert sm.model.r == 4 and sm.check.exact


def test_cli_model_reports_the_sector_model(capsys):
    assert main(["model", str(SECTOR_TOML)]) == 0
    out = capsys.readouterr().out
    assert "4 rules" in out and "NOT exact" in out and "fixed at" in out
    assert main(["model", str(SECTOR_TOML), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["r"] == 4 and data["sector"]["check"]["samples"] == 4096


@pytest.mark.parametrize("old, new, key, words", [
    ("x2 = [-3, 3] }", "x2 = [3, -3] }", "model.region.x2", "lo < hi"),
    ("x2 = [-3, 3] }", "x9 = [-3, 3] }", "model.region.x9", "not a state"),
    ("max_premises = 2 ", "max_premises = -1 ", "model.max_premises", ">= 0, got -1"),
    ("max_premises = 2 ", "max_premises = 2.5 ", "model.max_premises", "integer"),
    ("max_premises = 2 ", "max_premises = 2\nsamples = 8 ", "model.samples", ">= 16"),
    ('x2 = [-3, 3] }', '"ｘ2" = [-3, 3] }', None, None),  # NFKC: the fullwidth name is x2
    ('region = { x1 = ["-pi/3", "pi/3"], x2 = [-3, 3] }', 'region = { x1 = ["-pi/3", "pi/3"] }',
     "model", "missing bounds for x2"),
])
def test_cli_bad_sector_input(tmp_path, capsys, old, new, key, words):
    text = SECTOR_TOML.read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new))
    if key is None:  # accepted
        assert main(["model", str(bad)]) == 0
        return
    assert main(["model", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert f"'{key}'" in err and words in err and len(err.splitlines()) == 1 and str(bad) in err


def test_sector_loop_engine_equals_reference_and_converges():
    from fuzzysmc.design import design_surface
    from fuzzysmc.sim import simulate, smc_controller
    from fuzzysmc.sim._numpy_loop import simulate_reference

    cfg = load_config(SECTOR_TOML)
    res = design_surface(cfg.model, cfg.design)
    assert res.verdict == "certified"
    spec = smc_controller(cfg.model, res, cfg.controller)
    short = replace(cfg.simulation, horizon=300 * cfg.simulation.step, record_every=1)
    fast = simulate(cfg.plant, spec, short, cfg.disturbance)
    ref = simulate_reference(cfg.plant, spec, short, cfg.disturbance)
    assert np.max(np.abs(fast.x - ref["x"])) < 1e-11 * (1 + np.max(np.abs(ref["x"])))
    assert np.max(np.abs(fast.h - ref["h"])) < 1e-12
    # the whole scenario on the nonlinear plant (the model is reduced, the plant is not)
    full = simulate(cfg.plant, spec, cfg.simulation, cfg.disturbance)
    assert full.status == "completed"
    assert full.metrics["final_state_norm"] < 2e-2
    assert full.metrics["reaching_time"] < 2.0
