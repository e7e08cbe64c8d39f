"""Plants: the protocol and the built-in plants (registered by config name)."""

from ._base import Plant
from ._cart_pendulum import CartPendulum, CartPendulumParams
from ._equations import EQUATION_FUNCTIONS, EQUATION_KEYS, EquationPlant
from ._ts_plant import TSPlant

#: Built-in plants by ``[plant] type``.
REGISTRY: dict[str, type[Plant]] = {CartPendulum.name: CartPendulum}

__all__ = [
    "Plant",
    "CartPendulum",
    "CartPendulumParams",
    "EquationPlant",
    "TSPlant",
    "REGISTRY",
    "EQUATION_KEYS",
    "EQUATION_FUNCTIONS",
]
