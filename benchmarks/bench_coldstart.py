"""Cold-start benchmark: seconds from a loop structure never seen before to its first step.

Run: .venv/bin/python benchmarks/bench_coldstart.py [--json] [--repeats N]

Each structure is measured in a fresh process with an empty cache (``FUZZYSMC_CACHE`` points
to a new temporary folder): the time of ``prepare`` (code generation
and compilation of the closed loop) plus a run of 10 steps, with the config loaded and the
controller built beforehand (outside the timing). Structures:

* ``paper``: the paper loop (examples/paper.toml);
* ``equations2``: a two-state pendulum given as equations (a plant structure of its own);
* ``sector8``: the cart-pendulum sector model reduced to 3 premises (8 rules);
* ``ts32``: a random T-S model as the plant, r = 32, n = 10, m = 2.

The surface matrices are G = W = I (any surface: only the structure matters here), so no LMI is
solved. Medians of N fresh processes.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STRUCTURES = ("paper", "equations2", "sector8", "ts32")

EQUATIONS2 = """
[plant]
type = "equations"
states = ["th", "om"]
inputs = ["u"]
[plant.params]
g = 9.8
m = 2.0
M = 8.0
l = 0.5
[plant.define]
a = "1/(m + M)"
[plant.equations]
dth = "om"
dom = "(g*sin(th) - a*m*l*om**2*sin(2*th)/2 - a*cos(th)*u) / (4*l/3 - a*m*l*cos(th)**2)"
[model]
source = "sdc"
premises = ["th"]
[[model.rules]]
name = "upright"
point = [0, 0]
memberships = [{ type = "gaussmf", params = [0.6, 0] }]
[[model.rules]]
name = "tilted"
point = [1.2, 0]
memberships = [{ type = "complement", rule = "upright" }]
[controller]
cdot = "exact"
[simulation]
x0 = [0.5, 0]
"""


def _child(name: str) -> float:
    import numpy as np

    from fuzzysmc.config import load_config
    from fuzzysmc.sim import SimulationOptions
    from fuzzysmc.sim._engine import ControllerSpec, prepare, run

    if name == "paper":
        cfg = load_config(ROOT / "examples" / "paper.toml")
        plant, model, ctrl = cfg.plant, cfg.model, cfg.controller
        x0 = cfg.simulation.x0
    elif name == "equations2":
        path = Path(tempfile.mkdtemp()) / "eq2.toml"
        path.write_text(EQUATIONS2)
        cfg = load_config(path)
        plant, model, ctrl, x0 = cfg.plant, cfg.model, cfg.controller, cfg.simulation.x0
    elif name == "sector8":
        text = (ROOT / "examples" / "cart_pendulum_sector.toml").read_text()
        path = Path(tempfile.mkdtemp()) / "sector8.toml"
        path.write_text(text.replace("max_premises = 2", "max_premises = 3"))
        cfg = load_config(path)
        plant, model, ctrl, x0 = cfg.plant, cfg.model, cfg.controller, cfg.simulation.x0
    else:
        from fuzzysmc.control import ControllerOptions
        from fuzzysmc.fuzzy import Gaussian, TSModel

        rng = np.random.default_rng(0)
        r, n, m = 32, 10, 2
        A = rng.normal(size=(r, n, n))
        B = rng.normal(size=(r, n, m)) + 3.0
        grades = tuple((Gaussian(1.0, float(c)),) for c in np.linspace(-2, 2, r))
        model = TSModel(A, B, (0,), grades)
        plant, ctrl, x0 = None, ControllerOptions(cdot="none"), (0.1,) * n
    n = model.n
    eye = np.eye(n)
    spec = ControllerSpec("smc", model, eye, eye, np.zeros((model.r, model.m, n)), ctrl, "bench")
    sim = replace(SimulationOptions(x0=tuple(x0)), horizon=10 * 1e-4, step=1e-4)
    t0 = time.perf_counter()
    loop = prepare(plant, spec, sim)
    run(loop)
    return time.perf_counter() - t0


def _measure(name: str) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, FUZZYSMC_CACHE=os.path.join(tmp, "fz"))
        out = subprocess.run([sys.executable, __file__, "--child", name], env=env, check=True,
                             capture_output=True, text=True)
        return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--only", nargs="*", default=list(STRUCTURES))
    args = ap.parse_args()
    if args.child:
        print(_child(args.child))
        return
    rows = []
    for name in args.only:
        times = [_measure(name) for _ in range(args.repeats)]
        rows.append({"structure": name, "seconds_to_first_step": statistics.median(times),
                     "runs": times})
    if args.json:
        print(json.dumps(rows, indent=2, allow_nan=False))
    else:
        for row in rows:
            print(f"{row['structure']:<12} {row['seconds_to_first_step']:.2f} s to the first step "
                  f"(median of {len(row['runs'])} cold processes)")


if __name__ == "__main__":
    main()
