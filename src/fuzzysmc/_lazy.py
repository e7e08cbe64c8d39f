"""Lazy public names of a package (PEP 562): each is imported from its module on first use,
so importing the package (and the CLI's start-up) does not import what it does not need."""

from __future__ import annotations

import importlib

__all__ = ["lazy_names"]


def lazy_names(package: str, sources: dict[str, str], modules: tuple[str, ...] = ()):
    """``(__getattr__, __dir__)`` for ``package``: a name of ``sources`` {name: module} is
    imported from ``package.<module>`` on first use and kept; a name of ``modules`` is the
    submodule itself; anything else is an AttributeError.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    sources : dict of str -> str
        Where each lazy name is defined (relative module name).
    modules : tuple of str
        Submodules importable as attributes (``fuzzysmc.sim``).
    """
    namespace = importlib.import_module(package).__dict__

    def module_getattr(name: str):
        if name in modules:
            return importlib.import_module(f".{name}", package)
        source = sources.get(name)
        if source is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{source}", package), name)
        namespace[name] = value
        return value

    def module_dir():
        return sorted(set(namespace) | set(namespace.get("__all__", ())))

    return module_getattr, module_dir
