"""Disturbances d(t, h) acting with the input: sinusoids, steps and seeded noise.

The paper's "g(t, x) = [0.1 sin t, 0.05 sin t]^T" is two-dimensional for a one-input plant
(docs/errata.md, section 2). Two readings are offered as presets:

* ``paper-input`` (the default of examples/paper.toml): d(t) = 0.1 sin t acting with u, a force
  on the cart; the simplest physical reading.
* ``paper-rulewise``: rule-wise matched disturbances, 0.1 sin t in rule 1 and 0.05 sin t in
  rule 2, blended by the grades: d = h_1 0.1 sin t + h_2 0.05 sin t.

Components are data (arrays), so the compiled engine evaluates them without Python:

* sinusoid: (channel, rule, amplitude, omega, phase): amplitude sin(omega t + phase), times
  h_rule when rule >= 0;
* step: (channel, time, amplitude): amplitude for t >= time;
* noise: Gaussian, standard deviation ``std``, held constant over ``hold`` seconds, drawn from
  ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError

__all__ = ["Disturbance", "DisturbanceData", "PRESETS", "preset_sinusoids", "preset_disturbance"]

PRESETS = ("paper-input", "paper-rulewise", "none")

@dataclass(frozen=True, eq=False)
class Disturbance:
    """Disturbance components.

    Attributes
    ----------
    sinusoids : ndarray, shape (K, 5)
        Rows (channel, rule, amplitude, omega, phase); rule = -1 for none.
    steps : ndarray, shape (L, 3)
        Rows (channel, time, amplitude).
    noise_std, noise_hold : float
    noise_seed : int
    noise_channel : int
    label : str
    """

    sinusoids: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))
    steps: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    noise_std: float = 0.0
    noise_hold: float = 0.01
    noise_seed: int = 0
    noise_channel: int = 0
    label: str = "none"

    def noise_samples(self, horizon: float) -> np.ndarray:
        """The held noise values for [0, horizon] (length ceil(horizon / hold) + 2)."""
        if self.noise_std <= 0:
            return np.zeros(1)
        count = int(np.ceil(horizon / self.noise_hold)) + 2
        return self.noise_std * np.random.default_rng(self.noise_seed).standard_normal(count)

    def scaled(self, factor: float, label: str | None = None) -> Disturbance:
        """Every amplitude multiplied by ``factor``."""
        s = self.sinusoids.copy()
        s[:, 2] *= factor
        st = self.steps.copy()
        st[:, 2] *= factor
        return Disturbance(s, st, self.noise_std * factor, self.noise_hold, self.noise_seed,
                           self.noise_channel, label or f"{factor:g} x {self.label}")

    def evaluate(self, t: float, h: np.ndarray, m: int, noise: np.ndarray) -> np.ndarray:
        """d(t, h) in NumPy (the reference of the compiled evaluation)."""
        d = np.zeros(m)
        for ch, rule, amp, om, ph in self.sinusoids:
            w = 1.0 if rule < 0 else h[int(rule)]
            d[int(ch)] += w * amp * np.sin(om * t + ph)
        for ch, t0, amp in self.steps:
            if t >= t0:
                d[int(ch)] += amp
        if self.noise_std > 0:
            k = min(int(t / self.noise_hold), noise.size - 1)
            d[self.noise_channel] += noise[k]
        return d

    def to_dict(self) -> dict:
        return {
            "label": self.label,
            "sinusoids": self.sinusoids.tolist(),
            "steps": self.steps.tolist(),
            "noise": {"std": self.noise_std, "hold": self.noise_hold, "seed": self.noise_seed,
                      "channel": self.noise_channel},
        }


@dataclass(frozen=True, eq=False)
class DisturbanceData:
    """One realisation of a :class:`Disturbance`, as the compiled loop reads it.

    Attributes
    ----------
    sinusoids : ndarray (K, 5)
        Rows (channel, rule or -1, amplitude, omega, phase).
    steps : ndarray (L, 3)
        Rows (channel, time, amplitude).
    noise : ndarray (N,)
        The held noise values (one zero: no noise).
    hold : float
        Hold time of a noise value (s).
    channel : int
        Input channel of the noise.
    """

    sinusoids: np.ndarray
    steps: np.ndarray
    noise: np.ndarray
    hold: float
    channel: int

    @classmethod
    def of(cls, dist: Disturbance, horizon: float) -> DisturbanceData:
        """The realisation of ``dist`` over [0, horizon] (its seeded noise)."""
        return cls(np.ascontiguousarray(dist.sinusoids, dtype=float),
                   np.ascontiguousarray(dist.steps, dtype=float), dist.noise_samples(horizon),
                   float(dist.noise_hold), int(dist.noise_channel))

    def replace(self, *, sinusoids=None, noise=None) -> DisturbanceData:
        """The same realisation with other sinusoids or noise values (a campaign's draw)."""
        return DisturbanceData(
            self.sinusoids if sinusoids is None else np.ascontiguousarray(sinusoids, float),
            self.steps, self.noise if noise is None else np.asarray(noise, dtype=float),
            self.hold, self.channel)

    @classmethod
    def without_grades(cls, dist: Disturbance | None, *, what: str) -> DisturbanceData:
        """The realisation of ``dist`` for a plant that runs without the controller's grades
        and without the engine's noise realisation (``what``: the plant FMU, the stepper...).

        Raises
        ------
        InputError
            For a rule-weighted sinusoid or noise, saying that ``what`` cannot carry it.
        """
        data = cls.of(dist or Disturbance(), 0.0)
        if data.rule_weighted:
            raise InputError(f"a rule-weighted disturbance needs the controller's grades: "
                             f"{what} cannot carry it", name="disturbance")
        if (dist or Disturbance()).noise_std > 0:
            raise InputError(f"{what} carries no noise (its realisation is the engine's)",
                             name="disturbance")
        return data

    @property
    def rule_weighted(self) -> bool:
        """A sinusoid weighted by a rule's grade: the loop needs the grades at every stage."""
        return bool(self.sinusoids.size and np.any(self.sinusoids[:, 1] >= 0))

    def fields(self) -> dict:
        """The values of the disturbance fields of ``fz_in``
        (:data:`fuzzysmc.sim._cgen.DISTURBANCE_FIELDS`)."""
        return {"dsin": self.sinusoids, "n_sin": self.sinusoids.shape[0],
                "dstep": self.steps, "n_step": self.steps.shape[0],
                "noise": self.noise, "n_noise": self.noise.shape[0],
                "noise_hold": self.hold, "noise_channel": self.channel}


def preset_sinusoids(name: str, r: int) -> list[list[float]]:
    """The sinusoid rows of a preset (:data:`PRESETS`; the paper's two readings of g(t, x),
    docs/errata.md section 2).

    Raises
    ------
    InputError
        For an unknown preset, or ``paper-rulewise`` on a model without exactly 2 rules.
    """
    if name not in PRESETS:
        raise InputError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}",
                         name="preset")
    if name == "paper-input":
        return [[0, -1, 0.1, 1.0, 0.0]]
    if name == "paper-rulewise":
        if r != 2:
            raise InputError("paper-rulewise needs a 2-rule model", name="preset")
        return [[0, 0, 0.1, 1.0, 0.0], [0, 1, 0.05, 1.0, 0.0]]
    return []


def preset_disturbance(name: str, r: int) -> Disturbance:
    """The :class:`Disturbance` of preset ``name`` alone."""
    return Disturbance(np.array(preset_sinusoids(name, r), dtype=float).reshape(-1, 5),
                       label=name)
