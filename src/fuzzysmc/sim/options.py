"""Options of a closed-loop simulation (the ``[simulation]`` config section)."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError

__all__ = ["SimulationOptions", "METHODS"]

METHODS = ("rk4", "euler")


@dataclass(frozen=True)
class SimulationOptions:
    """Fixed-step closed-loop simulation.

    Attributes
    ----------
    x0 : tuple of float or None
        Initial state (n,); required to simulate.
    horizon : float
        Final time (s).
    step : float
        Integration step (s). The default 1e-4 s keeps the sgn(S) chattering of the paper's
        loop small; the sampled-data option gives a slower controller on the same grid.
    method : {"rk4", "euler"}
    record_every : int
        Keep every k-th step in the result (metrics are accumulated at every step).
    divergence_bound : float
        The run stops with status ``diverged`` when max |x_i| exceeds this (or is not finite).
    reaching_band : float
        Reaching time = first time after which max_i |S_i| stays <= reaching_band.
    settling_fraction : float
        Settling time = first time after which ||x|| stays <= settling_fraction * ||x(0)||.
    """

    x0: tuple | None = None
    horizon: float = 10.0
    step: float = 1e-4
    method: str = "rk4"
    record_every: int = 10
    divergence_bound: float = 1e3
    reaching_band: float = 1e-2
    settling_fraction: float = 0.02

    def __post_init__(self):
        if self.method not in METHODS:
            raise ConfigError(
                f"unknown value {self.method!r}; expected one of {', '.join(METHODS)}",
                key="simulation.method",
            )
        for name in ("horizon", "step", "divergence_bound", "reaching_band", "settling_fraction"):
            if not float(getattr(self, name)) > 0:
                raise ConfigError("expected a number > 0", key=f"simulation.{name}")
        if self.step > self.horizon:
            raise ConfigError("step must not exceed the horizon", key="simulation.step")
        if int(self.record_every) < 1:
            raise ConfigError("expected an integer >= 1", key="simulation.record_every")

    @property
    def n_steps(self) -> int:
        """Number of integration steps, round(horizon / step)."""
        return int(round(self.horizon / self.step))
