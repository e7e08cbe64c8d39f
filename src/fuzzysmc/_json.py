"""Strict JSON: what fuzzysmc prints or writes parses in any JSON parser.

Non-finite numbers (NaN, +-inf: a diverged run's metrics, an infeasible design's margin) become
``null``; the surrounding ``status``/``verdict`` fields say why. NumPy scalars and arrays become
plain numbers and lists. ``allow_nan=False`` guards the result.
"""

from __future__ import annotations

import json
import math

import numpy as np

__all__ = ["dumps", "clean", "tag_floats", "untag_floats", "read_bounded", "read_json",
           "MAX_FILE_BYTES", "MAX_DEPTH"]

#: the largest state or input file fuzzysmc reads (a config, a saved design, a campaign's
#: manifest or plan, an ownership record): a few MB is far more than any of them needs
MAX_FILE_BYTES = 8 * 1024 * 1024
#: the deepest nesting of arrays and objects a JSON file fuzzysmc reads may have
MAX_DEPTH = 64


def clean(obj):
    """A copy of ``obj`` with non-finite floats as None and NumPy values as Python ones."""
    if isinstance(obj, dict):
        return {str(k): clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return clean(obj.tolist())
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


def dumps(obj, **kwargs) -> str:
    """``json.dumps`` of :func:`clean` ``(obj)`` with ``allow_nan=False``."""
    return json.dumps(clean(obj), allow_nan=False, **kwargs)


def tag_floats(obj):
    """For data files fuzzysmc reads back (a campaign's plan): non-finite floats become
    ``{"$float": "inf"}`` (strict JSON, and exact on the way back through :func:`untag_floats`)."""
    if isinstance(obj, dict):
        return {str(k): tag_floats(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [tag_floats(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return tag_floats(obj.tolist())
    if isinstance(obj, float | np.floating) and not math.isfinite(float(obj)):
        return {"$float": repr(float(obj))}
    return clean(obj)


def untag_floats(obj):
    """Inverse of :func:`tag_floats`."""
    if isinstance(obj, dict):
        if set(obj) == {"$float"}:
            return float(obj["$float"])
        return {k: untag_floats(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [untag_floats(v) for v in obj]
    return obj


def read_bounded(path, *, max_bytes: int = MAX_FILE_BYTES, what: str = "file",
                 regular_only: bool = False) -> bytes:
    """The bytes of ``path``, refused when it is larger than ``max_bytes`` (read at most
    ``max_bytes + 1`` bytes, so ``/dev/zero`` or a FIFO cannot make it read without end).

    Raises
    ------
    InputError
        Naming the file: unreadable, a folder, or too large.
    """
    import os
    import stat

    from .errors import InputError

    if regular_only:  # a state file fuzzysmc wrote: a FIFO or a device would block or stream
        try:
            st = os.lstat(path)
        except OSError as exc:
            raise InputError(f"cannot read the {what} ({exc.strerror or exc})",
                             file=str(path)) from None
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"the {what} is not a regular file", file=str(path))
    try:
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except IsADirectoryError:
        raise InputError(f"expected a {what}, got a folder", file=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read the {what} ({exc.strerror or exc})",
                         file=str(path)) from None
    if len(data) > max_bytes:
        raise InputError(f"the {what} is larger than {max_bytes // (1024 * 1024)} MB; "
                         f"expected a {what} written by fuzzysmc or by hand", file=str(path))
    return data


def depth(obj) -> int:
    """Nesting depth of lists and dicts in ``obj`` (iterative: no recursion limit)."""
    deepest, stack = 0, [(obj, 1)]
    while stack:
        item, level = stack.pop()
        if isinstance(item, dict | list):
            deepest = max(deepest, level)
            stack.extend((v, level + 1) for v in (item.values() if isinstance(item, dict)
                                                  else item))
    return deepest


def read_json(path, *, what: str = "JSON file", max_bytes: int = MAX_FILE_BYTES,
              max_depth: int = MAX_DEPTH, expect: type = dict, regular_only: bool = False):
    """Parse a JSON file fuzzysmc reads back, bounded in size and depth.

    Raises
    ------
    InputError
        Naming the file: too large, not UTF-8, not JSON, nested deeper than ``max_depth``, or
        not of the ``expect`` type at the top.
    """
    from .errors import InputError

    data = read_bounded(path, max_bytes=max_bytes, what=what, regular_only=regular_only)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"the {what} is not UTF-8 text", file=str(path)) from None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON ({exc.msg}, line {exc.lineno})",
                         file=str(path)) from None
    except RecursionError:
        raise InputError(f"nested deeper than {max_depth} levels; expected a {what}",
                         file=str(path)) from None
    except ValueError as exc:  # an integer of more than 4300 digits (Python's own limit)
        raise InputError(f"not a {what}: {exc}", file=str(path)) from None
    if depth(obj) > max_depth:
        raise InputError(f"nested deeper than {max_depth} levels; expected a {what}",
                         file=str(path))
    if not isinstance(obj, expect):
        raise InputError(f"expected a JSON {'object' if expect is dict else 'array'} at the "
                         f"top of the {what}", file=str(path))
    return obj
