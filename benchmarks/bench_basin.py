"""Basin-map and region-of-attraction benchmark (issue «guarantee»).

Run: .venv/bin/python benchmarks/bench_basin.py [--grid 101x101] [--repeats N] [--json]
                                               [--out DIR]

1. ``fuzzysmc basin examples/paper.toml --grid NxM`` as a user runs it (a fresh process, every
   core, the config's step and horizon): wall seconds and run-steps per second, with the
   counts, the certified and empirical areas and the conservatism ratio of the adaptive SMC.
   ``--out DIR`` keeps its basin.json/png (the README's figure).
2. The cost of the certified set against the design it belongs to, in this process: median
   of N of ``design_surface`` and of the region-of-attraction computation (``smc_set``) on
   the paper's example; the ratio is the share the ROA adds to ``design``.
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
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from fuzzysmc.analysis import smc_set  # noqa: E402
from fuzzysmc.config import load_config  # noqa: E402
from fuzzysmc.design import design_surface  # noqa: E402

PAPER = ROOT / "examples" / "paper.toml"


def basin_run(grid: str, out: Path) -> dict:
    exe = Path(sys.executable).with_name("fuzzysmc")
    t0 = time.perf_counter()
    proc = subprocess.run([str(exe), "basin", str(PAPER), "--out", str(out), "--grid", grid,
                           "--json"], capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    summary = json.loads(proc.stdout)
    e = summary["controllers"]["adaptive_smc"]
    return {"grid": grid, "wall_s": wall, "cores": os.cpu_count(),
            "loop_s": summary["timing"]["wall_seconds"],
            "run_steps": summary["timing"]["run_steps"],
            "run_steps_per_second": summary["timing"]["run_steps_per_second"],
            "counts": e["counts"], "certified_area": e["certified_area"],
            "empirical_area": e["empirical_area"], "conservatism_ratio": e["conservatism_ratio"],
            "counterexamples": e["counterexamples"]}


def roa_cost(repeats: int) -> dict:
    cfg = load_config(PAPER)
    design_s, roa_s = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = design_surface(cfg.model, cfg.design)
        design_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        roa = smc_set(cfg, res)
        roa_s.append(time.perf_counter() - t0)
    d, r = statistics.median(design_s), statistics.median(roa_s)
    return {"design_s": d, "roa_s": r, "roa_over_design": r / d, "certified": roa.certified}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grid", default="101x101")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "basin"
        result = {"basin": basin_run(args.grid, out), "roa": roa_cost(args.repeats)}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    b, r = result["basin"], result["roa"]
    print(f"basin {b['grid']} on {b['cores']} cores: {b['wall_s']:.1f} s wall ({b['loop_s']:.1f} s "
          f"of runs), {b['run_steps_per_second']:.3g} run-steps/s; counts {b['counts']}; certified "
          f"area {b['certified_area']:.4g}, empirical {b['empirical_area']:.4g}, ratio "
          f"{b['conservatism_ratio']:.3g}, counterexamples {b['counterexamples']}")
    print(f"ROA: {r['roa_s'] * 1e3:.1f} ms against the design's {r['design_s']:.3f} s "
          f"(+{100 * r['roa_over_design']:.1f} %), median of {args.repeats}")


if __name__ == "__main__":
    main()
