"""Start-up benchmark: how long a user waits before fuzzysmc does any work (issue
«architecture», item 7).

Run: .venv/bin/python benchmarks/bench_startup.py [--repeats N] [--json]

Each command runs in a fresh process, N times (median, min, max), after one warm-up run so
that the kernel cache is warm:

* ``python -c "import fuzzysmc"``
* ``fuzzysmc --help``
* ``fuzzysmc model examples/paper.toml``
* ``fuzzysmc design examples/paper.toml``
* ``fuzzysmc simulate examples/paper.toml --out TMP --force``
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper.toml"


def _commands(tmp: Path) -> dict[str, list[str]]:
    exe = str(Path(sys.executable).with_name("fuzzysmc"))
    return {
        "import fuzzysmc": [sys.executable, "-c", "import fuzzysmc"],
        "fuzzysmc --help": [exe, "--help"],
        "model paper.toml": [exe, "model", str(PAPER)],
        "design paper.toml": [exe, "design", str(PAPER)],
        "simulate paper.toml": [exe, "simulate", str(PAPER), "--out", str(tmp / "sim"),
                                "--force"],
    }


def _time(argv: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, capture_output=True, check=False)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, argv in _commands(Path(tmp)).items():
            _time(argv)  # warm: the kernel cache and the OS file cache
            runs = [_time(argv) for _ in range(args.repeats)]
            out[name] = {"median_s": statistics.median(runs), "min_s": min(runs),
                         "max_s": max(runs)}
    if args.json:
        print(json.dumps(out, indent=2))
        return
    for name, r in out.items():
        print(f"{name:<22} median {r['median_s']:.3f} s (min {r['min_s']:.3f}, max "
              f"{r['max_s']:.3f}), {args.repeats} fresh processes")


if __name__ == "__main__":
    main()
