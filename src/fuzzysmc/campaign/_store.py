"""Campaign directory: Parquet chunks written atomically, a manifest, the plan for ``--resume``.

Layout of ``DIR``::

    manifest.json          campaign key, runs, chunk size, controllers, finished chunks
    plan.json              the designed controllers and options (resume re-uses them)
    chunks/chunk-000000.parquet ...   one per chunk of runs (rows: run x controller)

A chunk is written to a temporary file in ``chunks/`` and renamed into place, so a chunk file
that exists is whole. Its checksum enters the manifest (``pending``) *before* the rename and
``chunks`` after it, so on resume a chunk is used only when the manifest knows its checksum: a
kill between rename and update loses nothing, and a chunk file the campaign did not write is
never used (nor deleted). Only fuzzysmc's own leftover temporaries (``.fuzzysmc-tmp-*``) are
removed. The folder is an :class:`~fuzzysmc._io.OutputFolder` of kind ``campaign``: nothing
below it is reached through a link, and the manifest, the plan and each chunk are read back
only when they are fuzzysmc's own unchanged files (size and SHA-256 of the ownership record),
bounded in size and depth, and checked field by field (:func:`check_manifest`).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path

import numpy as np

from .._io import OutputFolder, write_bytes_atomic, write_json_atomic
from .._json import read_json, tag_floats, untag_floats
from ..errors import InputError, OutputError

__all__ = ["CampaignStore", "FORMAT", "CAMPAIGN_FILES", "check_manifest"]

FORMAT = 1

#: every file a campaign writes into its folder (declared to its OutputFolder)
CAMPAIGN_FILES = ("manifest.json", "plan.json", "chunks", "chunks/chunk-*.parquet",
                  "summary.json", "summary.md", "envelope.png", "histograms.png")

_SHA = re.compile(r"[0-9a-f]{64}")
#: header fields of the manifest and their JSON types
_HEADER_TYPES = {"key": str, "runs": int, "seed": int, "chunk_size": int, "n_chunks": int,
                 "controllers": list, "designs": dict, "step": float, "horizon": float}


def check_manifest(manifest, header: dict, path: Path) -> dict:
    """The manifest read from ``path``, checked field by field against this campaign's
    ``header`` (the config's hash, seed, runs, chunking, controllers, step and horizon).

    Raises
    ------
    InputError
        Naming the file and the entry: a missing or mistyped field, a chunk entry that is not
        ``{"rows": int, "sha256": hex}``, or a header that is not this campaign's.
    """
    def bad(entry: str, why: str):
        return InputError(why, file=str(path), name=entry)

    if manifest.get("format") != FORMAT:
        raise bad("format", f"expected {FORMAT}, got {str(manifest.get('format'))[:40]}")
    for name, kind in _HEADER_TYPES.items():
        value = manifest.get(name)
        ok = isinstance(value, kind) or (kind is float and isinstance(value, int))
        if not ok or isinstance(value, bool):
            raise bad(name, f"expected a JSON {kind.__name__}, got {type(value).__name__}")
    for name in ("key", "seed", "runs", "chunk_size", "n_chunks", "controllers", "step",
                 "horizon"):
        if manifest[name] != header[name]:
            raise bad(name, f"{str(manifest[name])[:60]} is not this campaign's "
                      f"{str(header[name])[:60]} (another config, seed or edited file): choose "
                      "another out folder")
    if "chunks" not in manifest:
        raise bad("chunks", "missing: expected the finished chunks")
    for entry in ("chunks", "pending"):
        table = manifest.get(entry, {})
        if not isinstance(table, dict):
            raise bad(entry, f"expected a JSON object, got {type(table).__name__}")
        for k, v in table.items():
            finished = entry == "chunks"  # {"rows": int, "sha256": hex}; pending: hex
            sha = v.get("sha256") if finished and isinstance(v, dict) else None if finished else v
            rows = v.get("rows") if finished and isinstance(v, dict) else 0
            if not (k.isascii() and k.isdigit() and int(k) < header["n_chunks"]
                    and isinstance(sha, str)
                    and _SHA.fullmatch(sha) and isinstance(rows, int)):
                raise bad(f"{entry}.{k[:20]}", "expected a chunk number of this campaign with "
                          "its SHA-256" + (" and rows" if entry == "chunks" else ""))
    manifest.setdefault("pending", {})
    return manifest


def _table(columns: dict):
    """pyarrow Table from the worker's columns (2-D arrays become fixed-size lists)."""
    import pyarrow as pa

    arrays, names = [], []
    for name, col in columns.items():
        if isinstance(col, np.ndarray) and col.ndim == 2:
            flat = pa.array(np.ascontiguousarray(col, dtype=float).ravel())
            arrays.append(pa.FixedSizeListArray.from_arrays(flat, col.shape[1]))
        else:
            arrays.append(pa.array(col))
        names.append(name)
    return pa.Table.from_arrays(arrays, names=names)


class CampaignStore:
    """Reads and writes one campaign directory."""

    def __init__(self, folder: OutputFolder | str | os.PathLike):
        """``folder``: the open OutputFolder to write into, or a path to read a campaign from."""
        if not isinstance(folder, OutputFolder):
            folder = OutputFolder(folder, "campaign")
        self.folder = folder
        self.root = folder.path
        self.chunks = self.root / "chunks"

    # -- paths ---------------------------------------------------------------------------
    def chunk_path(self, k: int) -> Path:
        return self.chunks / f"chunk-{k:06d}.parquet"

    @property
    def manifest_path(self) -> Path:
        return self.root / "manifest.json"

    # -- set-up ----------------------------------------------------------------------------
    def open(self, header: dict, plan: dict, *, resume: bool) -> dict:
        """Create the campaign, or check it for ``--resume``; returns the manifest.

        Raises
        ------
        OutputError
            A new campaign where one exists (without ``--resume``), ``--resume`` where there is
            no campaign, or one of another config or seed.
        """
        exists = self.check_mode(resume=resume)
        if exists and resume:
            manifest = self.read_manifest()
            for field, kind in (("key", str), ("seed", int)):
                value = manifest.get(field)
                if isinstance(value, kind) and value != header[field]:
                    what = "config" if field == "key" else "seed"
                    raise OutputError(
                        f"{self.root} holds a campaign of another {what} ({field} "
                        f"{str(manifest.get(field))[:40]}, this one {header[field]}): choose "
                        "another out folder", argument="resume")
            manifest = check_manifest(manifest, header, self.manifest_path)
            self.check_plan(plan)
            return manifest
        self.folder.makedirs("chunks")
        write_json_atomic(self.root / "plan.json", tag_floats(plan))  # inf kept exactly
        manifest = {"format": FORMAT, **header, "chunks": {}, "pending": {}, "complete": False}
        write_json_atomic(self.manifest_path, manifest)
        return manifest

    def check_mode(self, *, resume: bool) -> bool:
        """Whether the folder holds this campaign's manifest; refuse a new campaign over one
        (without ``--resume`` or ``--force``) and a resume of none.

        Raises
        ------
        OutputError
        """
        exists = self.folder.owns(self.manifest_path)
        if exists and not resume and not self.folder.force:
            raise OutputError(f"{self.root} already holds a campaign: pass resume=True to "
                              "continue it, or choose another out folder")
        if resume and not exists:
            raise OutputError(f"no campaign of fuzzysmc to resume in {self.root} (no "
                              "manifest.json written by it, or one changed since)",
                              argument="resume")
        return exists

    def read_manifest(self) -> dict:
        """The manifest as JSON (bounded; its fields are checked by :func:`check_manifest`)."""
        return read_json(self.manifest_path, what="campaign manifest", regular_only=True)

    def read_plan(self) -> dict:
        path = self.root / "plan.json"
        if not self.folder.owns(path):
            raise InputError("not the plan fuzzysmc wrote for this campaign (missing, or "
                             "changed since): choose another out folder", file=str(path))
        return untag_floats(read_json(path, what="campaign plan", regular_only=True))

    def check_plan(self, plan: dict) -> None:
        """The stored plan must be the one this config gives today (``plan``, redesigned): a
        plan.json edited by hand, or made by another config, is refused."""
        path = self.root / "plan.json"
        stored = self.read_plan()
        ours = untag_floats(tag_floats(plan))
        fields = ("key", "config_raw", "controllers", "simulation")
        for name in fields:
            if _canonical(stored.get(name)) != _canonical(ours.get(name)):
                raise InputError("is not the plan this config gives (edited by hand, or "
                                 "designed by another version): choose another out folder",
                                 file=str(path), name=name)

    # -- chunks ---------------------------------------------------------------------------
    def finished_chunks(self, manifest: dict, expected_rows) -> dict:
        """This campaign's whole chunks on disk: {k: entry}.

        A chunk counts when the manifest knows its checksum (``chunks`` or ``pending``), the
        file has it and reads as Parquet with the expected number of rows. Files the manifest
        does not know are never used or deleted; fuzzysmc's own leftover temporaries are.
        """
        import pyarrow.parquet as pq

        self.folder.remove_temporaries()  # fuzzysmc's own writes cut short by a kill
        self.folder.remove_temporaries("chunks")
        done = {}
        known = {**manifest.get("pending", {}), **{k: v.get("sha256")
                                                     for k, v in manifest["chunks"].items()}}
        for key, sha in sorted(known.items()):
            k = int(key)
            path = self.chunk_path(k)
            if not self.folder.owns(path, sha256=sha):  # the record's and the manifest's
                continue
            try:
                rows = pq.ParquetFile(path).metadata.num_rows
            except Exception:  # noqa: BLE001 - an unreadable chunk of ours is re-run
                continue
            if rows == expected_rows(k):
                done[k] = {"rows": rows, "sha256": sha}
        return done

    def write_chunk(self, k: int, columns: dict, manifest: dict) -> dict:
        """Write chunk k atomically (its checksum recorded as pending first); returns its entry."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = _table(columns)
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, compression="zstd")
        data = sink.getvalue().to_pybytes()
        sha = hashlib.sha256(data).hexdigest()
        manifest.setdefault("pending", {})[str(k)] = sha
        self.update_manifest(manifest)
        write_bytes_atomic(self.chunk_path(k), data)
        manifest["pending"].pop(str(k), None)
        return {"rows": table.num_rows, "sha256": sha}

    def update_manifest(self, manifest: dict) -> None:
        write_json_atomic(self.manifest_path, manifest)

    def read_table(self):
        """Every chunk as one pyarrow Table, rows ordered by run and controller."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        manifest = self.read_manifest()
        paths = [self.chunk_path(int(k)) for k in sorted(manifest["chunks"], key=int)]
        if not paths:
            raise OutputError(f"no chunks in {self.chunks}")
        for path in paths:
            if self.folder.files and not self.folder.owns(path):
                raise OutputError(f"{path} is not the chunk fuzzysmc wrote (changed since)")
        return pa.concat_tables([pq.read_table(p) for p in paths])


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, default=str)
