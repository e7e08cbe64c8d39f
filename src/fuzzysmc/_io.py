"""Files: atomic writes with ordinary permissions, output folders that own what they write.

Output folder policy (README, "Output folders"):

* every path fuzzysmc writes, reads back or removes stays inside the folder given as ``--out``:
  no symbolic link below it is followed, at any depth (a link where a file or a sub-folder of
  fuzzysmc's would be is refused, dangling or not); ``--out`` itself may be a link the user
  made, and is resolved once when the folder is opened;
* fuzzysmc writes only files it owns: ``.fuzzysmc-owned.json`` records, for every file
  fuzzysmc wrote there, its size and SHA-256 (and those of the version before, which a kill
  between the record's update and the rename leaves in place); a file is replaced only while
  it still has one of them (a record edited to name a user's file, or a file changed since,
  is not fuzzysmc's), and nothing else is ever replaced or deleted (an
  :class:`~fuzzysmc.errors.OutputError`, exit 2);
* one command at a time: ``.fuzzysmc-lock`` is held (``flock``) for the whole command; a
  second command is refused with the holder's PID; a lock left by a process that died is
  taken over (the kernel released it with the process);
* every refusal happens before any work or write: the folder is checked when it is opened
  (a folder, not below a file, writable), and so is every file the command may write (its
  ``outputs`` patterns): a non-empty folder that is not fuzzysmc's output of the same kind
  is refused unless ``force=True`` (``--force``), and even then every user file whose name the
  command would write is refused at once; a refused command leaves nothing behind (folders it
  created are removed again);
* files are written to a temporary file in the same folder (prefix ``.fuzzysmc-tmp-``) and
  renamed into place, with permissions 0666 minus the umask (0644 under the usual umask);
  the record is updated before the rename, so a record never misses a file of fuzzysmc's.
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import hashlib
import json
import logging
import os
import re
import socket
import stat
import tempfile
import threading
from pathlib import Path

from ._json import dumps, read_json
from .errors import FuzzySMCError, InputError, MachineError, OutputError, machine_error

__all__ = ["write_json_atomic", "write_text_atomic", "write_bytes_atomic", "cache_dir",
           "OutputFolder", "OWNER_FILE", "LOCK_FILE", "TMP_PREFIX", "RECORD_FORMAT"]

log = logging.getLogger(__name__)

OWNER_FILE = ".fuzzysmc-owned.json"
LOCK_FILE = ".fuzzysmc-lock"
TMP_PREFIX = ".fuzzysmc-tmp-"
#: format of the ownership record (1: names only, before checksums; refused)
RECORD_FORMAT = 2
_SHA = re.compile(r"[0-9a-f]{64}")
#: a record or lock file larger than this is not fuzzysmc's
_MAX_RECORD_BYTES = 4 * 1024 * 1024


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


def _atomic_write(path: Path, data: bytes, *, before_replace=None) -> None:
    """Temporary file in ``path``'s folder, then ``os.replace``; ``before_replace()`` runs
    between the two (the ownership record). OSErrors become fuzzysmc errors (a full disk: a
    :class:`~fuzzysmc.errors.MachineError`)."""
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f"{TMP_PREFIX}{path.name}.",
                                   suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, _file_mode())
        if before_replace is not None:
            before_replace()
        os.replace(tmp, path)
        tmp = None
    except FuzzySMCError:  # the record's own error (a MachineError is an OSError too)
        raise
    except OSError as exc:
        raise machine_error(exc, f"write {path}") from None
    finally:
        if tmp is not None and os.path.lexists(tmp):
            os.unlink(tmp)


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write bytes to ``path`` atomically; a reader sees the old file or the whole new one.

    Inside an open :class:`OutputFolder` the write is refused when it would replace a file
    fuzzysmc did not write there (or follow a link), and the file is recorded as owned.
    """
    path = Path(path).absolute()
    owner = _owner_of(path)
    if owner is not None:
        owner.write(path, data)
    else:
        _atomic_write(path, data)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write UTF-8 text to ``path`` atomically."""
    write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: str | os.PathLike, data) -> None:
    """Write strict JSON (non-finite numbers as null) to ``path`` atomically."""
    write_text_atomic(path, dumps(data, indent=2) + "\n")


def cache_dir(sub: str) -> Path:
    """``FUZZYSMC_CACHE`` (default ``~/.cache/fuzzysmc``) / ``sub``: created 0700 if missing,
    and refused when it is not a folder of this user's that only this user can write (others
    could place a library there that fuzzysmc would load).

    Raises
    ------
    MachineError
        With what to do (set ``FUZZYSMC_CACHE`` to a folder of your own).
    """
    given = os.environ.get("FUZZYSMC_CACHE")
    root = given or os.path.join(Path.home(), ".cache", "fuzzysmc")
    where = f"FUZZYSMC_CACHE={given}" if given else f"the cache folder {root}"
    path = Path(root) / sub
    advice = "set FUZZYSMC_CACHE to a folder of your own that you can write"
    try:
        path.mkdir(parents=True, exist_ok=True, mode=0o700)
        st = os.stat(path)
    except OSError as exc:
        raise MachineError(f"{where}: cannot use {path} for the compiled kernels "
                           f"({exc.strerror or exc}); {advice}") from None
    if not stat.S_ISDIR(st.st_mode):
        raise MachineError(f"{where}: {path} is not a folder; {advice}")
    if hasattr(os, "getuid") and (st.st_uid != os.getuid() or st.st_mode & 0o022):
        raise MachineError(f"{where}: {path} can be written by other users (mode "
                           f"{stat.S_IMODE(st.st_mode):o}, owner uid {st.st_uid}); run "
                           f"'chmod 700 {path}' or {advice}")
    if not os.access(path, os.W_OK | os.X_OK):
        raise MachineError(f"{where}: {path} is not writable; {advice}")
    return path


def sha256_file(path: Path) -> str | None:
    """SHA-256 of a regular file, not following a link (None when it is not one)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return None
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            return None
        h = hashlib.sha256()
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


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
    outputs : sequence of str
        ``fnmatch`` patterns of every file the command may write, relative to the folder
        (``"chunks/chunk-*.parquet"``); they are checked when the folder is opened, and a write
        of any other name is a bug of fuzzysmc (``RuntimeError``). Empty: not declared.
    """

    def __init__(self, path: str | os.PathLike, kind: str, *, force: bool = False,
                 outputs=()):
        self.given = Path(path)
        self.path = Path(path).absolute()
        self.kind = kind
        self.force = force
        self.outputs = tuple(outputs)
        self.files: dict[str, dict] = {}
        self.previous_kind: str | None = None
        self._lock_fd: int | None = None
        self._identity: tuple[int, int] | None = None
        self._created: list[Path] = []
        self._wrote = False

    # -- preflight -----------------------------------------------------------------------
    def _fail(self, why: str) -> OutputError:
        return OutputError(f"{self.path}: {why}", argument="out")

    def open(self) -> OutputFolder:
        """Check the folder, take its lock, read and verify its ownership record, check every
        declared output, register it. Nothing of the user's is touched; on a refusal the folders
        created for the lock are removed again."""
        for parent in (self.path, *self.path.parents):
            if parent.exists() and not parent.is_dir():
                where = "is a file" if parent == self.path else f"is below the file {parent}"
                raise self._fail(f"{where}, not a folder; choose another out folder")
        try:
            self._create()
            self.path = Path(os.path.realpath(self.path))  # --out itself may be a link
            st = os.stat(self.path)
            self._identity = (st.st_dev, st.st_ino)
            self._lock()
            if any(e.name != LOCK_FILE for e in os.scandir(self.path)):
                self._check_contents()
            self._check_outputs()
        except BaseException:
            self._release()
            raise
        with _ACTIVE_LOCK:
            _ACTIVE[self.path] = self
            _ACTIVE[self.given.absolute()] = self  # writes may name the folder as it was given
        return self

    def _create(self) -> None:
        missing = [p for p in (self.path, *self.path.parents) if not p.exists()]
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            self._created = [p for p in missing if p.exists()]
            raise self._fail(f"cannot write there ({exc.strerror or exc})") from None
        self._created = missing  # nearest first

    def _lock(self) -> None:
        """Hold ``LOCK_FILE`` (flock) for the command; refuse when another process holds it."""
        import fcntl

        lock = self.path / LOCK_FILE
        if os.path.lexists(lock):
            self._check_lock_file(lock)
        for _ in range(5):
            try:
                fd = os.open(lock, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0)
                             | getattr(os, "O_CLOEXEC", 0), 0o644)
            except OSError as exc:
                if exc.errno in (errno.ENOSPC, errno.EDQUOT):
                    raise machine_error(exc, f"write {lock}") from None
                raise self._fail(f"cannot write there ({exc.strerror or exc})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = _lock_holder(fd)
                os.close(fd)
                raise self._fail(f"is in use by another fuzzysmc command ({holder}); wait for "
                                 "it to finish or choose another out folder") from None
            try:
                same = os.path.samestat(os.fstat(fd), os.lstat(lock))
            except OSError:
                same = False
            if same:  # not a file another process unlinked while we waited for it
                break
            os.close(fd)
        else:  # pragma: no cover - five races in a row
            raise self._fail("its lock keeps changing; is another fuzzysmc running there?")
        self._lock_fd = fd
        info = json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                           "kind": self.kind}).encode()
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, info, 0)
        except OSError as exc:
            raise machine_error(exc, f"write {lock}") from None

    def _check_lock_file(self, lock: Path) -> None:
        """An existing lock file must be fuzzysmc's (a regular file holding its small JSON)."""
        try:
            st = os.lstat(lock)
            text = b""
            if stat.S_ISREG(st.st_mode) and st.st_size <= 4096:
                with open(lock, "rb") as fh:
                    text = fh.read(4097)
            info = json.loads(text) if text else {}
            ok = stat.S_ISREG(st.st_mode) and isinstance(info, dict) and (
                not text or isinstance(info.get("pid"), int))
        except (OSError, ValueError, TypeError):
            ok = False
        if not ok:
            raise self._fail(f"holds {LOCK_FILE}, which fuzzysmc did not write; move it away "
                             "or choose another out folder")

    def _same_folder(self) -> bool:
        """Whether ``self.path`` is still the folder that was opened (not moved away and
        replaced by another folder or a link while the command ran)."""
        try:
            st = os.lstat(self.path)
        except OSError:
            return False
        return stat.S_ISDIR(st.st_mode) and (st.st_dev, st.st_ino) == self._identity

    def _check_same_folder(self) -> None:
        """Refuse to write once the opened folder has been moved away or replaced."""
        if self._identity is not None and not self._same_folder():
            raise self._fail("the folder was moved or replaced while the command ran; "
                             "nothing more is written")

    def _release(self) -> None:
        if self._lock_fd is not None:
            if self._same_folder():  # never the lock file of another folder
                with contextlib.suppress(OSError):
                    os.unlink(self.path / LOCK_FILE)
            os.close(self._lock_fd)
            self._lock_fd = None
        for p in self._created:  # nearest first: leave nothing behind of an unused folder
            try:
                p.rmdir()
            except OSError:
                break

    def _check_contents(self) -> None:
        record = self.path / OWNER_FILE
        if os.path.lexists(record):
            self._read_record(record)
            if self.previous_kind != self.kind and not self.force:
                raise self._fail(f"holds a fuzzysmc {self.previous_kind} output, not "
                                 f"{_article(self.kind)} {self.kind} output; choose another "
                                 "out folder (or force=True)")
            return
        others = sorted(e.name for e in os.scandir(self.path) if e.name != LOCK_FILE)
        if others and not self.force:
            raise self._fail(f"is not empty and not a fuzzysmc output ({len(others)} entries, "
                             f"e.g. {others[0]!r}); choose another out folder (or force=True: fuzzysmc "
                             "then adds its files and touches no other)")

    def _read_record(self, record: Path) -> None:
        """Read and validate the ownership record (never trusted: each file is verified
        against its checksum when it is to be replaced or read back)."""
        bad = f"its {OWNER_FILE} is not a record fuzzysmc wrote"
        if os.path.islink(record):
            raise self._fail(f"{bad} (a link); choose another out folder")
        try:
            data = read_json(record, what="ownership record", max_bytes=_MAX_RECORD_BYTES,
                             regular_only=True)
        except InputError as exc:
            raise self._fail(f"{bad} ({exc.detail}); choose another out folder") from None
        files = data.get("files")
        if data.get("format") != RECORD_FORMAT or not isinstance(data.get("kind"), str) \
                or not isinstance(files, dict):
            raise self._fail(f"{bad} (format {RECORD_FORMAT} with 'kind' and 'files' expected; "
                             "an older fuzzysmc wrote it without checksums); choose another "
                             "out folder")
        for rel, entry in files.items():
            previous = entry.get("previous") if isinstance(entry, dict) else None
            if not (_safe_relative(rel) and _version_ok(entry)
                    and (previous is None or _version_ok(previous))):
                raise self._fail(f"{bad} (entry {rel[:80]!r}); choose another out folder")
        self.previous_kind = data["kind"]
        self.files = {rel: {"size": e["size"], "sha256": e["sha256"],
                            "kind": str(e.get("kind", data["kind"])),
                            **({"previous": {"size": e["previous"]["size"],
                                             "sha256": e["previous"]["sha256"]}}
                               if e.get("previous") else {})}
                      for rel, e in files.items()}

    def _check_outputs(self) -> None:
        """Every existing entry the command may write must be fuzzysmc's own, unchanged."""
        if not self.outputs:
            return
        for root, dirs, names in os.walk(self.path):  # os.walk does not follow links
            base = Path(root)
            for name in [*names, *dirs]:
                path = base / name
                rel = self._rel(path)
                if rel in (OWNER_FILE, LOCK_FILE) or not self._declared(rel):
                    continue
                if name in dirs and not path.is_symlink():
                    continue  # a sub-folder of fuzzysmc's (its files are checked one by one)
                self.check_write(path)

    def close(self) -> None:
        with _ACTIVE_LOCK:
            for key in (self.path, self.given.absolute()):
                if _ACTIVE.get(key) is self:
                    del _ACTIVE[key]
        if self._wrote:
            self._created = []
        self._release()

    def __enter__(self) -> OutputFolder:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    # -- ownership -------------------------------------------------------------------------
    def _rel(self, path: Path) -> str:
        """``path`` relative to the folder (named as resolved, or as it was given)."""
        for base in (self.path, self.given.absolute()):
            try:
                return Path(path).relative_to(base).as_posix()
            except ValueError:
                continue
        raise self._fail(f"would write {path}, which is outside the folder")

    def _declared(self, rel: str) -> bool:
        return any(fnmatch.fnmatchcase(rel, pat) for pat in self.outputs)

    def _no_link_below(self, path: Path) -> None:
        """No component from the folder down to ``path`` is a symbolic link (dangling or not)."""
        rel = Path(self._rel(path))
        current = self.path
        for part in rel.parts:
            current = current / part
            if current.is_symlink():
                raise self._fail(f"{self._rel(current)} is a symbolic link; fuzzysmc follows "
                                 "none inside its output folder: remove it or choose another "
                                 "out folder")

    def owns(self, path: str | os.PathLike, *, sha256: str | None = None) -> bool:
        """Whether ``path`` (absolute, or relative to the folder) is a regular file fuzzysmc
        wrote here and that still has the size and SHA-256 the record holds: the version
        written last, or the one before it (the record is updated before the rename, so a
        process killed between the two leaves the previous version in place). ``sha256``:
        and it is that version (one hash of the file answers both)."""
        path = Path(path)
        path = path if path.is_absolute() else self.path / path
        rel = self._rel(path.absolute())
        entry = self.files.get(rel)
        if entry is None:
            return False
        try:
            self._no_link_below(path)
            st = os.lstat(path)
        except (OSError, OutputError):
            return False
        versions = [entry, *([entry["previous"]] if entry.get("previous") else [])]
        if not stat.S_ISREG(st.st_mode) or st.st_size not in {v["size"] for v in versions}:
            return False
        digest = sha256_file(path)
        if sha256 is not None and digest != sha256:
            return False
        return any(digest == v["sha256"] and st.st_size == v["size"] for v in versions)

    def check_write(self, path: Path) -> None:
        """Refuse to write ``path`` unless it is inside, reached through no link, declared, and
        new or fuzzysmc's own unchanged file."""
        rel = self._rel(path)
        self._check_same_folder()
        if rel in (OWNER_FILE, LOCK_FILE) or Path(rel).name.startswith(TMP_PREFIX):
            raise self._fail(f"{rel} is a name fuzzysmc keeps for itself")
        if self.outputs and not self._declared(rel):
            raise RuntimeError(f"fuzzysmc bug: {rel} is not among the declared outputs of "
                               f"{self.kind}")
        self._no_link_below(path)
        if os.path.isdir(path):
            raise self._fail(f"would replace the folder {rel} with a file")
        if os.path.lexists(path) and not self.owns(path):
            changed = " (or changed since fuzzysmc wrote it)" if rel in self.files else ""
            raise self._fail(f"would replace {rel}, a file fuzzysmc did not write{changed}; "
                             "move it away or choose another out folder")

    def check_writes(self, names) -> None:
        """Check every file a command will write before it writes the first (a refusal then
        leaves nothing behind)."""
        for name in names:
            self.check_write(self.path / name)

    def write(self, path: Path, data: bytes) -> None:
        """Write ``data`` to ``path`` (inside) atomically, recorded with its checksum before
        it is renamed into place."""
        path = self.path / self._rel(Path(path).absolute())  # through the resolved folder
        self.check_write(path)
        rel = self._rel(path)
        previous = self.files.get(rel)
        entry = {"size": len(data), "sha256": hashlib.sha256(data).hexdigest(),
                 "kind": self.kind}
        if previous is not None and os.path.lexists(path):  # the version still in place
            current = sha256_file(path)
            if current is not None:
                entry["previous"] = {"size": os.lstat(path).st_size, "sha256": current}

        def record():
            self.files[rel] = entry
            self._save()

        try:
            _atomic_write(path, data, before_replace=record)
        except BaseException:
            if self.files.get(rel) is entry:  # the record was written, the file was not
                if previous is None:
                    self.files.pop(rel)
                else:
                    self.files[rel] = previous
                with contextlib.suppress(OSError, OutputError, MachineError):
                    self._save()
            raise
        self._wrote = True

    def makedirs(self, sub: str) -> Path:
        """Create the sub-folder ``sub`` (fuzzysmc's own, reached through no link)."""
        target = self.path / sub
        self._check_same_folder()
        self._no_link_below(target)
        if target.exists() and not target.is_dir():
            raise self._fail(f"{sub} is a file, not a folder")
        try:
            target.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise machine_error(exc, f"create {target}") from None
        self._wrote = True
        return target

    def remove_temporaries(self, sub: str = "") -> None:
        """Remove fuzzysmc's own leftover temporaries (regular files named
        ``.fuzzysmc-tmp-<name>.<random>.tmp``) in the folder or its sub-folder ``sub``."""
        where = self.path / sub if sub else self.path
        if sub:
            self._no_link_below(where)
        if not where.is_dir():
            return
        for entry in os.scandir(where):
            if entry.name.startswith(TMP_PREFIX) and entry.name.endswith(".tmp") \
                    and entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)

    def _save(self) -> None:
        data = json.dumps({"format": RECORD_FORMAT, "kind": self.kind,
                           "files": dict(sorted(self.files.items()))}, indent=2) + "\n"
        record = self.path / OWNER_FILE
        if os.path.islink(record):
            raise self._fail(f"{OWNER_FILE} is a symbolic link; choose another out folder")
        _atomic_write(record, data.encode())


def _version_ok(entry) -> bool:
    """A record entry (or its ``previous``): ``{"size": int >= 0, "sha256": 64 hex}``."""
    return (isinstance(entry, dict) and isinstance(entry.get("size"), int)
            and not isinstance(entry.get("size"), bool) and entry["size"] >= 0
            and isinstance(entry.get("sha256"), str) and bool(_SHA.fullmatch(entry["sha256"])))


def _safe_relative(rel) -> bool:
    """A record entry names a path inside the folder: relative, no '..', no empty part."""
    if not isinstance(rel, str) or not rel or len(rel) > 1024 or "\0" in rel:
        return False
    parts = rel.split("/")
    return not rel.startswith("/") and all(p not in ("", ".", "..") for p in parts)


def _lock_holder(fd: int) -> str:
    try:
        info = json.loads(os.pread(fd, 4096, 0) or b"{}")
        return f"process {int(info['pid'])} on {info.get('host', '?')}, {info.get('kind', '?')}"
    except (OSError, ValueError, KeyError, TypeError):
        return "a process that is still starting"
