"""Files: atomic writes with ordinary permissions, output folders that own what they write.

Output folder policy (README, "Output folders"):

* fuzzysmc writes only files it owns: every output folder holds ``.fuzzysmc-owned.json``, the
  kind of output (``simulate``, ``reproduce``, ``compare``, ``campaign``, ...) and the list of
  files fuzzysmc wrote there;
* it never deletes or overwrites a file it did not write (an attempt is an
  :class:`~fuzzysmc.errors.OutputError`, exit 2);
* it refuses a non-empty folder that is not its own output of the same kind, unless
  ``force=True`` (``--force``), and even then leaves the other files alone;
* the folder is checked before any work: creatable, a folder (not a file, not below a file),
  writable; it is created with the first file written, so a refused run leaves nothing;
* files are written to a temporary file in the same folder (prefix ``.fuzzysmc-tmp-``) and
  renamed into place, with permissions 0666 minus the umask (0644 under the usual umask).
"""

from __future__ import annotations

import json
import os
import tempfile
import threading
from pathlib import Path

from ._json import dumps
from .errors import OutputError

__all__ = ["write_json_atomic", "write_text_atomic", "write_bytes_atomic", "cache_dir",
           "OutputFolder", "OWNER_FILE", "TMP_PREFIX"]

OWNER_FILE = ".fuzzysmc-owned.json"
TMP_PREFIX = ".fuzzysmc-tmp-"


def _file_mode() -> int:
    """0666 minus the process's umask at the time of the write. Read from /proc where there is
    one: setting the umask to learn it would change it for the other threads for a moment."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


_ACTIVE: dict[Path, OutputFolder] = {}
_ACTIVE_LOCK = threading.RLock()


def _owner_of(path: Path) -> OutputFolder | None:
    with _ACTIVE_LOCK:
        for parent in (path.parent, *path.parent.parents):
            folder = _ACTIVE.get(parent)
            if folder is not None:
                return folder
    return None


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write bytes to ``path`` atomically; a reader sees the old file or the whole new one.

    Inside an open :class:`OutputFolder` the write is refused when it would replace a file
    fuzzysmc did not write there, and the file is recorded as owned.
    """
    path = Path(path).absolute()
    owner = _owner_of(path)
    if owner is not None:
        owner.check_write(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f"{TMP_PREFIX}{path.name}.",
                                   suffix=".tmp")
    except OSError as exc:
        raise OutputError(f"{path}: cannot write ({exc.strerror or exc})", argument="output") \
            from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, _file_mode())
        os.replace(tmp, path)
    except OSError as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise OutputError(f"{path}: cannot write ({exc.strerror or exc})", argument="output") \
            from None
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    if owner is not None:
        owner.record(path)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write UTF-8 text to ``path`` atomically."""
    write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: str | os.PathLike, data) -> None:
    """Write strict JSON (non-finite numbers as null) to ``path`` atomically."""
    write_text_atomic(path, dumps(data, indent=2) + "\n")


def cache_dir(sub: str) -> Path:
    """``FUZZYSMC_CACHE`` (default ``~/.cache/fuzzysmc``) / ``sub``, created if missing."""
    root = os.environ.get("FUZZYSMC_CACHE") or os.path.join(Path.home(), ".cache", "fuzzysmc")
    path = Path(root) / sub
    path.mkdir(parents=True, exist_ok=True)
    return path


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


class OutputFolder:
    """An output folder under the policy of the module docstring (a context manager).

    Parameters
    ----------
    path : path-like
    kind : str
        The kind of output it holds.
    force : bool
        Write into a non-empty folder that is not fuzzysmc's output of this kind (other files
        are still never replaced).
    """

    def __init__(self, path: str | os.PathLike, kind: str, *, force: bool = False):
        self.path = Path(path).absolute()
        self.kind = kind
        self.force = force
        self.owned: set[str] = set()
        self.previous_kind: str | None = None

    # -- preflight -----------------------------------------------------------------------
    def _fail(self, why: str) -> OutputError:
        return OutputError(f"{self.path}: {why}", argument="out")

    def open(self) -> OutputFolder:
        """Check the folder (nothing is created before the first file), read its ownership
        record, register it."""
        for parent in (self.path, *self.path.parents):
            if parent.exists() and not parent.is_dir():
                where = "is a file" if parent == self.path else f"is below the file {parent}"
                raise self._fail(f"{where}, not a folder; choose another --out")
        if self.path.exists():
            self._check_contents()
        self._probe()
        with _ACTIVE_LOCK:
            _ACTIVE[self.path] = self
        return self

    def _probe(self) -> None:
        """Create the folder and a file in it, then remove what was created: creatable and
        writable (permission bits alone do not tell, e.g. for root or read-only mounts)."""
        created = [p for p in (self.path, *self.path.parents) if not p.exists()]
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(dir=self.path, prefix=TMP_PREFIX)
            os.close(fd)
            os.unlink(probe)
        except OSError as exc:
            raise self._fail(f"cannot write there ({exc.strerror or exc})") from None
        finally:
            for p in created:  # nearest first: leave nothing behind
                try:
                    p.rmdir()
                except OSError:
                    break

    def _check_contents(self) -> None:
        record = self.path / OWNER_FILE
        if record.exists():
            try:
                data = json.loads(record.read_text())
                self.previous_kind = str(data["kind"])
                self.owned = {str(f) for f in data.get("files", [])}
            except (OSError, ValueError, KeyError, TypeError):
                raise self._fail(f"its {OWNER_FILE} is unreadable; choose another --out") from None
            if self.previous_kind != self.kind and not self.force:
                raise self._fail(f"holds a fuzzysmc {self.previous_kind} output, not "
                                 f"{_article(self.kind)} {self.kind} output; choose another "
                                 "--out (or --force)")
            return
        others = sorted(p.name for p in self.path.iterdir())
        if others and not self.force:
            raise self._fail(f"is not empty and not a fuzzysmc output ({len(others)} entries, "
                             f"e.g. {others[0]!r}); choose another --out (or --force: fuzzysmc "
                             "then adds its files and touches no other)")

    def close(self) -> None:
        with _ACTIVE_LOCK:
            if _ACTIVE.get(self.path) is self:
                del _ACTIVE[self.path]

    def __enter__(self) -> OutputFolder:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    # -- writes ----------------------------------------------------------------------------
    def _rel(self, path: Path) -> str:
        return str(path.relative_to(self.path))

    def owns(self, path: str | os.PathLike) -> bool:
        """Whether fuzzysmc wrote ``path`` (absolute, or relative to the folder)."""
        path = Path(path)
        path = path if path.is_absolute() else self.path / path
        return self._rel(path.absolute()) in self.owned

    def check_write(self, path: Path) -> None:
        rel = self._rel(path)
        if path.exists() and rel not in self.owned:
            raise self._fail(f"would replace {rel}, a file fuzzysmc did not write; move it away "
                             "or choose another --out")
        if path.is_dir():
            raise self._fail(f"would replace the folder {rel} with a file")

    def check_writes(self, names) -> None:
        """Check every file a command will write before it writes the first (a refusal then
        leaves nothing behind)."""
        for name in names:
            self.check_write(self.path / name)

    def record(self, path: Path) -> None:
        rel = self._rel(path)
        if rel not in self.owned and rel != OWNER_FILE:
            self.owned.add(rel)
            self._save()

    def makedirs(self, sub: str) -> Path:
        """Create the sub-folder ``sub`` (fuzzysmc's own) and return it."""
        target = self.path / sub
        if target.exists() and not target.is_dir():
            raise self._fail(f"{sub} is a file, not a folder")
        target.mkdir(parents=True, exist_ok=True)
        return target

    def _save(self) -> None:
        self.path.mkdir(parents=True, exist_ok=True)
        data = json.dumps({"kind": self.kind, "files": sorted(self.owned)}, indent=2) + "\n"
        fd, tmp = tempfile.mkstemp(dir=self.path, prefix=TMP_PREFIX, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(data)
        os.chmod(tmp, _file_mode())
        os.replace(tmp, self.path / OWNER_FILE)
