"""Campaign benchmark: run-steps per second for 1,000 runs of the paper loop (adaptive SMC, RK4,
step 1e-3, 10 s) of examples/paper.toml's [campaign], on this machine's cores.

Run: .venv/bin/python benchmarks/bench_campaign.py [--json] [--runs N] [--repeats K]

Figures (medians of K campaigns, each into a fresh directory):

* ``single_thread``: the default executor limited to one thread (the reference of the ratios);
* ``local``: the default executor (one thread per core; the kernel releases the GIL);
* ``dask_local``: ``--workers <cores>`` (a local Dask cluster of single-threaded processes),
  with the start-up (cluster, kernels loaded on every worker) reported separately;
* ``local_zoh``: the default executor with the law held over each step
  (``sample_period = step``: one law evaluation per step instead of four).

run-steps/s = integration steps of every run / time from the first task to the last chunk
written (chunks, manifest and progress included; the design, kernel loading and the summary
excluded and reported). Target (issue «campaign»): >= 1.5e7 run-steps/s on 2 cores.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

from fuzzysmc.campaign import run_campaign
from fuzzysmc.config import config_from_dict, load_config

CONFIG = Path(__file__).resolve().parents[1] / "examples" / "paper.toml"


def _config(runs: int, *, zoh: bool = False):
    cfg = load_config(CONFIG)
    raw = copy.deepcopy(cfg.raw)
    raw["campaign"].update(runs=runs, controllers=["adaptive_smc"], step=1e-3, horizon=10.0)
    if zoh:  # the law held over each step instead of evaluated at every RK4 stage
        raw["controller"]["sample_period"] = 1e-3
    return config_from_dict(raw, path=str(CONFIG))


def _once(cfg, **kw) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_campaign(cfg, Path(tmp) / "c", progress=False, **kw)
        total = time.perf_counter() - t0
        man = json.loads((Path(tmp) / "c" / "manifest.json").read_text())
    s = man["last_session"]
    return {"run_steps_per_second": s["run_steps_per_second"], "run_seconds": s["run_seconds"],
            "startup_seconds": s["startup_seconds"], "total_seconds": total,
            "run_steps": s["run_steps"]}


def _median(results: list[dict]) -> dict:
    return {k: statistics.median(r[k] for r in results) for k in results[0]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    cfg = _config(args.runs)
    _once(_config(20))  # warm-up: kernel load, LMI solver import
    out = {"runs": args.runs, "cores": cores, "steps_per_run": 10_000}
    out["single_thread"] = _median([_once(cfg, threads=1) for _ in range(args.repeats)])
    out["local"] = _median([_once(cfg) for _ in range(args.repeats)])
    out["dask_local"] = _median([_once(cfg, workers=cores) for _ in range(max(1, args.repeats - 1))])
    out["local_zoh"] = _median([_once(_config(args.runs, zoh=True))
                                for _ in range(args.repeats)])
    ref = out["single_thread"]["run_steps_per_second"]
    for k in ("local", "dask_local", "local_zoh"):
        out[k]["ratio_to_single_thread"] = out[k]["run_steps_per_second"] / ref
    out["target_run_steps_per_second"] = 1.5e7
    if args.json:
        print(json.dumps(out))
        return
    print(f"{args.runs} runs x 10,000 steps (paper loop, RK4, step 1e-3), {cores} cores, "
          f"medians of {args.repeats}")
    for k in ("single_thread", "local", "dask_local", "local_zoh"):
        r = out[k]
        extra = f", start-up {r['startup_seconds']:.2f} s" if k == "dask_local" else ""
        ratio = f" ({r['ratio_to_single_thread']:.2f}x one thread)" if k != "single_thread" else ""
        print(f"  {k:<13} {r['run_steps_per_second']:.3g} run-steps/s{ratio}, "
              f"{r['run_seconds']:.2f} s{extra}")
    print("  target        1.5e7 run-steps/s")


if __name__ == "__main__":
    main()
