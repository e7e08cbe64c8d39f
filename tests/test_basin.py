"""«guarantee»: ``fuzzysmc basin``, the empirical basin on a slice with the certified set over
it. Small grids and horizons keep each test to seconds; the figures of the README come from
benchmarks/bench_basin.py."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import PAPER_TOML
from fuzzysmc.campaign import OUTCOMES, slice_ellipse
from fuzzysmc.cli import main

OWN = """
[model]
source = "matrices"
premises = ["x1"]
region = {{ x1 = [-1.0, 1.0] }}
[[model.rules]]
name = "a"
A = [[0, 1], [2, -1]]
B = [[0], [1]]
memberships = [{{ type = "sigmf", params = [4, 0] }}]
[[model.rules]]
name = "b"
A = [[0, 1], [3, -1]]
B = [[0], [2]]
memberships = [{{ type = "complement", rule = "a" }}]
[controller]
epsilon = 0.5
[simulation]
x0 = [0.2, 0.0]
horizon = 3.0
step = 1e-3
[guarantee]
grid = [{n}, {n}]
{extra}
"""


def _own(tmp_path, n=13, extra=""):
    path = tmp_path / "own.toml"
    path.write_text(OWN.format(n=n, extra=extra))
    return path


def _strict(text: str):
    return json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))


def test_basin_map_outputs_and_its_certified_cells_converge(tmp_path, capsys):
    out = tmp_path / "b"
    assert main(["basin", str(_own(tmp_path)), "--out", str(out),
                 "--controllers", "adaptive_smc,pdc", "--json"]) == 0
    brief = _strict(capsys.readouterr().out)
    assert brief["plane"] == ["x1", "x2"] and brief["grid"] == [13, 13]
    full = _strict((out / "basin.json").read_text())
    for name in ("adaptive_smc", "pdc"):
        e = full["controllers"][name]
        assert sum(e["counts"][o] for o in OUTCOMES) == 13 * 13
        assert e["roa"]["certified"] and e["roa"]["holds_for"] == "plant"
        assert e["certified_cells"] >= 1 and e["counterexamples"] == 0
        grid = np.array(e["grids"]["outcome"])
        assert grid.shape == (13, 13)
        # the cell at the origin converges, and the conservatism ratio is area / area
        assert OUTCOMES[grid[6, 6]] == "converged"
        cell = (2 / 12) * (2 / 12)
        assert e["empirical_area"] == pytest.approx(e["counts"]["converged"] * cell)
        assert e["conservatism_ratio"] == pytest.approx(e["certified_area"] / e["empirical_area"])
    rows = (out / "basin.csv").read_text().splitlines()
    assert rows[0].startswith("controller,x1,x2,outcome") and len(rows) == 1 + 2 * 169
    for name in ("basin.png", "basin.svg"):
        assert (out / name).stat().st_size > 1000


def test_slice_ellipse_area_in_closed_form():
    """The certified set's slice: with the other states 0 the area is pi c / sqrt(det P_pp);
    checked against counting a fine lattice (a test of the formula, not of a proof)."""
    rng = np.random.default_rng(0)
    M = rng.standard_normal((3, 3))
    P = M @ M.T + 3 * np.eye(3)
    others = np.array([0.0, 0.0, 0.2])
    centre, Q, q, area = slice_ellipse(P, 1.0, (0, 1), others)
    g = np.linspace(-2, 2, 801)
    A, B = np.meshgrid(g, g, indexing="ij")
    X = np.stack([A.ravel(), B.ravel(), np.full(A.size, 0.2)], axis=1)
    inside = np.einsum("ij,jk,ik->i", X, P, X) <= 1.0
    assert area == pytest.approx(inside.sum() * (g[1] - g[0]) ** 2, rel=2e-2)
    _, _, _, a0 = slice_ellipse(P, 1.0, (0, 1), np.zeros(3))
    assert a0 == pytest.approx(math.pi / math.sqrt(np.linalg.det(P[:2, :2])))


@pytest.mark.parametrize("argv, words", [
    (["--plane", "x1,x1"], "two different"),
    (["--plane", "x1,zz"], "not a state"),
    (["--grid", "10"], "NxM"),
    (["--grid", "1x5"], "from 2 to 1001"),
    (["--controllers", "nope"], "expected names"),
    (["--threads", "2", "--workers", "1"], "local executor"),
])
def test_basin_bad_arguments_exit_2_writing_nothing(tmp_path, capsys, argv, words):
    out = tmp_path / "b"
    code = main(["basin", str(_own(tmp_path)), "--out", str(out), *argv])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and words in err, err
    assert not out.exists()


def test_basin_on_a_dask_cluster_matches_threads(tmp_path, capsys):
    """The same cells on a local Dask cluster of 2 workers give the same outcomes."""
    cfg = _own(tmp_path, n=7)
    assert main(["basin", str(cfg), "--out", str(tmp_path / "t"), "--json"]) == 0
    capsys.readouterr()
    assert main(["basin", str(cfg), "--out", str(tmp_path / "d"), "--workers", "2",
                 "--json"]) == 0
    capsys.readouterr()
    a = json.loads((tmp_path / "t" / "basin.json").read_text())
    b = json.loads((tmp_path / "d" / "basin.json").read_text())
    assert a["controllers"]["adaptive_smc"]["grids"] == b["controllers"]["adaptive_smc"]["grids"]


def test_report_includes_the_certified_set_and_asked_for_the_basin(tmp_path, capsys):
    cfg = _own(tmp_path, n=9, extra="[report]\nbasin = true")
    out = tmp_path / "r"
    assert main(["report", str(cfg), "--out", str(out), "--quiet"]) == 0
    res = _strict((out / "results.json").read_text())
    roa = res["roa"]
    assert roa["certified"] and roa["holds_for"] == "plant" and roa["level"] > 0
    assert set(roa) >= {"statement", "holds_for", "level", "P", "semi_axes", "axis_max",
                        "assumptions", "certified"}
    assert res["basin"]["controllers"]["adaptive_smc"]["counterexamples"] == 0
    md = (out / "report.md").read_text()
    assert "## Certified region of attraction" in md and "basin.png" in md


def test_design_json_carries_roa_for_the_model_with_the_modelling_error(capsys):
    assert main(["design", str(PAPER_TOML), "--json"]) == 0
    roa = _strict(capsys.readouterr().out)["roa"]
    assert roa["certified"] and roa["holds_for"] == "model"
    err = roa["description"]["modelling_error"]
    assert "not a proof" in err["kind"] and err["max_relative"] > 0


def test_basin_refuses_controllers_it_cannot_run(tmp_path, capsys, monkeypatch):
    """An uncertified design is refused as every command refuses one (exit 1); a baseline that
    could not be designed is named (exit 2). Both paths were untested and broke: the first
    imported a name the sim package did not export, the second handed the failure on."""
    from fuzzysmc.analysis import _compare
    from fuzzysmc.errors import DesignError

    bad = tmp_path / "unstabilisable.toml"
    bad.write_text(OWN.format(n=5, extra="").replace("A = [[0, 1], [2, -1]]",
                                                     "A = [[1, 0], [0, 1]]")
                   .replace("A = [[0, 1], [3, -1]]", "A = [[1, 0], [0, 1]]"))
    assert main(["basin", str(bad), "--out", str(tmp_path / "u")]) == 1
    assert "refused" in capsys.readouterr().err and not (tmp_path / "u").exists()

    def no_riccati(*args, **kwargs):
        raise DesignError("LQR: Riccati equation has no stabilising solution (test)")

    monkeypatch.setattr(_compare, "lqr_gain", no_riccati)
    code = main(["basin", str(_own(tmp_path)), "--out", str(tmp_path / "l"),
                 "--controllers", "lqr"])
    err = capsys.readouterr().err
    assert code == 2 and "lqr could not be designed" in err and len(err.splitlines()) == 1
