import json

import pytest

from conftest import PAPER_A1, PAPER_TOML
from fuzzysmc.cli import main

MATRICES = """
[model]
source = "matrices"
premises = ["x1"]
[[model.rules]]
name = "a"
A = [[0, 1], [-1, -1]]
B = [[0], [1]]
memberships = [{ type = "sigmf", params = [2, 0] }]
[[model.rules]]
name = "b"
A = [[0, 1], [-2, -1]]
B = [[0], [2]]
memberships = [{ type = "complement", rule = "a" }]
"""


def run_cli(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_model_json_prints_paper_matrices(capsys):
    code, out, _ = run_cli(capsys, "model", str(PAPER_TOML), "--json")
    assert code == 0
    data = json.loads(out)
    assert (data["n"], data["m"], data["r"]) == (4, 1, 2)
    import numpy as np

    # Reference: paper Section 4, A1.
    assert np.max(np.abs(np.array(data["rules"][0]["A"]) - PAPER_A1)) < 1e-4


def test_model_table(capsys):
    code, out, _ = run_cli(capsys, "model", str(PAPER_TOML))
    assert code == 0 and "rule 2 (tilted)" in out and "largest difference" in out


def test_matrices_model(tmp_path, capsys):
    f = tmp_path / "m.toml"
    f.write_text(MATRICES)
    code, out, _ = run_cli(capsys, "model", str(f), "--json")
    assert code == 0 and json.loads(out)["rules"][1]["B"] == [[0.0], [2.0]]


BAD = [
    ("unknown key", MATRICES.replace('name = "a"', 'name = "a"\ncolour = 1'),
     "model.rules[0].colour"),
    ("wrong matrix shape", MATRICES.replace("A = [[0, 1], [-1, -1]]", "A = [[0, 1, 2], [-1, -1, 0]]"),
     "expected shape (2, 2)"),
    ("B width differs from the first rule's", MATRICES.replace("B = [[0], [2]]", "B = [[0, 1], [2, 0]]"),
     "model.rules[1].B': expected shape (2, 1) (n and m are set by model.rules[0]), got (2, 2)"),
    ("non-numeric entry", MATRICES.replace("[-2, -1]", '[-2, "abc"]'), "model.rules[1].A[1][1]"),
    ("nan entry", MATRICES.replace("[-2, -1]", "[-2, nan]"), "finite"),
    ("inf entry", MATRICES.replace("[-2, -1]", "[-2, inf]"), "finite"),
    ("unknown membership type", MATRICES.replace('"sigmf"', '"zigzag"'), "unknown membership type"),
    ("premise out of range", MATRICES.replace('premises = ["x1"]', 'premises = ["x7"]'),
     "model.premises[0]"),
    ("missing section", "[design]\nmethod = 'paper'\n", "missing section [model]"),
    ("unknown section", MATRICES + "\n[extras]\na = 1\n", "unknown section"),
    ("bad toml", "[model\n", "not valid TOML"),
    ("wrong parameter count", MATRICES.replace("params = [2, 0]", "params = [2]"),
     "sigmf takes 2 parameters"),
    ("unknown option value", MATRICES + "\n[design]\nmethod = 'magic'\n", "design.method"),
]


@pytest.mark.parametrize("label,text,needle", BAD, ids=[b[0] for b in BAD])
def test_bad_config_exits_2_with_one_line(tmp_path, capsys, label, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    code, out, err = run_cli(capsys, "model", str(f))
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1  # an exception escaping main() would fail the test itself
    assert str(f) in err and needle in err


def test_unreadable_file(tmp_path, capsys):
    code, _, err = run_cli(capsys, "model", str(tmp_path / "missing.toml"))
    assert code == 2 and "missing.toml" in err and "no such file" in err


def test_bad_simulation_values(tmp_path, capsys):
    text = PAPER_TOML.read_text()
    for old, new, needle in (
        ("step = 1e-4", "step = -1", "simulation.step"),
        ("horizon = 10.0", "horizon = 0", "simulation.horizon"),
        ('x0 = ["pi/3", 0, "pi/5", 0]', "x0 = [1, 2]", "simulation.x0"),
        ('switching = "sign"', 'switching = "bang"', "controller.switching"),
        ('preset = "paper-input"', 'preset = "loud"', "simulation.disturbance.preset"),
    ):
        f = tmp_path / "s.toml"
        f.write_text(text.replace(old, new))
        code, _, err = run_cli(capsys, "simulate", str(f), "--out", str(tmp_path / "o"))
        assert code == 2 and needle in err and err.count("\n") == 1, (old, err)
    assert not (tmp_path / "o").exists()


def test_missing_solver_names_pip_package(capsys):
    code, _, err = run_cli(capsys, "design", str(PAPER_TOML), "--solver", "mosek")
    import cvxpy as cp

    if "MOSEK" in cp.installed_solvers():
        pytest.skip("MOSEK installed")
    assert code == 2 and "pip install mosek" in err
