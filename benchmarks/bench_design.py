"""Design benchmark: build vs solve time for (r, n, m) = (2,4,1), (16,8,2), (32,10,2).

Run: .venv/bin/python benchmarks/bench_design.py [--json] [--repeats N]
Median of N runs; "construction" = our NumPy coefficients + cvxpy expression building +
cvxpy compilation (solve wall time minus the solver's own time).
"""

from __future__ import annotations

import argparse
import json
import statistics

import numpy as np

from fuzzysmc.design import DesignOptions, design_corrected
from fuzzysmc.fuzzy import Gaussian, TSModel


def random_model(r: int, n: int, m: int, seed: int = 0) -> TSModel:
    rng = np.random.default_rng(seed)
    A0, B0 = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    A = np.array([A0 + 0.01 * rng.normal(size=(n, n)) for _ in range(r)])
    B = np.array([B0 + 0.01 * rng.normal(size=(n, m)) for _ in range(r)])
    grades = tuple((Gaussian(1.0, c),) for c in np.linspace(-2, 2, r))
    return TSModel(A, B, (0,), grades)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    rows = []
    for r, n, m in ((2, 4, 1), (16, 8, 2), (32, 10, 2)):
        model = random_model(r, n, m)
        opts = DesignOptions(grid_resolution=4)
        build, solve, verdicts = [], [], []
        for _ in range(args.repeats):
            res = design_corrected(model, opts)
            build.append(res.timings["build_s"] + res.timings["compile_s"])
            solve.append(res.timings["solver_s"])
            verdicts.append(res.verdict)
        b, s = statistics.median(build), statistics.median(solve)
        rows.append({"r": r, "n": n, "m": m, "n_lmis": res.timings["n_lmis"],
                     "construction_s": b, "solver_s": s, "construction_over_solver": b / s,
                     "verdict": verdicts[-1]})
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for row in rows:
            print(f"(r, n, m) = ({row['r']}, {row['n']}, {row['m']}): {row['n_lmis']} LMIs, "
                  f"construction {row['construction_s']:.3f} s, solver {row['solver_s']:.3f} s, "
                  f"ratio {row['construction_over_solver']:.2f}, {row['verdict']}")


if __name__ == "__main__":
    main()
