"""Options of the guarantees (the ``[guarantee]`` config section): the assumptions of the
certified regions of attraction and the slice of ``fuzzysmc basin``."""

from __future__ import annotations

from dataclasses import dataclass

from .._options import check_fields, documented, option
from ..errors import InputError

__all__ = ["GuaranteeOptions", "OTHERS"]

#: where the states off the basin's plane are held
OTHERS = ("zero", "x0")


@documented
@dataclass(frozen=True)
class GuaranteeOptions:
    """Assumptions of the certified sets and the basin map's slice (the ``[guarantee]``
    section; each field is declared once, this docstring's Attributes are generated)."""

    disturbance_bound: float | None = option(
        None, "D with |d_i(t)| <= D for every input channel and time (matched, acting with "
        "u), assumed by the sliding-mode certified set; omitted: the sum of the amplitudes of "
        "[simulation.disturbance] (required with noise, which is unbounded).", kind="float?",
        low=0.0, unit="input unit")
    plane: tuple = option(
        (), "The two states of the basin map's plane (names); omitted: the first premise state "
        "and the first other state.", kind="strings")
    grid: tuple = option((41, 41), "Cells of the basin map along each axis of the plane.",
                         kind="vector")
    extent: float = option(
        1.0, "The plane's span as a fraction of the validity region's bounds (a state without "
        "bounds spans +-|x0_k|, or +-1).", low=0.0, low_open=True)
    others: str = option("zero", "The states off the plane: ``zero`` or the config's ``x0``.",
                         choices=OTHERS)
    controllers: tuple = option(("adaptive_smc",), "The controllers of the basin map (names "
                                "of [compare]).", kind="strings")
    success_norm: float = option(1e-2, "A cell converged when its run completed inside the "
                                 "region with ||x(t_end)|| < success_norm.", low=0.0,
                                 low_open=True)

    def __post_init__(self):
        check_fields(self)
        grid = tuple(self.grid)
        if len(grid) != 2 or any(float(g) != int(g) or not 2 <= int(g) <= 1001 for g in grid):
            raise InputError("expected two whole numbers of cells from 2 to 1001",
                             name="grid", owner="GuaranteeOptions")
        object.__setattr__(self, "grid", tuple(int(g) for g in grid))
        if len(set(self.controllers)) != len(self.controllers) or not self.controllers:
            raise InputError("expected a non-empty list of distinct names", name="controllers",
                             owner="GuaranteeOptions")
        if self.plane and (len(self.plane) != 2 or self.plane[0] == self.plane[1]):
            raise InputError("expected two different state names", name="plane",
                             owner="GuaranteeOptions")
