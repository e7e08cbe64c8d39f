"""Simulation benchmark: the paper loop (RK4, step 1e-4, 10 s) through the general engine and
the NumPy reference loop, in the same run.

Run: .venv/bin/python benchmarks/bench_sim.py [--json] [--repeats N] [--ref-steps K]
Medians of N runs; compile time (first call) reported separately. The reference loop is
timed over K steps (it runs at tens of microseconds per step). ``engine_ns_per_step`` is the
config as is (the continuous law, evaluated at each of the four RK4 stages);
``engine_zoh_ns_per_step`` the same loop with the law held over each step
(``sample_period = step``, one evaluation per step).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import replace
from pathlib import Path

from fuzzysmc.config import load_config
from fuzzysmc.design import design_surface
from fuzzysmc.sim import smc_controller
from fuzzysmc.sim._engine import prepare, run
from fuzzysmc.sim._numpy_loop import simulate_reference

CONFIG = Path(__file__).resolve().parents[1] / "examples" / "paper.toml"
EQ_CONFIG = Path(__file__).resolve().parents[1] / "examples" / "cart_pendulum_equations.toml"


def _engine_ns(cfg, res, repeats: int, controller=None) -> tuple[float, float, float]:
    """(median ns/step, first-call seconds, median run seconds) of the config's loop."""
    spec = smc_controller(cfg.model, res, controller or cfg.controller)
    loop = prepare(cfg.plant, spec, cfg.simulation, cfg.disturbance)
    t0 = time.perf_counter()
    run(loop)
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(loop)
        times.append(time.perf_counter() - t0)
    median = statistics.median(times)
    return median / loop.n_steps * 1e9, first, median


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--ref-steps", type=int, default=2000)
    args = ap.parse_args()
    cfg = load_config(CONFIG)
    res = design_surface(cfg.model, cfg.design)
    spec = smc_controller(cfg.model, res, cfg.controller)
    engine, first, median_run = _engine_ns(cfg, res, args.repeats)
    ref_times = []
    for _ in range(max(1, args.repeats // 2)):
        t0 = time.perf_counter()
        simulate_reference(cfg.plant, spec, replace(cfg.simulation), cfg.disturbance,
                           n_steps=args.ref_steps)
        ref_times.append(time.perf_counter() - t0)
    reference = statistics.median(ref_times) / args.ref_steps * 1e9
    # the same loop with the plant given as equations (issue «general»: within 1.5x)
    eq_cfg = load_config(EQ_CONFIG)
    eq_ns, _, _ = _engine_ns(eq_cfg, res, args.repeats)
    # the law held over each step (sample_period = step): one law evaluation per step, not four
    zoh_ns, _, _ = _engine_ns(cfg, res, args.repeats,
                              replace(cfg.controller, sample_period=cfg.simulation.step))
    out = {
        "engine_ns_per_step": engine,
        "reference_ns_per_step": reference,
        "ratio": reference / engine,
        "steps": cfg.simulation.n_steps,
        "first_call_s": first,
        "first_call_minus_run_s": first - median_run,
        "equations_plant_ns_per_step": eq_ns,
        "equations_over_builtin": eq_ns / engine,
        "engine_zoh_ns_per_step": zoh_ns,
        "zoh_over_continuous": zoh_ns / engine,
    }
    print(json.dumps(out) if args.json else "\n".join(f"{k}: {v:.4g}" for k, v in out.items()))


if __name__ == "__main__":
    main()
