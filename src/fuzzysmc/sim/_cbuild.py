"""Compile generated C with the system compiler and load it through cffi (ABI mode).

The cache key is the SHA-256 of exactly what the shared library depends on: the generated
source, the compiler's identity (its ``--version`` banner) and the flags. A library is compiled
to a temporary file in the cache folder (``FUZZYSMC_CACHE``/c, default ``~/.cache/fuzzysmc/c``)
and renamed into place, so concurrent processes never see half a file. Nothing cached is
trusted: the folder must be this user's and writable by no one else (0700 when created), and
beside each ``fz_<key>.so`` a ``fz_<key>.sha256`` holds the SHA-256 of the library as it was
compiled; a library is loaded only from the bytes that were hashed (a private copy checked
before ``dlopen``), so a truncated, replaced or foreign library is never loaded: it is
compiled again. cffi releases the GIL
while ``fz_run`` runs, so threads run loops in parallel.

Flags: ``-O3 -fno-tree-vectorize`` (measured on the paper loop: the SLP vectoriser's shuffles
cost 20 % here, 313 against 378 ns/step with -O2), ``-ffp-contract=off`` (no fused multiply-add:
results do not depend on the CPU, a Dask cluster of mixed machines stays bit-identical) and
``-fno-math-errno`` (sqrt is inlined; no result changes).
"""

from __future__ import annotations

import functools
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
import threading
import time
from pathlib import Path

from .._io import cache_dir
from ..errors import MachineError, SimulationError

__all__ = ["COMPILER_FLAGS", "find_compiler", "require_compiler", "load_library", "cffi_for",
           "NoCompilerError"]

log = logging.getLogger(__name__)

class NoCompilerError(SimulationError):
    """No C compiler on this machine (``simulate`` then falls back to the NumPy reference)."""


COMPILER_FLAGS = ("-O3", "-fno-tree-vectorize", "-std=c99", "-fPIC", "-shared", "-ffp-contract=off",
         "-fno-math-errno")
_LOADED: dict[str, object] = {}
_LOCK = threading.Lock()


def cffi_for(cdef: str | None = None):
    """The cffi FFI of ``cdef`` (default: the engine's, :data:`fuzzysmc.sim._cgen.CDEF`)."""
    from ._cgen import CDEF

    return _ffi(CDEF if cdef is None else cdef)


@functools.lru_cache(maxsize=16)
def _ffi(cdef: str):
    import cffi

    f = cffi.FFI()
    f.cdef(cdef)
    return f


@functools.lru_cache(maxsize=4)
def find_compiler(cc: str | None = None) -> tuple[str, str] | None:
    """``(path, identity)`` of the C compiler (``$CC``, else cc, gcc, clang), or None."""
    names = [cc] if cc else [os.environ.get("CC") or "", "cc", "gcc", "clang"]
    for name in names:
        if not name:
            continue
        path = shutil.which(name)
        if path is None:
            continue
        try:
            banner = subprocess.run([path, "--version"], capture_output=True, text=True,
                                    timeout=30).stdout.splitlines()
        except (OSError, subprocess.SubprocessError):
            continue
        return path, (banner[0] if banner else path)
    return None


def require_compiler() -> tuple[str, str]:
    """``(path, identity)`` of the C compiler, or :class:`NoCompilerError` with what to do."""
    comp = find_compiler()
    if comp is None:
        raise NoCompilerError("no C compiler found (set CC, or install gcc or clang): the "
                              "compiled engine needs one")
    return comp


_TRIVIAL = "int fz_trivial(void) { return 0; }\n"


def _run_compiler(compiler: str, source: str, folder: Path, what: str, name: str) -> bytes:
    """Compile ``source`` in a private temporary folder of ``folder`` as ``name``.c; returns
    the library's bytes. The same source always has the same file name (``fz_<key>``), so two
    processes build byte-identical libraries (the name enters the symbol table)."""
    work = None
    try:
        work = Path(tempfile.mkdtemp(dir=folder, prefix=".build-"))
        src, lib = work / f"{name}.c", work / f"{name}.so"
        src.write_text(source)
        try:
            proc = subprocess.run([compiler, *COMPILER_FLAGS, "-o", str(lib), str(src), "-lm"],
                                  capture_output=True, text=True, timeout=600, cwd=work)
        except (OSError, subprocess.SubprocessError) as exc:
            raise MachineError(f"the C compiler {compiler} could not be run ({exc}); set CC "
                               "to a working compiler (gcc or clang)") from None
        if proc.returncode != 0:
            err = proc.stderr.strip().splitlines()
            raise _CompileFailedError(err[0] if err else f"exit code {proc.returncode}")
        return lib.read_bytes()
    except MachineError:  # an OSError too: already says what to do
        raise
    except OSError as exc:
        raise MachineError(f"cannot compile the {what} in {folder} ({exc.strerror or exc}); "
                           "free some space or set FUZZYSMC_CACHE to another folder") from None
    finally:
        if work is not None:
            shutil.rmtree(work, ignore_errors=True)


class _CompileFailedError(Exception):
    pass


def _compile(compiler: str, source: str, target: Path, what: str) -> bytes:
    """Compile ``source`` and store it as ``target`` with its SHA-256 beside it (both
    atomically); returns the library's bytes (this process loads exactly those).

    Raises
    ------
    MachineError
        The compiler fails on a trivial program too: the machine's compiler, not fuzzysmc.
    SimulationError
        The compiler rejects the generated code only (a bug of fuzzysmc).
    """
    try:
        data = _run_compiler(compiler, source, target.parent, what, target.stem)
    except _CompileFailedError as exc:
        try:
            _run_compiler(compiler, _TRIVIAL, target.parent, "test program", "fz_trivial")
        except _CompileFailedError as trivial:
            raise MachineError(f"the C compiler {compiler} fails even on a one-line program "
                               f"({trivial}); set CC to a working compiler (gcc or clang)"
                               ) from None
        raise SimulationError(f"the C compiler rejected the generated {what} (a bug: please "
                              f"report it): {exc}") from None
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=".lib-", suffix=".so")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o700)
        _write_digest(target, hashlib.sha256(data).hexdigest())
        os.replace(tmp, target)
        tmp = None
    except OSError as exc:
        raise MachineError(f"cannot store the compiled {what} in {target.parent} "
                           f"({exc.strerror or exc}); free some space or set FUZZYSMC_CACHE "
                           "to another folder") from None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    return data


def _digest_path(target: Path) -> Path:
    return target.with_suffix(".sha256")


def _write_digest(target: Path, digest: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=".sha-", suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        fh.write(digest + "\n")
    os.replace(tmp, _digest_path(target))


def _verified_bytes(target: Path) -> bytes | None:
    """The cached library's bytes when they have the recorded SHA-256, else None (missing,
    truncated, replaced, no record)."""
    try:
        recorded = _digest_path(target).read_text()[:65].strip()
        data = target.read_bytes()
    except (OSError, UnicodeDecodeError):
        return None
    return data if hashlib.sha256(data).hexdigest() == recorded else None


def _private_copy(target: Path, data: bytes) -> Path:
    """``data`` in a private 0700 folder of the cache: loading it loads exactly the bytes that
    were checked, whatever happens to the cache file meanwhile."""
    try:
        folder = Path(tempfile.mkdtemp(dir=target.parent, prefix=".load-"))
        copy = folder / target.name
        copy.write_bytes(data)
        os.chmod(copy, 0o700)
    except OSError as exc:
        raise MachineError(f"cannot load the compiled kernel from {target.parent} "
                           f"({exc.strerror or exc}); free some space or set FUZZYSMC_CACHE "
                           "to another folder") from None
    return copy


def _dlopen(cdef, copy: Path):
    """dlopen the private copy, then remove it (the mapping stays)."""
    try:
        return cffi_for(cdef).dlopen(str(copy))
    finally:
        shutil.rmtree(copy.parent, ignore_errors=True)


def load_library(source: str, *, what: str = "closed loop", cdef: str | None = None):
    """The loaded library of ``source`` (compiled once per cache key; thread-safe).

    ``cdef``: the declarations cffi needs (default: the engine's ``fz_run``).

    Raises
    ------
    NoCompilerError
        When no C compiler is found (set ``CC`` or install gcc/clang).
    """
    path, identity = require_compiler()
    key = hashlib.sha256("\0".join([source, identity, " ".join(COMPILER_FLAGS), cdef or ""]).encode()
                         ).hexdigest()[:24]
    with _LOCK:
        lib = _LOADED.get(key)
        if lib is not None:
            return lib
        target = cache_dir("c") / f"fz_{key}.so"
        data = _verified_bytes(target)
        if data is None:
            if target.exists():
                log.info("the cached %s does not match its recorded SHA-256 (truncated or "
                         "replaced): compiling it again", target.name)
            t0 = time.perf_counter()
            log.info("compiling the %s (C, %d lines) ...", what, source.count("\n"))
            data = _compile(path, source, target, what)  # loaded from the bytes just built
            log.info("compiled in %.2f s: %s", time.perf_counter() - t0, target.name)
        copy = _private_copy(target, data)
        lib = _dlopen(cdef, copy)
        _LOADED[key] = lib
        return lib
