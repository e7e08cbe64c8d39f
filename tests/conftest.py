"""Shared fixtures. Reference values cite their source where they are used."""

from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

# The suite's own compiled-kernel cache, never the user's ~/.cache/fuzzysmc: a folder of the
# system's temporary directory for this checkout (so a second run is warm), or a fresh one with
# FUZZYSMC_TEST_COLD=1. Set before any fuzzysmc import; the subprocesses and Dask workers the
# tests start inherit it.
ROOT = Path(__file__).resolve().parents[1]
if os.environ.get("FUZZYSMC_TEST_COLD"):
    _CACHE = tempfile.mkdtemp(prefix="fuzzysmc-tests-")
    atexit.register(shutil.rmtree, _CACHE, ignore_errors=True)
else:
    tag = hashlib.sha256(str(ROOT).encode()).hexdigest()[:12]
    _CACHE = os.path.join(tempfile.gettempdir(), f"fuzzysmc-tests-{tag}")
os.environ["FUZZYSMC_CACHE"] = _CACHE

PAPER_TOML = ROOT / "examples" / "paper.toml"

# Hypothesis: no example database in the checkout (FUZZYSMC_FUZZ=N runs N times more examples)
try:
    from hypothesis import settings as _hsettings

    _hsettings.register_profile("fuzzysmc", database=None)
    _hsettings.load_profile("fuzzysmc")
except ImportError:  # pragma: no cover - hypothesis is part of the dev install
    pass

# Printed in the paper, Section 4 ("The model parameters are given as ..."), 4 decimals.
PAPER_A1 = np.array([[0, 1, 0, 0], [29.2529, -0.3149, 0, 44.1811], [0, 0, 0, 1],
                     [-1.2637, 0.0136, 0, -16.7096]])
PAPER_A2 = np.array([[0, 1, 0, 0], [22.0587, -0.2872, 0, 20.1425], [0, 0, 0, 1],
                     [-0.4765, 0.0062, 0, -15.2361]])
PAPER_B1 = np.array([[0], [-1.9280], [0], [0.7292]])
PAPER_B2 = np.array([[0], [-0.8790], [0], [0.6649]])


@pytest.fixture(scope="session")
def paper_config():
    from fuzzysmc.config import load_config

    return load_config(PAPER_TOML)


@pytest.fixture(scope="session")
def corrected_design(paper_config):
    from fuzzysmc.design import design_surface

    return design_surface(paper_config.model, paper_config.design)


@pytest.fixture(scope="session")
def paper_design(paper_config):
    from dataclasses import replace

    from fuzzysmc.design import design_surface

    return design_surface(paper_config.model, replace(paper_config.design, method="paper"))


def random_ts(seed: int, r: int = 2, n: int = 3, m: int = 2, *, stabilisable: bool = True,
              chain: bool = False):
    """A seeded random T-S model on premise x1 with sigmoid grades (complementary for r = 2)."""
    from fuzzysmc.fuzzy import Complement, Gaussian, Sigmoid, TSModel

    rng = np.random.default_rng(seed)
    A = rng.normal(size=(r, n, n))
    B = rng.normal(size=(r, n, m))
    if chain:
        # x1' = x2 in every rule, so the premise rate z' = x2 is known (exact C'x possible)
        A[:, 0, :] = 0.0
        A[:, 0, 1] = 1.0
        B[:, 0, :] = 0.0
    if not stabilisable:
        # an unstable mode that no input reaches, the same in every rule
        A[:, 0, :] = 0.0
        A[:, 0, 0] = 1.0
        B[:, 0, :] = 0.0
    if r == 2:
        s = Sigmoid(3.0, 0.0)
        grades = ((s,), (Complement(s),))
    else:
        grades = tuple((Gaussian(1.0, c),) for c in np.linspace(-2, 2, r))
    return TSModel(A, B, (0,), grades)


def key_paths(obj, prefix=(), *, first: int | None = None) -> list[tuple]:
    """Every key path into a parsed document (dict keys and list indices), for mutation
    tests; ``first``: only the first entries of each list (long matrices)."""
    out = []
    if isinstance(obj, dict):
        items = list(obj.items())
    elif isinstance(obj, list):
        items = list(enumerate(obj[:first] if first is not None else obj))
    else:
        return out
    for k, v in items:
        out.append((*prefix, k))
        out += key_paths(v, (*prefix, k), first=first)
    return out
