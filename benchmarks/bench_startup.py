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
* ``fuzzysmc reproduce examples/paper.toml --out TMP --force --quiet`` (the paper's example end
  to end: design, simulations, figures, report)

Warm means the kernel cache and the cache of the symbolic model (``FUZZYSMC_CACHE``) hold what
these commands need; ``--cold`` points ``FUZZYSMC_CACHE`` at a fresh folder for every run
instead (what a first run on a new machine pays, compiler included).

The commands inherit the environment: with ``PYTHONDONTWRITEBYTECODE=1`` (set on some CI and
development machines) no ``.pyc`` of fuzzysmc is ever written, and every start compiles its
source again (about 0.13 s on a 2-core machine); ``--bytecode`` unsets it for the commands, as
a user's installation has its bytecode (``__pycache__`` folders are then written beside the
source, which git ignores).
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
        "reproduce paper.toml": [exe, "reproduce", str(PAPER), "--out", str(tmp / "rep"),
                                 "--force", "--quiet"],
    }


def _time(argv: list[str], env: dict | None = None) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, check=False, env=env)
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed (exit {proc.returncode}):\n"
                         f"{proc.stderr.decode(errors='replace')[-2000:]}")
    return elapsed


def _env(*, bytecode: bool, cache: Path | None = None) -> dict:
    env = dict(os.environ)
    if bytecode:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    if cache is not None:
        env["FUZZYSMC_CACHE"] = str(cache)
    return env


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--cold", action="store_true", help="an empty FUZZYSMC_CACHE every run")
    ap.add_argument("--bytecode", action="store_true", help="unset PYTHONDONTWRITEBYTECODE for "
                    "the commands (fuzzysmc's .pyc are written and used, as in an installation)")
    ap.add_argument("--only", nargs="*", default=None, help="run only these commands (names "
                    "as printed, e.g. 'model paper.toml')")
    args = ap.parse_args()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, argv in _commands(Path(tmp)).items():
            if args.only is not None and name not in args.only:
                continue
            if args.cold:
                runs = [_time(argv, _env(bytecode=args.bytecode, cache=Path(tmp) / f"c{k}"))
                        for k in range(args.repeats)]
            else:
                env = _env(bytecode=args.bytecode)
                _time(argv, env)  # warm: the caches, the bytecode and the OS file cache
                runs = [_time(argv, env) for _ in range(args.repeats)]
            out[name] = {"median_s": statistics.median(runs), "min_s": min(runs),
                         "max_s": max(runs)}
    if args.json:
        print(json.dumps(out, indent=2))
        return
    for name, r in out.items():
        print(f"{name:<22} median {r['median_s']:.3f} s (min {r['min_s']:.3f}, max "
              f"{r['max_s']:.3f}), {args.repeats} fresh processes"
              + (", cold caches" if args.cold else "") + (", bytecode" if args.bytecode else ""))


if __name__ == "__main__":
    main()
