"""What the export benchmarks share: their arguments and the paper's sampled-data controller
(examples/paper.toml, T = 1 ms)."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PERIOD = 1e-3


def arguments(doc: str) -> argparse.Namespace:
    """``--json``, ``--repeats`` (medians of), ``--calls`` (controller steps per timing)."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--calls", type=int, default=1_000_000)
    return ap.parse_args()


def paper_controller():
    """(config, design, controller): the paper's adaptive SMC on its certified surface,
    sampled every :data:`PERIOD`."""
    from fuzzysmc import design_surface, load_config, smc_controller

    cfg = load_config(ROOT / "examples" / "paper.toml")
    res = design_surface(cfg.model, cfg.design)
    return cfg, res, smc_controller(cfg.model, res, replace(cfg.controller,
                                                             sample_period=PERIOD))
