"""matplotlib for files: the non-interactive pyplot, imported on first use (a command that
draws nothing does not pay for it), and a figure's bytes with deterministic metadata."""

from __future__ import annotations

import io

__all__ = ["pyplot", "figure_bytes"]


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (files only, no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_bytes(fig, fmt: str, *, tight: bool = True) -> bytes:
    """``fig`` as ``fmt`` (png, svg, ...) without the date or software version in the file,
    so the same figure gives the same bytes."""
    meta = {"Date": None} if fmt == "svg" else {"Software": None} if fmt == "png" else {}
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, metadata=meta, **({"bbox_inches": "tight"} if tight else {}))
    return buf.getvalue()
