"""Exported-controller benchmark: ns per controller step, against the engine.

Run: .venv/bin/python benchmarks/bench_export.py [--json] [--repeats N] [--calls N]

For the paper's design (examples/paper.toml, sampled at T = 1 ms), the exported C controller
(``fuzzysmc export --target c``) is timed

* in a C loop: a driver compiled with the controller (-O2) calls ``<prefix>_step`` N times on
  states of a slow orbit (a table computed beforehand; ns per call, median of the repeats);
* from Python: N calls through cffi (the overhead of a Python caller included);

and, for comparison, the engine: its ns per integration step of the paper loop (continuous
law: four law evaluations and four plant evaluations per RK4 step) and of the sampled-data
loop (one law evaluation per 10 steps), from ``simulate`` with 1e5 steps. The two loops
differ only by 3.9 law evaluations per integration step (4 against 0.1), which gives the
engine's cost per law evaluation, (continuous - sampled) / 3.9, to compare with the exported
controller's step (the same C law plus the gain update).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _paper_export import arguments, paper_controller  # noqa: E402

from fuzzysmc import simulate, smc_controller  # noqa: E402
from fuzzysmc.deploy import controller_c, load_controller  # noqa: E402
from fuzzysmc.sim._cbuild import find_compiler  # noqa: E402

DRIVER = r"""
#include <stdio.h>
#include <time.h>
#include "bctl.h"
int main(int argc, char **argv)
{
    long calls = atol(argv[1]);
    bctl_state s;
    bctl_init(&s);
    static double xs[1024][4];
    for (int k = 0; k < 1024; k++) {  /* states along a slow orbit, computed beforehand */
        double t = 1e-3 * (double)k;
        xs[k][0] = 0.3 * cos(t); xs[k][1] = -0.3 * sin(t);
        xs[k][2] = 0.2 * cos(0.5 * t); xs[k][3] = 0.1 * sin(t);
    }
    double u[1], acc = 0.0;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < calls; k++) {
        bctl_step(&s, xs[k & 1023], u);
        acc += u[0];
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double ns = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / (double)calls;
    printf("%.3f %g\n", ns, acc);
    return 0;
}
"""


def main() -> None:
    args = arguments(__doc__)
    cfg, res, sampled = paper_controller()
    c = controller_c(sampled, period=1e-3, prefix="bctl")
    cc, _ = find_compiler()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "bctl.h").write_text(c.header)
        (tmp / "bctl.c").write_text(c.source)
        (tmp / "main.c").write_text("#include <stdlib.h>\n#include <math.h>\n" + DRIVER)
        subprocess.run([cc, "-std=c99", "-O2", "-D_POSIX_C_SOURCE=199309L", "-o",
                        str(tmp / "bench"), str(tmp / "bctl.c"), str(tmp / "main.c"), "-lm"],
                       check=True)
        c_ns = [float(subprocess.run([str(tmp / "bench"), str(args.calls)], check=True,
                                     capture_output=True, text=True).stdout.split()[0])
                for _ in range(args.repeats)]
    ffi, lib = load_controller(c)
    state = ffi.new("bctl_state *")
    lib.bctl_init(state)
    xb, ub = ffi.new("double[4]"), ffi.new("double[1]")
    py_ns = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        for k in range(args.calls):
            xb[0] = 0.3 * np.cos(1e-3 * k) if k % 1000 == 0 else xb[0]
            lib.bctl_step(state, xb, ub)
        py_ns.append((time.perf_counter() - t0) / args.calls * 1e9)
    steps = 100_000
    sim = replace(cfg.simulation, horizon=steps * cfg.simulation.step, record_every=1000)
    cont = smc_controller(cfg.model, res, cfg.controller)
    simulate(cfg.plant, cont, sim, cfg.disturbance)  # compile outside the timing
    simulate(cfg.plant, sampled, sim, cfg.disturbance)
    eng = {"continuous": [], "sampled": []}
    for _ in range(args.repeats):
        for name, spec in (("continuous", cont), ("sampled", sampled)):
            t0 = time.perf_counter()
            simulate(cfg.plant, spec, sim, cfg.disturbance)
            eng[name].append((time.perf_counter() - t0) / steps * 1e9)
    result = {"calls": args.calls, "repeats": args.repeats,
              "exported_c_loop_ns_per_step": statistics.median(c_ns),
              "exported_from_python_ns_per_step": statistics.median(py_ns),
              "engine_continuous_ns_per_integration_step": statistics.median(eng["continuous"]),
              "engine_sampled_ns_per_integration_step": statistics.median(eng["sampled"])}
    result["engine_ns_per_law_evaluation"] = (
        result["engine_continuous_ns_per_integration_step"]
        - result["engine_sampled_ns_per_integration_step"]) / 3.9
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"exported controller, C loop:      {result['exported_c_loop_ns_per_step']:8.1f} ns "
          "per step")
    print(f"exported controller, from Python: {result['exported_from_python_ns_per_step']:8.1f} "
          "ns per step (cffi call included)")
    print(f"engine, continuous paper loop:    "
          f"{result['engine_continuous_ns_per_integration_step']:8.1f} ns per integration step "
          "(4 law + 4 plant evaluations)")
    print(f"engine, sampled loop (T = 10 dt): "
          f"{result['engine_sampled_ns_per_integration_step']:8.1f} ns per integration step")
    print(f"engine, one law evaluation:       {result['engine_ns_per_law_evaluation']:8.1f} ns "
          "((continuous - sampled) / 3.9)")


if __name__ == "__main__":
    main()
