"""«guarantee»: certified regions of attraction (docs/theory.md section 7), tried as a
counterexample search would: initial states sampled inside every certified set (on its
boundary, the hardest, and inside) are simulated on what the set holds for (the plant, or the
T-S model), and every run must converge without leaving the region, without saturating and,
for the sliding-mode loop, without leaving the outer level set the proof keeps it in. Sets
that must not exist are refused with the reason.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from conftest import PAPER_TOML, ROOT
from fuzzysmc.analysis import build_controllers, certified_sets
from fuzzysmc.config import config_from_dict, load_config
from fuzzysmc.design import design_surface
from fuzzysmc.guarantee import no_roa, smc_roa
from fuzzysmc.plants import TSPlant
from fuzzysmc.sim import Disturbance, prepare, run

# a system of our own: two states, x1' = x2 in both rules (exact C'x), B_i differ 2x, its own
# plant (matrices only, so the sets hold for the plant), an actuator limit that binds
OWN = {
    "model": {
        "source": "matrices", "premises": ["x1"], "region": {"x1": [-1.0, 1.0]},
        "rules": [
            {"name": "a", "A": [[0, 1], [2, -1]], "B": [[0], [1]],
             "memberships": [{"type": "sigmf", "params": [4, 0]}]},
            {"name": "b", "A": [[0, 1], [3, -1]], "B": [[0], [2]],
             "memberships": [{"type": "complement", "rule": "a"}]},
        ]},
    "controller": {"epsilon": 0.5, "umax": 1.5},
    "simulation": {"x0": [0.2, 0.0], "horizon": 8.0, "step": 1e-3},
    "simulation.disturbance": None,
}


def _own_config(**controller):
    raw = {k: v for k, v in OWN.items() if "." not in k}
    raw["controller"] = {**OWN["controller"], **controller}
    raw["simulation"] = {**OWN["simulation"],
                         "disturbance": {"sinusoids": [{"amplitude": 0.2, "omega": 3.0}]}}
    return config_from_dict(raw, path="own.toml")


def _boundary_and_inside(roa, count: int, seed: int) -> np.ndarray:
    """x0 on the boundary of the certified ellipsoid (scaled by 0.999) and inside it."""
    rng = np.random.default_rng(seed)
    n = roa.P.shape[0]
    w, V = np.linalg.eigh(roa.P)
    inv_sqrt = (V / np.sqrt(w)) @ V.T
    dirs = rng.standard_normal((count, n))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    radius = np.where(np.arange(count) < count // 2, 0.999, rng.random(count) ** (1 / n))
    x0 = (dirs * radius[:, None] * math.sqrt(roa.level)) @ inv_sqrt.T
    # the axis points too: the largest certified |x_i(0)|
    axes = np.diag(0.999 * np.array(roa.axis_max))
    return np.vstack([x0, axes, -axes])


def _plant_of(cfg, roa):
    """What the set holds for; a sector model is simulated on its plant, which it equals on
    the region (a stronger test than the claim; TSPlant refuses a sector model)."""
    if cfg.plant is not None and (roa.holds_for == "plant" or cfg.model.premise_map is not None):
        return cfg.plant
    return TSPlant(cfg.model)


def _try_to_break(cfg, name, spec, roa, *, count, seed, horizon=None, disturbances=None):
    """Every sampled x0 must converge inside the region, unsaturated (and, for the SMC, inside
    the proof's outer level set); returns the number of runs."""
    sim = replace(cfg.simulation, horizon=horizon or cfg.simulation.horizon, record_every=1)
    plant = _plant_of(cfg, roa)
    runs = 0
    outer = roa.description.get("outer_level", roa.level)
    for dist in disturbances or [cfg.disturbance]:
        loop = prepare(plant, spec, sim, dist, x0=np.zeros(cfg.model.n))
        for x0 in _boundary_and_inside(roa, count, seed):
            assert roa.contains(x0[None])[0]
            res = run(loop, x0=x0)
            where = f"{name}: x0 = {x0.tolist()}"
            assert res.status == "completed", f"{where}: {res.message}"
            assert not res.metrics["left_region"], where
            assert res.metrics["saturated_fraction"] == 0.0, where
            V = np.einsum("ij,jk,ik->i", res.x, roa.P, res.x)
            assert V.max() <= outer * (1 + 1e-6), f"{where}: max V {V.max()} > {outer}"
            if "reaching_time_max" in roa.description:  # SMC: V may grow while reaching
                assert V[-1] < 0.5 * V[0] or np.linalg.norm(res.x[-1]) < 1e-3, \
                    f"{where}: V {V[0]} -> {V[-1]}"
            else:  # a Lyapunov level set: V decreases all along (RK4 rounding allowed)
                assert np.all(np.diff(V) <= 1e-9 * V[0]) and V[-1] < V[0], where
            if "reaching_time_max" in roa.description:
                S = np.max(np.abs(res.S), axis=1)
                t_hit = res.t[np.argmax(S <= 2e-2)] if np.any(S <= 2e-2) else np.inf
                assert t_hit <= roa.description["reaching_time_max"] + 5 * sim.step, where
            runs += 1
    return runs


def _sets(cfg):
    specs, designs, _ = build_controllers(cfg, cfg.compare, allow_uncertified=True)
    return specs, designs, certified_sets(cfg, designs, specs, cfg.compare)


def _step(amplitude: float) -> Disturbance:
    return Disturbance(steps=np.array([[0.0, 0.0, amplitude]]), label=f"step {amplitude:g}")


@pytest.fixture(scope="module")
def paper_sets():
    cfg = load_config(PAPER_TOML)
    return cfg, *_sets(cfg)


def test_the_paper_sets_are_certified_and_survive_sampling(paper_sets):
    cfg, specs, designs, sets = paper_sets
    assert sets["adaptive_smc"].certified and sets["adaptive_smc"].holds_for == "model"
    assert sets["pdc"].certified and sets["lqr"].certified
    assert not sets["identical_b_smc"].certified  # a design of another model
    D = cfg.disturbance_bound()[0]
    runs = 0
    for name in ("adaptive_smc", "fixed_gain_smc", "pdc", "lqr"):
        roa = sets[name]
        assert roa.certified, (name, roa.reason)
        smc = name.endswith("smc")
        runs += _try_to_break(cfg, name, specs[name], roa, count=8, seed=1, horizon=4.0,
                              disturbances=[cfg.disturbance, _step(D), _step(-D)] if smc
                              else [Disturbance()])
    assert runs >= 4 * 16


def test_maglev_pdc_set_with_the_actuator_limit():
    """Khalil's magnetic levitation (sector model, umax = 39.24 binds the PDC set). The
    sector bounds are found by optimisation, not proved, so the set holds for the T-S model,
    with the modelling error next to it."""
    cfg = load_config(ROOT / "examples" / "maglev.toml")
    specs, designs, sets = _sets(cfg)
    roa = sets["pdc"]
    assert roa.certified and roa.holds_for == "model" and "actuator" in roa.reason
    assert "not a proof" in roa.description["modelling_error"]["kind"]
    assert _try_to_break(cfg, "pdc", specs["pdc"], roa, count=12, seed=2, horizon=2.0,
                         disturbances=[Disturbance()]) == 12 + 2 * cfg.model.n
    # its SMC uses a boundary layer: no convergence argument, and it says so
    assert not sets["adaptive_smc"].certified and "sgn" in sets["adaptive_smc"].reason


def test_two_link_robot_sets(tmp_path):
    """m = 2, three rules with trapezoid/triangle grades (a jump far outside the region)."""
    cfg = load_config(ROOT / "examples" / "two_link.toml")
    specs, designs, sets = _sets(cfg)
    for name in ("adaptive_smc", "pdc"):
        assert sets[name].certified, sets[name].reason
        nominal = [Disturbance()] if name == "pdc" else None  # the PDC argument is nominal
        assert _try_to_break(cfg, name, specs[name], sets[name], count=6, seed=3,
                             horizon=3.0, disturbances=nominal) == 6 + 2 * cfg.model.n


def test_own_system_with_a_binding_actuator_limit():
    cfg = _own_config()
    design = design_surface(cfg.model, cfg.design)
    D = cfg.disturbance_bound()[0]
    assert pytest.approx(0.2) == D
    roa = smc_roa(cfg.model, design, cfg.controller, disturbance_bound=D, holds_for="plant")
    free = smc_roa(cfg.model, design, replace(cfg.controller, umax=math.inf),
                   disturbance_bound=D, holds_for="plant")
    assert roa.certified and free.certified
    assert "actuator" in roa.reason and roa.level < free.level  # the limit binds
    assert roa.description["u_bound"] <= 1.5
    from fuzzysmc.sim import smc_controller

    spec = smc_controller(cfg.model, design, cfg.controller)
    assert _try_to_break(cfg, "own", spec, roa, count=16, seed=4, horizon=6.0,
                         disturbances=[cfg.disturbance, _step(D), _step(-D)]) == 3 * 20


def test_sets_that_must_not_exist_are_refused():
    cfg = _own_config()
    design = design_surface(cfg.model, cfg.design)
    ctrl = cfg.controller
    # the switching gain does not dominate the disturbance
    r = smc_roa(cfg.model, design, ctrl, disturbance_bound=0.5, holds_for="plant")
    assert not r.certified and "epsilon" in r.reason and r.to_dict()["level"] is None
    # an actuator limit below what the switching term alone needs at x = 0
    r = smc_roa(cfg.model, design, replace(ctrl, umax=0.4), disturbance_bound=0.0,
                holds_for="plant")
    assert not r.certified and "actuator" in r.reason
    # a region that does not contain the equilibrium
    shifted = replace(cfg.model, region=((0, 0.1, 1.0),))
    r = smc_roa(shifted, design, ctrl, disturbance_bound=0.0, holds_for="plant")
    assert not r.certified and "not inside" in r.reason
    # what the argument does not cover
    for change, words in (({"switching": "sat"}, "sgn"), ({"cdot": "none"}, "cdot"),
                          ({"sample_period": 1e-3}, "continuous")):
        r = smc_roa(cfg.model, design, replace(ctrl, **change), disturbance_bound=0.0,
                    holds_for="plant")
        assert not r.certified and words in r.reason
    assert no_roa("x").to_dict()["certified"] is False


def test_the_set_is_not_a_sample_it_shrinks_with_the_disturbance():
    """The closed form responds to its assumptions: a larger D lowers eta and the level."""
    cfg = _own_config(umax=math.inf)
    design = design_surface(cfg.model, cfg.design)
    levels = [smc_roa(cfg.model, design, cfg.controller, disturbance_bound=D,
                      holds_for="plant").level for D in (0.0, 0.2, 0.4)]
    assert levels[0] > levels[1] > levels[2] > 0


def test_the_roa_objective_beats_the_margin_design_where_the_actuator_binds():
    """Maglev's PDC baseline with |u| <= 39.24 (compare.umax): the margin design's set is
    limited by the actuator; objective = "roa" (docs/theory.md 7.4) certifies a larger one,
    still a proof, and the sampled runs from it converge on the plant unsaturated."""
    cfg = load_config(ROOT / "examples" / "maglev.toml")
    volumes, sets = {}, {}
    for objective in ("margin", "roa"):
        c = replace(cfg, design=replace(cfg.design, objective=objective))
        specs, designs, sets[objective] = _sets(c)
        roa = sets[objective]["pdc"]
        assert roa.certified and "actuator" in roa.reason
        assert designs["pdc"].design.certified
        volumes[objective] = roa.level ** (cfg.model.n / 2) / math.sqrt(np.linalg.det(roa.P))
    assert volumes["roa"] > 100 * volumes["margin"]
    assert sets["roa"]["pdc"].axis_max[0] > 10 * sets["margin"]["pdc"].axis_max[0]
    assert sets["roa"]["pdc"].level == pytest.approx(1.0, rel=1e-3)
    assert _try_to_break(replace(cfg, design=replace(cfg.design, objective="roa")), "pdc",
                         specs["pdc"], sets["roa"]["pdc"], count=10, seed=5, horizon=2.0,
                         disturbances=[Disturbance()]) == 10 + 2 * cfg.model.n


def test_what_a_review_found_stays_fixed():
    """An initial gain above rho_max (the engine projects it at once, the proof credited it:
    a certified set whose runs left it) is refused; a decreasing linear grade has its slope
    (it was taken as 0, so h' was taken as 0); roa_umax does not restrict the surface's
    Finsler multipliers."""
    from fuzzysmc.control import ControllerOptions
    from fuzzysmc.errors import InputError
    from fuzzysmc.fuzzy import Linear

    with pytest.raises(InputError, match="rho_max"):
        ControllerOptions(rho0=(2.0, 0.0), rho_max=0.1)
    z = np.linspace(-1, 1, 20001)
    for lo, hi in ((1.2, -0.1), (-0.1, 1.2), (-3.0, 3.0)):
        g = Linear(lo, hi)
        true = float(np.max(np.abs(np.gradient(g.value(z), z))))
        assert g.slope(-1.0, 1.0) >= true * (1 - 1e-6) > 0
    cfg = _own_config()
    base = design_surface(cfg.model, replace(cfg.design, objective="roa"))
    tight = design_surface(cfg.model, replace(cfg.design, objective="roa", roa_umax=0.1))
    assert np.allclose(base.X, tight.X, rtol=1e-6, atol=1e-9)
