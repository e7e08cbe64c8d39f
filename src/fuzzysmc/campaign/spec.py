"""The ``[campaign]`` config section and the per-run samples it defines.

A campaign is ``runs`` independent closed-loop runs of every listed controller. Run i draws its
uncertain values from ``numpy.random.default_rng(SeedSequence([seed, i]))`` alone, so results
depend on (config, i) only: not on the number of workers, the chunking or the order.

```toml
[campaign]
runs = 1000
seed = 1
chunk_size = 50                 # runs per task and per Parquet chunk
controllers = ["adaptive_smc", "lqr"]   # names of `fuzzysmc compare`
step = 1e-3                     # optional: override [simulation] step / horizon
horizon = 10.0
success_norm = 1e-2             # converged: completed and ||x(t_end)|| < success_norm
keep_trajectories = false       # store decimated x, u per run
trace_points = 101              # samples of the x1 / u traces kept for the envelopes

[campaign.params]               # uncertain plant parameters
m = { dist = "uniform", low = -0.2, high = 0.2, relative = true }   # m (1 + U(-0.2, 0.2))
l = { dist = "normal", std = 0.05, relative = true }
f0 = { dist = "choice", values = [20.0, 22.915, 25.0] }            # absolute values

[campaign.disturbance]          # one draw per run, for every sinusoid of [simulation.disturbance]
amplitude = { dist = "uniform", low = 0.0, high = 0.5 }
frequency = { dist = "uniform", low = 0.5, high = 3.0 }

[campaign.x0]                   # initial states: "box" (random) or "grid"
mode = "box"
low = ["-pi/3", 0, "-pi/5", 0]
high = ["pi/3", 0, "pi/5", 0]
```
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

import numpy as np

from .._validate import as_vector, eval_number
from ..errors import ConfigError

__all__ = ["Distribution", "CampaignSpec", "RunSample", "campaign_from_config", "sample_run",
           "spec_digest"]

DISTS = ("uniform", "normal", "choice", "fixed")
KEYS = ("runs", "seed", "chunk_size", "controllers", "step", "horizon", "success_norm",
        "keep_trajectories", "trace_points", "params", "disturbance", "x0")


@dataclass(frozen=True)
class Distribution:
    """One uncertain value: ``uniform`` (low, high), ``normal`` (mean 0 when relative, std),
    ``choice`` (values, drawn with equal probability) or ``fixed`` (value).

    With ``relative`` the draw r gives nominal (1 + r); otherwise the draw is the value (for
    ``normal`` the nominal is the mean).
    """

    kind: str
    low: float = 0.0
    high: float = 0.0
    std: float = 0.0
    values: tuple = ()
    relative: bool = False

    def draw(self, rng: np.random.Generator, nominal: float) -> float:
        """One value for a run (consumes the same number of draws whatever the outcome)."""
        if self.kind == "uniform":
            r = rng.uniform(self.low, self.high)
        elif self.kind == "normal":
            r = rng.normal(0.0 if self.relative else nominal, self.std)
        elif self.kind == "choice":
            r = self.values[int(rng.integers(len(self.values)))]
        else:
            r = self.values[0]
        return float(nominal * (1.0 + r)) if self.relative else float(r)

    def describe(self) -> str:
        rel = " (relative)" if self.relative else ""
        if self.kind == "uniform":
            return f"uniform [{self.low:g}, {self.high:g}]{rel}"
        if self.kind == "normal":
            return f"normal std {self.std:g}{rel}"
        return f"{self.kind} {list(self.values)}{rel}"


@dataclass(frozen=True)
class CampaignSpec:
    """A parsed ``[campaign]`` section (see the module docstring)."""

    runs: int = 100
    seed: int = 0
    chunk_size: int = 50
    controllers: tuple = ("adaptive_smc",)
    step: float | None = None
    horizon: float | None = None
    success_norm: float = 1e-2
    keep_trajectories: bool = False
    trace_points: int = 101
    params: tuple = ()  # ((name, Distribution), ...)
    amplitude: Distribution | None = None
    frequency: Distribution | None = None
    x0_mode: str = "fixed"
    x0_low: tuple = ()
    x0_high: tuple = ()
    x0_grid: tuple = ()  # (G, n) points for mode "grid"

    @property
    def n_chunks(self) -> int:
        return -(-self.runs // self.chunk_size)

    def chunk_runs(self, k: int) -> tuple[int, int]:
        """Run indices [start, stop) of chunk k."""
        return k * self.chunk_size, min((k + 1) * self.chunk_size, self.runs)

    def chunk_len(self, k: int) -> int:
        """Number of runs in chunk k."""
        start, stop = self.chunk_runs(k)
        return stop - start


@dataclass(frozen=True)
class RunSample:
    """What run i uses: plant parameter vector, x0, disturbance arrays (``noise`` None: the
    config's) and the drawn values."""

    index: int
    plant_p: np.ndarray
    x0: np.ndarray
    sinusoids: np.ndarray
    values: dict
    noise: np.ndarray | None = None


def _dist(spec, key: str) -> Distribution:
    if isinstance(spec, int | float | str) and not isinstance(spec, bool):
        return Distribution("fixed", values=(eval_number(spec, key=key),))
    if not isinstance(spec, dict):
        raise ConfigError("expected a number or a table such as "
                          "{ dist = \"uniform\", low = -0.1, high = 0.1 }", key=key)
    allowed = ("dist", "low", "high", "std", "values", "value", "relative")
    for k in spec:
        if k not in allowed:
            raise ConfigError(f"unknown key; expected one of {', '.join(allowed)}", key=f"{key}.{k}")
    kind = spec.get("dist")
    if kind not in DISTS:
        raise ConfigError(f"expected one of {', '.join(DISTS)}, got {kind!r}", key=f"{key}.dist")
    rel = spec.get("relative", False)
    if not isinstance(rel, bool):
        raise ConfigError("expected true or false", key=f"{key}.relative")
    need = {"uniform": ("low", "high"), "normal": ("std",), "choice": ("values",),
            "fixed": ("value",)}[kind]
    for k in need:
        if k not in spec:
            raise ConfigError(f"{kind} needs {' and '.join(need)}", key=f"{key}.{k}")
    if kind == "uniform":
        lo, hi = (eval_number(spec[k], key=f"{key}.{k}") for k in ("low", "high"))
        if not lo <= hi:
            raise ConfigError(f"expected low <= high, got {lo:g} > {hi:g}", key=f"{key}.high")
        return Distribution(kind, low=lo, high=hi, relative=rel)
    if kind == "normal":
        std = eval_number(spec["std"], key=f"{key}.std")
        if not std >= 0:
            raise ConfigError("expected std >= 0", key=f"{key}.std")
        return Distribution(kind, std=std, relative=rel)
    if kind == "choice":
        vals = as_vector(spec["values"], key=f"{key}.values")
        if vals.size == 0:
            raise ConfigError("expected at least one value", key=f"{key}.values")
        return Distribution(kind, values=tuple(float(v) for v in vals), relative=rel)
    return Distribution(kind, values=(eval_number(spec["value"], key=f"{key}.value"),),
                        relative=rel)


def _int(table: dict, name: str, default: int, lo: int) -> int:
    v = table.get(name, default)
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ConfigError(f"expected an integer >= {lo}, got {v!r}", key=f"campaign.{name}")
    return v


def campaign_from_config(cfg) -> CampaignSpec:
    """Parse and check ``[campaign]`` of a loaded config (every key is validated)."""
    from ..analysis.compare import CONTROLLERS

    table = cfg.raw.get("campaign")
    if table is None:
        raise ConfigError("missing section [campaign]", key="campaign")
    if not isinstance(table, dict):
        raise ConfigError("expected a table", key="campaign")
    for k in table:
        if k not in KEYS:
            raise ConfigError(f"unknown key; expected one of {', '.join(KEYS)}", key=f"campaign.{k}")
    kw: dict = {}
    kw["runs"] = _int(table, "runs", 100, 1)
    kw["seed"] = _int(table, "seed", 0, 0)
    kw["chunk_size"] = _int(table, "chunk_size", 50, 1)
    kw["trace_points"] = _int(table, "trace_points", 101, 2)
    ctrls = table.get("controllers", ["adaptive_smc"])
    if (not isinstance(ctrls, list) or not ctrls or any(c not in CONTROLLERS for c in ctrls)
            or len(set(ctrls)) != len(ctrls)):
        raise ConfigError(f"expected a list of distinct names from {', '.join(CONTROLLERS)}",
                          key="campaign.controllers")
    kw["controllers"] = tuple(ctrls)
    for name in ("step", "horizon", "success_norm"):
        if name in table:
            v = eval_number(table[name], key=f"campaign.{name}")
            if not v > 0:
                raise ConfigError("expected a number > 0", key=f"campaign.{name}")
            kw[name] = v
    keep = table.get("keep_trajectories", False)
    if not isinstance(keep, bool):
        raise ConfigError("expected true or false", key="campaign.keep_trajectories")
    kw["keep_trajectories"] = keep
    params = table.get("params", {})
    if not isinstance(params, dict):
        raise ConfigError("expected a table of parameter = distribution", key="campaign.params")
    names = cfg.plant.param_names() if cfg.plant is not None else ()
    plist = []
    for name, spec in params.items():
        if name not in names:
            raise ConfigError(f"not a parameter of the plant (it has {', '.join(names) or 'none'})",
                              key=f"campaign.params.{name}")
        plist.append((name, _dist(spec, f"campaign.params.{name}")))
    kw["params"] = tuple(plist)
    dist = table.get("disturbance", {})
    if not isinstance(dist, dict):
        raise ConfigError("expected a table with amplitude and/or frequency", key="campaign.disturbance")
    for k in dist:
        if k not in ("amplitude", "frequency"):
            raise ConfigError("unknown key; expected amplitude or frequency",
                              key=f"campaign.disturbance.{k}")
    if dist and cfg.disturbance.sinusoids.shape[0] == 0:
        raise ConfigError("varies the sinusoids of [simulation.disturbance], which has none",
                          key="campaign.disturbance")
    for k in ("amplitude", "frequency"):
        if k in dist:
            kw[k] = _dist(dist[k], f"campaign.disturbance.{k}")
    kw.update(_x0(table.get("x0"), cfg.model.n))
    return CampaignSpec(**kw)


def _x0(table, n: int) -> dict:
    if table is None:
        return {"x0_mode": "fixed"}
    if not isinstance(table, dict):
        raise ConfigError("expected a table with mode = \"box\" or \"grid\"", key="campaign.x0")
    mode = table.get("mode")
    if mode == "box":
        for k in table:
            if k not in ("mode", "low", "high"):
                raise ConfigError("unknown key; expected mode, low, high", key=f"campaign.x0.{k}")
        lo = as_vector(table.get("low"), key="campaign.x0.low", length=n)
        hi = as_vector(table.get("high"), key="campaign.x0.high", length=n)
        if np.any(lo > hi):
            raise ConfigError("expected low <= high in every entry", key="campaign.x0.high")
        return {"x0_mode": "box", "x0_low": tuple(lo), "x0_high": tuple(hi)}
    if mode == "grid":
        for k in table:
            if k not in ("mode", "points"):
                raise ConfigError("unknown key; expected mode, points", key=f"campaign.x0.{k}")
        axes = table.get("points")
        if not isinstance(axes, list) or len(axes) != n:
            raise ConfigError(f"expected {n} lists of values, one per state",
                              key="campaign.x0.points")
        vals = [as_vector(a, key=f"campaign.x0.points[{k}]") for k, a in enumerate(axes)]
        if any(v.size == 0 for v in vals):
            raise ConfigError("every state needs at least one value", key="campaign.x0.points")
        grid = np.array(np.meshgrid(*vals, indexing="ij")).reshape(n, -1).T
        return {"x0_mode": "grid", "x0_grid": tuple(map(tuple, grid))}
    raise ConfigError(f"expected mode = \"box\" or \"grid\", got {mode!r}", key="campaign.x0.mode")


def sample_run(spec: CampaignSpec, i: int, *, param_names: tuple, nominal_p: np.ndarray,
               nominal_x0: np.ndarray, sinusoids: np.ndarray, noise_std: float = 0.0,
               noise_len: int = 1) -> RunSample:
    """The uncertain values of run ``i``, from ``default_rng(SeedSequence([seed, i]))`` alone.

    A noise component of [simulation.disturbance] gets a fresh realisation per run (same
    standard deviation and hold), drawn last.
    """
    rng = np.random.default_rng(np.random.SeedSequence([spec.seed, i]))
    values: dict = {}
    p = np.array(nominal_p, dtype=float)
    for name, dist in spec.params:
        k = param_names.index(name)
        p[k] = dist.draw(rng, float(nominal_p[k]))
        values[f"p_{name}"] = p[k]
    sins = np.array(sinusoids, dtype=float)
    for col, name, dist in ((2, "d_amplitude", spec.amplitude), (3, "d_frequency", spec.frequency)):
        if dist is None:
            continue
        # one draw per run for every sinusoid: a factor when relative, else the value itself
        v = dist.draw(rng, 1.0 if dist.relative else float(sinusoids[0, col]))
        sins[:, col] = sinusoids[:, col] * v if dist.relative else v
        values[name] = v
    if spec.x0_mode == "box":
        lo, hi = np.array(spec.x0_low), np.array(spec.x0_high)
        x0 = lo + rng.random(lo.size) * (hi - lo)
    elif spec.x0_mode == "grid":
        x0 = np.array(spec.x0_grid[i % len(spec.x0_grid)], dtype=float)
    else:
        x0 = np.array(nominal_x0, dtype=float)
    for k, v in enumerate(x0):
        values[f"x0_{k + 1}"] = float(v)
    noise = noise_std * rng.standard_normal(noise_len) if noise_std > 0 else None
    return RunSample(i, p, x0, sins, values, noise)


def spec_digest(raw_config: dict) -> str:
    """Hash of the whole parsed config: a campaign directory belongs to one config."""
    text = json.dumps(raw_config, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
