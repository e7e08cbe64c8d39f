"""Campaign directory: Parquet chunks written atomically, a manifest, the plan for ``--resume``.

Layout of ``DIR``::

    manifest.json          campaign key, runs, chunk size, controllers, finished chunks
    plan.json              the designed controllers and options (resume re-uses them)
    chunks/chunk-000000.parquet ...   one per chunk of runs (rows: run x controller)

A chunk is written to a temporary file in ``chunks/`` and renamed into place, so a chunk file
that exists is whole. The manifest is rewritten (atomically) after every chunk; on resume the
chunk files on disk are the truth (a kill between a chunk's rename and the manifest update
loses nothing), and leftover temporary files are removed.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from .._io import write_bytes_atomic, write_json_atomic
from ..errors import ConfigError

__all__ = ["CampaignStore", "FORMAT"]

FORMAT = 1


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

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)
        self.chunks = self.root / "chunks"

    # -- paths ---------------------------------------------------------------------------
    def chunk_path(self, k: int) -> Path:
        return self.chunks / f"chunk-{k:06d}.parquet"

    @property
    def manifest_path(self) -> Path:
        return self.root / "manifest.json"

    # -- set-up ----------------------------------------------------------------------------
    def open(self, header: dict, plan: dict, *, resume: bool) -> dict:
        """Create the directory, or check it for ``--resume``; returns the manifest.

        Raises
        ------
        ConfigError
            A new campaign in a directory that holds one (without ``--resume``), ``--resume``
            where there is no campaign, or a campaign made from another config.
        """
        exists = self.manifest_path.exists()
        if exists and not resume:
            raise ConfigError(f"{self.root} already holds a campaign: pass --resume to continue "
                              "it, or choose another --out", key="--out")
        if resume and not exists:
            raise ConfigError(f"no campaign to resume in {self.root} (no manifest.json)",
                              key="--resume")
        if exists:
            manifest = self.read_manifest()
            if manifest.get("key") != header["key"]:
                raise ConfigError(
                    f"{self.root} holds a campaign of another config (key {manifest.get('key')}, "
                    f"this config {header['key']}): choose another --out", key="--resume")
            return manifest
        self.chunks.mkdir(parents=True, exist_ok=True)
        write_json_atomic(self.root / "plan.json", plan)
        manifest = {"format": FORMAT, **header, "chunks": {}, "complete": False}
        write_json_atomic(self.manifest_path, manifest)
        return manifest

    def read_manifest(self) -> dict:
        try:
            return json.loads(self.manifest_path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ConfigError(f"cannot read {self.manifest_path} ({exc})", key="--resume") from None

    def read_plan(self) -> dict:
        return json.loads((self.root / "plan.json").read_text())

    # -- chunks ---------------------------------------------------------------------------
    def finished_chunks(self, manifest: dict, expected_rows) -> dict:
        """Chunks whole on disk: {k: entry}; temporary leftovers removed, bad files dropped.

        A chunk counts when it reads as Parquet with the expected number of rows and, if the
        manifest lists it, has the checksum recorded there (a chunk renamed into place just
        before a kill is not listed yet and is adopted).
        """
        import pyarrow.parquet as pq

        for tmp in [*self.chunks.glob(".*.tmp"), *self.root.glob(".*.tmp")]:
            tmp.unlink(missing_ok=True)  # writes cut short by a kill
        done = {}
        for path in sorted(self.chunks.glob("chunk-*.parquet")):
            k = int(path.stem.split("-")[1])
            try:
                rows = pq.ParquetFile(path).metadata.num_rows
            except Exception:  # noqa: BLE001 - an unreadable chunk is re-run
                path.unlink(missing_ok=True)
                continue
            if rows != expected_rows(k):
                path.unlink(missing_ok=True)
                continue
            sha = _sha(path)
            entry = manifest["chunks"].get(str(k))
            if entry is not None and entry.get("sha256") != sha:  # not the file we wrote
                path.unlink(missing_ok=True)
                continue
            done[k] = entry or {"rows": rows, "sha256": sha}
        return done

    def write_chunk(self, k: int, columns: dict) -> dict:
        """Write chunk k atomically; returns its manifest entry."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = _table(columns)
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, compression="zstd")
        data = sink.getvalue().to_pybytes()
        write_bytes_atomic(self.chunk_path(k), data)
        return {"rows": table.num_rows, "sha256": hashlib.sha256(data).hexdigest()}

    def update_manifest(self, manifest: dict) -> None:
        write_json_atomic(self.manifest_path, manifest)

    def read_table(self):
        """Every chunk as one pyarrow Table, rows ordered by run and controller."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        paths = sorted(self.chunks.glob("chunk-*.parquet"))
        if not paths:
            raise ConfigError(f"no chunks in {self.chunks}", key="--out")
        return pa.concat_tables([pq.read_table(p) for p in paths])


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()
