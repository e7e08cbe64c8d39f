"""The exported controller on its targets: code size, stack use and host time per step.

Run: .venv/bin/python benchmarks/bench_embedded.py [--json] [--repeats N] [--calls N]

For the paper's design (examples/paper.toml, sampled at T = 1 ms), ``fuzzysmc export --target
c`` in double and float precision is compiled

* for the host (x86-64, the system compiler, -O2 and -Os) and, when arm-none-eabi-gcc is
  installed, for a Cortex-M4F (-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
  -Os); each object's text/data/bss (``size``, Berkeley format: the constant tables are in
  text) and the stack of ``<prefix>_step`` (-fstack-usage, the frame of the function, the law
  inlined into it); a double build on the M4F calls the soft-float routines of libgcc, which
  the object's size does not include;
* on the host, a C driver (-O2) calls ``<prefix>_step`` N times on states of a slow orbit (a
  table computed beforehand): ns per call, the median of the repeats.
"""

from __future__ import annotations

import json
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _paper_export import arguments, paper_controller  # noqa: E402

from fuzzysmc.deploy import controller_c  # noqa: E402
from fuzzysmc.sim._cbuild import find_compiler  # noqa: E402

WARNINGS = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-Wfloat-conversion",
            "-Wdouble-promotion", "-Wconversion"]
CORTEX_M4F = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"]

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "bctl.h"
int main(int argc, char **argv)
{
    long calls = argc > 1 ? atol(argv[1]) : 1000000;
    bctl_state s;
    bctl_init(&s);
    static bctl_real xs[1024][BCTL_NX];
    for (int k = 0; k < 1024; k++) {  /* states along a slow orbit, computed beforehand */
        double t = 1e-3 * (double)k;
        xs[k][0] = (bctl_real)(0.3 * cos(t)); xs[k][1] = (bctl_real)(-0.3 * sin(t));
        xs[k][2] = (bctl_real)(0.2 * cos(0.5 * t)); xs[k][3] = (bctl_real)(0.1 * sin(t));
    }
    bctl_real u[BCTL_NU];
    double acc = 0.0;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < calls; k++) {
        bctl_step(&s, xs[k & 1023], u);
        acc += (double)u[0];
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double ns = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec))
                / (double)calls;
    printf("%.3f %g\n", ns, acc);
    return 0;
}
"""


def _size(tool: str, obj: Path) -> dict:
    out = subprocess.run([tool, str(obj)], check=True, capture_output=True, text=True).stdout
    text, data, bss = (int(v) for v in out.splitlines()[1].split()[:3])
    return {"text": text, "data": data, "bss": bss}


def _stack(su: Path, function: str) -> int | None:
    for line in su.read_text().splitlines():
        name, size = line.split()[0].split(":")[-1], line.split()[1]
        if name == function:
            return int(size)
    return None


def _object(cc: str, flags: list[str], folder: Path, tag: str) -> dict:
    obj = folder / f"bctl-{tag}.o"
    subprocess.run([cc, *WARNINGS, *flags, "-fstack-usage", "-c", "-o", str(obj),
                    str(folder / "bctl.c")], check=True)
    tool = "arm-none-eabi-size" if "arm-none-eabi" in cc else "size"
    return {**_size(shutil.which(tool) or tool, obj),
            "stack_step": _stack(obj.with_suffix(".su"), "bctl_step")}


def main() -> None:
    args = arguments(__doc__)
    _, _, spec = paper_controller()
    cc, _ = find_compiler()
    arm = shutil.which("arm-none-eabi-gcc")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for precision in ("double", "float"):
            folder = Path(tmp) / precision
            folder.mkdir()
            c = controller_c(spec, period=1e-3, prefix="bctl", precision=precision)
            (folder / "bctl.h").write_text(c.header)
            (folder / "bctl.c").write_text(c.source)
            targets = [("x86-64", cc, ["-O2"]), ("x86-64", cc, ["-Os"])]
            if arm:
                targets.append(("cortex-m4f", arm, [*CORTEX_M4F, "-Os"]))
            for target, compiler, flags in targets:
                tag = f"{target}{flags[-1]}"
                rows.append({"precision": precision, "target": target, "flags": flags[-1],
                             **_object(compiler, flags, folder, tag)})
            (folder / "main.c").write_text(DRIVER)
            exe = folder / "bench"
            subprocess.run([cc, "-std=c99", "-O2", "-o", str(exe), str(folder / "bctl.c"),
                            str(folder / "main.c"), "-lm"], check=True)
            ns = [float(subprocess.run([str(exe), str(args.calls)], check=True,
                                       capture_output=True, text=True).stdout.split()[0])
                  for _ in range(args.repeats)]
            for row in rows:
                if row["precision"] == precision and row["target"] == "x86-64" \
                        and row["flags"] == "-O2":
                    row["ns_per_step"] = statistics.median(ns)
    result = {"calls": args.calls, "repeats": args.repeats, "cross_compiler": bool(arm),
              "rows": rows}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print("| precision | target | flags | text (B) | data (B) | bss (B) | stack of step (B) "
          "| host ns per step (median) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        ns = f"{r['ns_per_step']:.1f}" if "ns_per_step" in r else ""
        print(f"| {r['precision']} | {r['target']} | {r['flags']} | {r['text']} | {r['data']} "
              f"| {r['bss']} | {r['stack_step']} | {ns} |")
    if not arm:
        print("(arm-none-eabi-gcc not installed: no Cortex-M4F figures)")


if __name__ == "__main__":
    main()
