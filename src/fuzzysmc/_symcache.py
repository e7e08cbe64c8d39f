"""Cache of the derived symbolic products of plants and models (issue «architecture», item 7).

Deriving a plant from its equations (parsing, the division check, the SDC split, the
Jacobian, lambdify, the C printer's common subexpressions) takes sympy and about two seconds;
its results depend only on the equations. They are stored once per content hash and a warm
load imports no sympy at all.

Key: the SHA-256 of everything a product depends on: the product's name, the equations
(states, inputs, parameter names, definitions, equations; for a sector model also the
parameter values, the region and the modelling options), the fuzzysmc version, the sympy
version (and for a sector model, which samples and optimises, numpy's and scipy's), the Python
version, and the source of the modules that derive them (an editable install changes them
without changing the version).

Where: ``FUZZYSMC_CACHE``/symbolic (default ``~/.cache/fuzzysmc/symbolic``), the per-user
folder of the kernel cache (:func:`fuzzysmc._io.cache_dir`: created 0700, refused when another
user could write it). ``FUZZYSMC_SYMBOLIC_CACHE=0`` turns the cache off (every load derives,
with the functions lambdify returns).

Nothing loaded is trusted. An entry is a JSON file of data (numbers, matrices as lists, the
generated C as text, and the NumPy evaluators as the Python source sympy's printer wrote) with
the SHA-256 of its bytes in a sidecar ``.sha256`` file; it is read only when it is a regular
file of this user's (no link followed) in the private folder, of bounded size, with the
recorded SHA-256, the expected format, kind and key. C text, which the compiled engine pastes
into its source, is used only after it is checked to be the printer's statements and
expressions: numbers, operators, ``<math.h>`` calls and the known arrays
(:func:`check_c_expression`). A Python source is compiled only after its syntax tree is
checked to be one function returning arithmetic on its arguments, numbers and an allow-list of
NumPy functions (no attribute, subscript, import or builtin), and it runs without builtins;
when it is first stored, every NumPy name it uses is checked to be the very object lambdify's
namespace gave it, so the cached function computes bit for bit what the lambdified one does.
Whatever the loader would refuse is not stored. A missing, truncated, corrupted or tampered
entry is derived again and rewritten, silently (an INFO log note). Entries are written to a
temporary file and renamed into place, the sidecar first (a reader between the two sees a
mismatch and derives again).

Bits: a warm load computes exactly what the process that derived the entry computed, and a
fresh process derives exactly what the code before this cache did. sympy may print the same
equations in another term order after other symbolic work in the same process (it did before
the cache too), so an evaluator derived late in a long process can differ from a fresh one in
the last bit; the cache pins the first derivation for every later process.
"""

from __future__ import annotations

import ast
import contextlib
import functools
import hashlib
import json
import logging
import os
import re
import stat
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from ._io import cache_dir
from ._json import tag_floats, untag_floats
from .errors import MachineError

__all__ = ["EntryError", "enabled", "entry_key", "load", "store", "numpy_function",
           "portable", "check_c_expression", "check_c_statements", "FORMAT", "SWITCH"]

log = logging.getLogger(__name__)

#: version of the entry layout (part of every key)
FORMAT = 1
#: environment variable: "0" turns the cache off
SWITCH = "FUZZYSMC_SYMBOLIC_CACHE"
#: the largest entry read (a Jacobian of a large system is a few hundred kB)
MAX_ENTRY_BYTES = 64 * 1024 * 1024
#: the modules whose source the derivations depend on (relative to the package root)
_DERIVING = ("plants/_equations.py", "_symcache.py", "modeling/_sector.py", "_expr.py",
             "_ccode.py", "fuzzy/_membership.py", "fuzzy/_bounds.py", "fuzzy/_model.py")
#: the name lambdify gives the function it generates
_FUNC_NAME = "_lambdifygenerated"
#: NumPy names a cached evaluator may use: what sympy's NumPy printer writes for the functions
#: of the equations' grammar, their derivatives, sinc (the SDC split), constants and arrays
_NUMPY_NAMES = ("sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "sinh", "cosh",
                "tanh", "arcsinh", "arccosh", "arctanh", "exp", "expm1", "log", "log1p",
                "log2", "log10", "sqrt", "cbrt", "abs", "absolute", "sign", "sinc", "hypot",
                "power", "array", "select", "less", "greater", "less_equal", "greater_equal",
                "equal", "not_equal", "logical_and", "logical_or", "logical_not", "pi", "e",
                "nan", "inf")
_BINOPS = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow)
_UNARYOPS = (ast.USub, ast.UAdd)
#: <math.h> functions a cached C expression may call (what the C99 printer writes for the
#: equations' grammar, powers, sign and sinc)
_C_FUNCTIONS = frozenset({"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh",
                          "tanh", "asinh", "acosh", "atanh", "exp", "expm1", "log", "log1p",
                          "log2", "log10", "sqrt", "cbrt", "fabs", "pow", "hypot"})
#: what the printer's unit mode writes (fuzzysmc._ccode): unit-precision maths, FZ_R literals
#: and the guarded division fz_quot(n, d, &fz_pok) (the only use of ``&``)
_C_UNIT = frozenset({f"fz_{f}" for f in _C_FUNCTIONS} | {"FZ_R", "fz_quot"})
#: the characters a cached C expression may hold (no backslash: no line splicing; no quote,
#: brace, semicolon, hash or percent sign)
_C_CHARS = re.compile(r"[A-Za-z0-9_ \t\n.+\-*/()?:<>!=&|,\[\]]*", re.A)
#: comments, trigraphs (``??/`` is a backslash under -std=c99), digraphs and the operators a
#: tokenizer of single characters would split (``++``, ``--``, ``->``, ``<<``, ``>>``): C
#: reads the longest token, so each is refused in the text itself
_C_UNSAFE = re.compile(r"/\*|//|\?\?|<:|:>|<%|%>|%:|\+\+|--|->|<<|>>")
_C_TOKEN = re.compile(r"""\s*(?:
    (?P<num>(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?)
  | (?P<ref>[A-Za-z_]\w*)\s*\[\s*(?P<index>\d+)\s*\]
  | (?P<name>[A-Za-z_]\w*)
  | (?P<pok>&fz_pok)\b
  | (?P<op>&&|\|\||<=|>=|==|!=|[-+*/()?:<>!,])
)\s*""", re.X | re.A)


class EntryError(Exception):
    """A cache entry that cannot be used (it is derived again)."""


def enabled() -> bool:
    """False when ``FUZZYSMC_SYMBOLIC_CACHE=0``."""
    return os.environ.get(SWITCH, "1").strip() not in ("0", "off", "no", "false")


# -- keys ---------------------------------------------------------------------------------
def _module_version(package: str, filename: str) -> str:
    """A package's version read from its version module without importing it (sympy and
    scipy take 0.3 s to import), else from its metadata, else "none" (not installed)."""
    import importlib.util

    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        spec = None
    if spec is None or not spec.origin:
        return "none"
    try:
        text = (Path(spec.origin).parent / filename).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        text = ""
    found = re.search(r"^(?:__version__|version)\s*(?::\s*\w+\s*)?=\s*[\"']([^\"']+)[\"']",
                      text, re.M)
    if found:
        return found.group(1)
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(package)
    except PackageNotFoundError:
        return "unknown"


@functools.lru_cache(maxsize=1)
def _code_digest() -> str:
    """SHA-256 of the deriving modules' source."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for rel in _DERIVING:
        try:
            h.update((root / rel).read_bytes())
        except OSError:
            h.update(f"unreadable {rel}".encode())
        h.update(b"\0")
    return h.hexdigest()


@functools.lru_cache(maxsize=2)
def _versions(numeric: bool) -> tuple:
    # the root package's version: it is loaded before any of its modules (not an import)
    ours = getattr(sys.modules.get(__name__.split(".")[0]), "__version__", "unknown")
    out = [("fuzzysmc", ours), ("sympy", _module_version("sympy", "release.py")),
           ("python", "{}.{}".format(*sys.version_info[:2])), ("code", _code_digest())]
    if numeric:
        import numpy as np

        out += [("numpy", np.__version__), ("scipy", _module_version("scipy", "version.py"))]
    return tuple(out)


def entry_key(kind: str, material, *, numeric: bool = False) -> str:
    """SHA-256 (hex) of a product: its kind, what it is derived from (JSON-able
    ``material``) and the versions of the code deriving it (with ``numeric``, numpy's and
    scipy's too: for products that sample and optimise)."""
    text = json.dumps([FORMAT, kind, material, _versions(numeric)], sort_keys=True,
                      ensure_ascii=True, default=repr)  # NumPy scalars among the options
    return hashlib.sha256(text.encode()).hexdigest()


# -- files --------------------------------------------------------------------------------
def _folder() -> Path | None:
    if not enabled():
        return None
    try:
        return cache_dir("symbolic")
    except MachineError as exc:  # the cache is an optimisation: derive instead
        log.debug("symbolic cache unavailable (%s): deriving", exc.detail)
        return None


def _paths(folder: Path, kind: str, key: str) -> tuple[Path, Path]:
    stem = f"{kind}-{key[:40]}"
    return folder / f"{stem}.json", folder / f"{stem}.sha256"


def _read_private(path: Path, max_bytes: int) -> bytes | None:
    """The bytes of a regular file of this user's (not a link), at most ``max_bytes``."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return None
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fh.fileno())
        if not stat.S_ISREG(st.st_mode) or st.st_size > max_bytes or (
                hasattr(os, "getuid") and st.st_uid != os.getuid()):
            return None
        data = fh.read(max_bytes + 1)
    return data if len(data) <= max_bytes else None


def load(kind: str, key: str) -> dict | None:
    """The data of entry ``key`` when it is intact (see the module docstring), else None."""
    folder = _folder()
    if folder is None:
        return None
    target, sidecar = _paths(folder, kind, key)
    data = _read_private(target, MAX_ENTRY_BYTES)
    recorded = _read_private(sidecar, 256)
    if data is None or recorded is None:
        if target.exists() or sidecar.exists():
            log.info("the cached %s is incomplete or not a private file: deriving it again",
                     target.name)
        return None
    if hashlib.sha256(data).hexdigest() != recorded.decode("ascii", "replace").strip():
        log.info("the cached %s does not match its recorded SHA-256 (truncated or replaced): "
                 "deriving it again", target.name)
        return None
    try:
        doc = json.loads(data)
    except (ValueError, RecursionError):
        doc = None
    if not (isinstance(doc, dict) and doc.get("format") == FORMAT and doc.get("kind") == kind
            and doc.get("key") == key and isinstance(doc.get("data"), dict)):
        log.info("the cached %s is not an entry of this key: deriving it again", target.name)
        return None
    return untag_floats(doc["data"])


def store(kind: str, key: str, data: dict) -> None:
    """Write entry ``key`` (atomically, 0600, its SHA-256 beside it); a failure only logs."""
    folder = _folder()
    if folder is None:
        return
    target, sidecar = _paths(folder, kind, key)
    payload = json.dumps({"format": FORMAT, "kind": kind, "key": key, "data": tag_floats(data)},
                         allow_nan=False, sort_keys=True).encode()
    tmps: list[str] = []
    try:
        for path, content in ((sidecar, (hashlib.sha256(payload).hexdigest() + "\n").encode()),
                              (target, payload)):
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=".sym-", suffix=".tmp")
            tmps.append(tmp)
            with os.fdopen(fd, "wb") as fh:  # mkstemp: mode 0600
                fh.write(content)
            os.replace(tmp, path)
            tmps.remove(tmp)
    except OSError as exc:
        log.debug("cannot store %s in the symbolic cache (%s)", target.name, exc)
    finally:
        for tmp in tmps:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


# -- C ------------------------------------------------------------------------------------
def check_c_expression(text: str, arrays: dict, names: frozenset = frozenset(),
                       temporaries: bool = False) -> None:
    """EntryError unless ``text`` is a C expression of numbers, the operators of the C99
    printer (arithmetic, comparisons, ``?:``, ``&&``, ``||``, ``!``), calls of :data:`<math.h>
    functions <_C_FUNCTIONS>`, elements ``a[k]`` of the ``arrays`` {name: size} with
    0 <= k < size, the scalar ``names`` and (with ``temporaries``) the printer's ``fz_t<k>``:
    no statement, comment, string, macro, trigraph, line splice, other identifier or element
    outside its array can reach the generated code from a cache entry."""
    if not isinstance(text, str) or not _C_CHARS.fullmatch(text) or _C_UNSAFE.search(text):
        raise EntryError("not a C expression")
    pos, end = 0, len(text.rstrip())
    while pos < end:
        tok = _C_TOKEN.match(text, pos)
        if tok is None or tok.end() == pos:
            raise EntryError(f"unexpected C text at {text[pos:pos + 20]!r}")
        pos = tok.end()
        if tok["ref"] is not None and tok["ref"] not in arrays:
            raise EntryError(f"unknown array {tok['ref']!r}")
        if tok["ref"] is not None and not int(tok["index"]) < arrays[tok["ref"]]:
            raise EntryError(f"{tok['ref']}[{tok['index']}] is outside the array (size "
                             f"{arrays[tok['ref']]})")
        name = tok["name"]
        if name is not None and name not in names and name not in _C_FUNCTIONS \
                and name not in _C_UNIT and not (
                temporaries and re.fullmatch(r"fz_t\d+", name)):
            raise EntryError(f"unknown identifier {name!r}")


_C_STATEMENT = re.compile(r"    (?:const double (?P<tmp>fz_t\d+)|out\[(?P<out>\d+)\]) = "
                          r"(?P<expr>.*);", re.S | re.A)


def check_c_statements(lines, arrays: dict, names: frozenset, outputs: int) -> None:
    """EntryError unless ``lines`` are the statements :func:`fuzzysmc._ccode.c_lines` writes
    (``const double fz_t<k> = EXPR;`` then ``out[i] = EXPR;`` for every output in order), each
    EXPR checked by :func:`check_c_expression`."""
    if not isinstance(lines, list) or not all(isinstance(line, str) for line in lines):
        raise EntryError("not a list of C statements")
    outs = []
    for line in lines:
        found = _C_STATEMENT.fullmatch(line)
        if found is None:
            raise EntryError(f"not a generated C statement: {line[:40]!r}")
        if found["out"] is not None:
            outs.append(int(found["out"]))
        check_c_expression(found["expr"], arrays, names, temporaries=True)
    if outs != list(range(outputs)):
        raise EntryError("the outputs are not assigned once each, in order")


# -- NumPy evaluators ---------------------------------------------------------------------
@functools.lru_cache(maxsize=1)
def _namespace() -> dict:
    import numpy as np

    return {name: getattr(np, name) for name in _NUMPY_NAMES if hasattr(np, name)}


def _checked_tree(source: str, nargs: int) -> tuple[ast.Module, tuple[str, ...]]:
    """The syntax tree of a generated evaluator and its argument names; EntryError unless it
    is ``def _lambdifygenerated(a0, ..., a<nargs-1>): return EXPR`` with EXPR arithmetic
    (+ - * / **, unary -), numbers, lists, tuples, the arguments and calls of allowed NumPy
    functions."""
    if not isinstance(source, str) or len(source) > MAX_ENTRY_BYTES:
        raise EntryError("not a source text")
    try:
        tree = ast.parse(source, mode="exec")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise EntryError("not valid Python") from None
    if len(tree.body) != 1 or not isinstance(tree.body[0], ast.FunctionDef):
        raise EntryError("not one function")
    fdef = tree.body[0]
    a = fdef.args
    if (fdef.name != _FUNC_NAME or fdef.decorator_list or fdef.returns is not None
            or getattr(fdef, "type_params", None) or a.posonlyargs or a.kwonlyargs
            or a.vararg or a.kwarg or a.defaults or a.kw_defaults or len(a.args) != nargs
            or any(arg.annotation is not None for arg in a.args)):
        raise EntryError("not the generated function's signature")
    args = tuple(arg.arg for arg in a.args)
    names = _namespace()
    if len(set(args)) != nargs:
        raise EntryError("argument names repeat")
    if len(fdef.body) != 1 or not isinstance(fdef.body[0], ast.Return) \
            or fdef.body[0].value is None:
        raise EntryError("not a single return")
    allowed = set(args)
    for node in ast.walk(fdef.body[0].value):
        if isinstance(node, ast.BinOp):
            # no list repetition ([0] * 10**12) and no arithmetic on constants alone
            # (9**9**9**9): the printer folds constants, a forged entry could hang the load
            ok = isinstance(node.op, _BINOPS) and not any(
                isinstance(side, ast.List | ast.Tuple) for side in (node.left, node.right)) \
                and not (isinstance(node.op, ast.Pow | ast.Mult) and _constant_only(node))
        elif isinstance(node, ast.UnaryOp):
            ok = isinstance(node.op, _UNARYOPS)
        elif isinstance(node, ast.Call):
            ok = isinstance(node.func, ast.Name) and node.func.id in names \
                and node.func.id not in allowed and callable(names[node.func.id]) \
                and all(k.arg == "default" for k in node.keywords)  # select's; never out=
        elif isinstance(node, ast.Name):
            ok = isinstance(node.ctx, ast.Load) and (node.id in allowed or node.id in names)
        elif isinstance(node, ast.Constant):
            ok = type(node.value) in (int, float, complex)
        elif isinstance(node, ast.List | ast.Tuple):
            ok = isinstance(node.ctx, ast.Load)
        else:
            ok = isinstance(node, ast.Load | ast.keyword | ast.operator | ast.unaryop)
        if not ok:
            raise EntryError(f"{type(node).__name__} is not allowed in a cached evaluator")
    return tree, args


def _constant_only(node: ast.AST) -> bool:
    """Whether ``node`` holds no name (an expression of constants)."""
    return not any(isinstance(n, ast.Name) for n in ast.walk(node))


def _used_names(tree: ast.Module, args: tuple[str, ...]) -> set[str]:
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and n.id not in args}


def numpy_function(source: str, nargs: int) -> Callable:
    """The evaluator of a checked generated source (see :func:`_checked_tree`), compiled and
    run without builtins, its names bound to NumPy's objects.

    Raises
    ------
    EntryError
        When the source is not such an evaluator.
    """
    tree, _ = _checked_tree(source, nargs)
    try:
        code = compile(tree, "<fuzzysmc symbolic cache>", "exec")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise EntryError("does not compile") from None
    scope: dict = {"__builtins__": {}}
    scope.update(_namespace())
    exec(code, scope)  # checked above: one function definition, nothing runs
    return scope[_FUNC_NAME]


def portable(fn: Callable, nargs: int) -> tuple[Callable, str | None]:
    """``(evaluator, source)`` of a function lambdify generated: the evaluator compiled from
    its source as a warm load compiles it, or ``(fn, None)`` when the source is not cacheable
    (then ``fn`` itself is used and nothing is stored).

    Cacheable: the source passes :func:`_checked_tree` and every NumPy name it uses is the
    object lambdify's namespace bound it to (so both compute the same bits).
    """
    import inspect

    try:
        source = inspect.getsource(fn)
        tree, args = _checked_tree(source, nargs)
        scope, names = getattr(fn, "__globals__", {}), _namespace()
        if any(scope.get(n, _MISSING) is not names[n] for n in _used_names(tree, args)):
            raise EntryError("a NumPy name is bound to another object than lambdify's")
        return numpy_function(source, nargs), source
    except (OSError, TypeError, EntryError) as exc:
        log.debug("not caching a generated evaluator: %s", exc)
        return fn, None


_MISSING = object()
