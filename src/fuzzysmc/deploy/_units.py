"""Units of FMU variables: the config's unit strings as FMI 2.0 ``<UnitDefinitions>``.

A unit string of the config (``"rad"``, ``"m/s"``, ``"N"``, ``"kg m^2"``, ``"m/s^2"``) is the
FMI unit's name; when it is a product of SI symbols with integer powers, divided left to
right (``a/b/c`` is a / (b c)), its ``<BaseUnit>`` (the exponents of kg, m, s, A, K, mol, cd
and rad, and a factor) is written too; a string that is not is declared by name only
(FMI 2.0, section 2.2.2: BaseUnit is optional). Each unit carries one ``<DisplayUnit>`` of the
same name, the variables' ``displayUnit``: the config gives no other display unit.
"""

from __future__ import annotations

import math
import re
from xml.sax.saxutils import quoteattr

__all__ = ["base_unit", "unit_definitions", "derivative_unit", "units_of"]

_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
#: SI symbols and derived units: (exponents by _BASE, factor)
_SYMBOLS: dict[str, tuple[dict[str, int], float]] = {
    "kg": ({"kg": 1}, 1.0), "g": ({"kg": 1}, 1e-3), "m": ({"m": 1}, 1.0),
    "mm": ({"m": 1}, 1e-3), "cm": ({"m": 1}, 1e-2), "km": ({"m": 1}, 1e3),
    "s": ({"s": 1}, 1.0), "ms": ({"s": 1}, 1e-3), "min": ({"s": 1}, 60.0),
    "h": ({"s": 1}, 3600.0), "A": ({"A": 1}, 1.0), "mA": ({"A": 1}, 1e-3),
    "K": ({"K": 1}, 1.0), "mol": ({"mol": 1}, 1.0), "cd": ({"cd": 1}, 1.0),
    "rad": ({"rad": 1}, 1.0), "deg": ({"rad": 1}, math.pi / 180.0),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0), "J": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "W": ({"kg": 1, "m": 2, "s": -3}, 1.0), "Pa": ({"kg": 1, "m": -1, "s": -2}, 1.0),
    "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, 1.0),
    "Ohm": ({"kg": 1, "m": 2, "s": -3, "A": -2}, 1.0),
    "H": ({"kg": 1, "m": 2, "s": -2, "A": -2}, 1.0),
    "Hz": ({"s": -1}, 1.0), "L": ({"m": 3}, 1e-3), "1": ({}, 1.0),
}
_FACTOR = re.compile(r"([A-Za-z]+|1)(?:\^?(-?\d+))?")


def base_unit(unit: str) -> tuple[dict[str, int], float] | None:
    """The SI exponents and factor of ``unit`` (see the module docstring), or None when it is
    not a product of known symbols with integer powers."""
    text = unit.strip()
    if not text:
        return None
    exps = dict.fromkeys(_BASE, 0)
    factor = 1.0
    for k, part in enumerate(text.split("/")):
        sign = 1 if k == 0 else -1
        tokens = [t for t in re.split(r"[\s*.·]+", part.strip()) if t]
        if not tokens:
            return None
        for token in tokens:
            match = _FACTOR.fullmatch(token)
            if match is None or match.group(1) not in _SYMBOLS:
                return None
            power = sign * int(match.group(2) or 1)
            base, f = _SYMBOLS[match.group(1)]
            for name, e in base.items():
                exps[name] += power * e
            factor *= f ** power
    return {k: v for k, v in exps.items() if v}, factor


def derivative_unit(unit: str) -> str:
    """The unit of the time derivative of a quantity in ``unit`` (``"m"`` -> ``"m/s"``,
    ``"m/s"`` -> ``"m/s^2"``); "" for ""."""
    if not unit:
        return ""
    match = re.fullmatch(r"(.*)/s(?:\^(\d+))?", unit)
    if match:
        return f"{match.group(1)}/s^{int(match.group(2) or 1) + 1}"
    return f"{unit}/s"


def unit_definitions(units) -> str:
    """``<UnitDefinitions>`` for the distinct non-empty ``units`` ("" when there are none)."""
    names = sorted({u for u in units if u})
    if not names:
        return ""
    rows = []
    for name in names:
        base = base_unit(name)
        attrs = ""
        if base is not None:
            exps, factor = base
            attrs = "".join(f' {k}="{v}"' for k, v in exps.items())
            if factor != 1.0:
                attrs += f' factor="{factor!r}"'
        inner = (f"      <BaseUnit{attrs}/>\n" if base is not None else "")
        rows.append(f"    <Unit name={quoteattr(name)}>\n{inner}"
                    f"      <DisplayUnit name={quoteattr(name)}/>\n    </Unit>")
    return "  <UnitDefinitions>\n" + "\n".join(rows) + "\n  </UnitDefinitions>\n"


def units_of(units, size: int) -> tuple[str, ...]:
    """``size`` unit names: ``units`` as strings, or empty ones when it does not give one per
    variable (a plant or model without units)."""
    units = tuple(str(u) for u in (units or ()))
    return units if len(units) == size else ("",) * size
