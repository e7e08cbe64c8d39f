import numpy as np
import pytest

from conftest import ROOT
from fuzzysmc.cli import main
from fuzzysmc.config import load_config

EQ_TOML = ROOT / "examples" / "cart_pendulum_equations.toml"


@pytest.fixture(scope="module")
def both():
    return load_config(ROOT / "examples" / "paper.toml"), load_config(EQ_TOML)


def test_symbolic_plant_gives_builtin_model(both):
    a, b = both
    assert np.max(np.abs(a.model.A - b.model.A)) < 1e-12
    assert np.max(np.abs(a.model.B - b.model.B)) < 1e-12
    rng = np.random.default_rng(0)
    for _ in range(10):
        x, u, d = rng.uniform(-1.5, 1.5, 4), rng.normal(size=1), rng.normal(size=1)
        assert np.allclose(a.plant.f(0, x, u, d), b.plant.f(0, x, u, d), rtol=1e-13, atol=1e-12)
        Ja, Jb = a.plant.jacobian(x, u), b.plant.jacobian(x, u)
        assert np.allclose(Ja[0], Jb[0], atol=1e-11) and np.allclose(Ja[1], Jb[1], atol=1e-12)
        Sa, Sb = a.plant.sdc(x), b.plant.sdc(x)
        assert np.allclose(Sa[0], Sb[0], atol=1e-12) and np.allclose(Sa[1], Sb[1], atol=1e-12)
    # the same equations give the same C
    assert a.plant.c_source() == b.plant.c_source()


def test_symbolic_plant_same_trajectory(both):
    from fuzzysmc.design import design_surface
    from fuzzysmc.sim import simulate, smc_controller

    a, b = both
    res = design_surface(a.model, a.design)  # one design: the LMI solver is not bit-stable under 1e-15
    ra = simulate(a.plant, smc_controller(a.model, res, a.controller), a.simulation, a.disturbance)
    rb = simulate(b.plant, smc_controller(b.model, res, a.controller), a.simulation, a.disturbance)
    assert ra.status == rb.status == "completed"
    assert np.max(np.abs(ra.x - rb.x)) < 1e-9


def test_perturbed_equation_plant(both):
    _, b = both
    p2 = b.plant.with_params(m=0.3)
    assert p2.params.m == 0.3 and p2.param_vector()[1] == 0.3
    x = np.array([0.2, 0.0, 0.0, 0.0])
    assert not np.allclose(p2.f(0, x, [0.0], [0.0]), b.plant.f(0, x, [0.0], [0.0]))


BAD = [
    ("unknown symbol", 'dx1 = "x2"', 'dx1 = "x2 + q"', "plant.equations.dx1", "unknown symbol 'q'"),
    ("syntax error", 'dx3 = "x4"', 'dx3 = "x4 +* 2"', "plant.equations.dx3", "syntax error"),
    ("zero division", 'dx3 = "x4"', 'dx3 = "x4 / (x1 - x1)"', "plant.equations.dx3", "division"),
    ("missing equation", 'dx3 = "x4"\n', "", "plant.equations", "one equation per state"),
    ("python code", 'dx1 = "x2"', 'dx1 = "__import__(\'os\').getcwd()"', "plant.equations.dx1",
     "unsupported syntax"),
    ("attribute", 'dx1 = "x2"', 'dx1 = "x2.real"', "plant.equations.dx1", "unsupported syntax"),
]


@pytest.mark.parametrize("label,old,new,key,needle", BAD, ids=[b[0] for b in BAD])
def test_bad_equations_exit_2(tmp_path, capsys, label, old, new, key, needle):
    text = EQ_TOML.read_text()
    assert old in text
    f = tmp_path / "bad.toml"
    f.write_text(text.replace(old, new, 1))
    code = main(["model", str(f)])
    err = capsys.readouterr().err
    assert code == 2 and key in err and needle in err and err.count("\n") == 1


def test_equation_model_cli(capsys):
    import json

    assert main(["model", str(EQ_TOML), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["n"], data["m"], data["r"]) == (4, 1, 2)


def _engine_matches_reference(a: str, b: str, accel: str) -> None:
    """A one-rule second-order equation plant (states a, b; a' = b, b' = accel) under a
    feedback law: the compiled loop runs and agrees with the NumPy reference."""
    from fuzzysmc.config import config_from_dict
    from fuzzysmc.sim._engine import feedback_controller, simulate
    from fuzzysmc.sim._numpy_loop import simulate_reference

    raw = {"plant": {"type": "equations", "states": [a, b], "inputs": ["v"],
                     "params": {"k": 2.0}, "equations": {f"d{a}": b, f"d{b}": accel}},
           "model": {"source": "jacobian", "premises": [a], "rules": [
               {"point": [0, 0], "memberships": [{"type": "gaussmf", "params": [1, 0]}]}]},
           "simulation": {"x0": [0.1, 0], "horizon": 0.05, "step": 1e-3, "record_every": 1}}
    cfg = config_from_dict(raw)
    spec = feedback_controller(cfg.model, np.array([[1.0, 0.5]]))
    res = simulate(cfg.plant, spec, cfg.simulation)
    ref = simulate_reference(cfg.plant, spec, cfg.simulation)
    assert res.status == "completed"
    assert np.max(np.abs(res.x - ref["x"])) < 1e-13


@pytest.mark.parametrize("names", [["x", "p"], ["out", "d"], ["t", "math"], ["d__0", "u"],
                                   ["ｘ1", "x2"], ["int", "return_"]])
def test_any_user_names_compile(names):
    # the generated C never uses the config's names: every identifier works (the fullwidth
    # 'ｘ1' is read as 'x1', as Python reads identifiers)
    a, b = names
    _engine_matches_reference(a, b, f"-k*sin({a}) - {b} + v")


@pytest.mark.parametrize("states, key, words", [
    (["x1", "ｘ1"], "plant", "declared twice"),
    (["x1", "lambda"], "plant.states[1]", "not a valid name"),
    (["x1", "sin"], "plant.states[1]", "reserved"),
    (["x1", 3], "plant.states[1]", "expected a name"),
])
def test_bad_names_exit_2(tmp_path, capsys, states, key, words):
    import json as _json

    text = EQ_TOML.read_text().replace('states = ["x1", "x2", "x3", "x4"]',
                                       f"states = {_json.dumps(states, ensure_ascii=False)}")
    text = text.replace('units = ["rad", "rad/s", "m", "m/s"]\n', "")
    bad = tmp_path / "bad.toml"
    bad.write_text(text, encoding="utf-8")
    assert main(["model", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert f"'{key}'" in err and words in err and len(err.splitlines()) == 1


def test_constants_in_equations_compile_as_c99():
    """pi, exp(1) and sqrt(2) in the equations: sympy prints them as M_PI, M_E, M_SQRT2 by default,
    which glibc's math.h does not define under -std=c99; they are printed as literals, and the
    compiled loop agrees with the NumPy reference."""
    import sympy as sp

    from fuzzysmc._ccode import c_expr

    assert "M_" not in c_expr(sp.pi * sp.Symbol("y") + sp.E + sp.sqrt(2), {})
    _engine_matches_reference("a", "b", "-k*sin(a + pi) / exp(1) - sqrt(2)*b + v")
