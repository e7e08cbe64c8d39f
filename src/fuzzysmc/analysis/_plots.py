"""Report figures (data in, files out); one consistent style, axis labels with units."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._figures import figure_bytes, pyplot
from .._io import write_bytes_atomic

__all__ = ["PLOT_STYLE", "save", "fig_overlay", "fig_states", "fig_control", "fig_sliding", "fig_gains",
           "fig_memberships", "fig_paper_surface"]

PLOT_STYLE = {
    "figure.dpi": 110,
    "savefig.dpi": 130,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "font.size": 10,
    "legend.frameon": False,
    "lines.linewidth": 1.3,
    "svg.hashsalt": "fuzzysmc",
}


def save(fig, path: Path, formats=("png",)) -> list[str]:
    """Save ``fig`` in each format, atomically, with deterministic metadata; returns the names."""
    names = []
    for fmt in formats:
        target = path.with_suffix("." + fmt)
        try:
            data = figure_bytes(fig, fmt)
        except (ValueError, OverflowError):  # values near 1e308: matplotlib cannot lay out
            data = _undrawable(fmt)           # the ticks; the figure says so instead
        write_bytes_atomic(target, data)
        names.append(target.name)
    pyplot().close(fig)
    return names


def _undrawable(fmt: str) -> bytes:
    """A figure that says why the real one could not be drawn (values too large to place
    ticks; the numbers are in the report and the data files)."""
    plt = pyplot()
    with plt.rc_context(PLOT_STYLE):
        fig = plt.figure(figsize=(6, 1.2))
        fig.text(0.5, 0.5, "not drawn: the values are too large to plot (beyond about 1e300); "
                 "see the data files", ha="center", va="center")
        data = figure_bytes(fig, fmt, tight=False)
        plt.close(fig)
    return data


def _label(res, i: int) -> str:
    name = res.state_names[i] if res.state_names else f"x{i + 1}"
    unit = res.state_units[i] if res.state_units and res.state_units[i] else ""
    return f"{name} ({unit})" if unit else name


def fig_states(res, title: str):
    """Figure 1: x1..xn against time, one panel each."""
    plt = pyplot()
    with plt.rc_context(PLOT_STYLE):
        n = res.x.shape[1]
        fig, axes = plt.subplots(n, 1, figsize=(7, 1.7 * n + 0.6), sharex=True,
                                 layout="constrained")
        for i, ax in enumerate(np.atleast_1d(axes)):
            ax.plot(res.t, res.x[:, i], color=f"C{i}")
            ax.set_ylabel(_label(res, i))
        np.atleast_1d(axes)[-1].set_xlabel("time (s)")
        fig.suptitle(title)
    return fig


def fig_control(res, title: str):
    """Figure 2: the control input u(t)."""
    plt = pyplot()
    with plt.rc_context(PLOT_STYLE):
        fig, ax = plt.subplots(figsize=(7, 3), layout="constrained")
        for k in range(res.u.shape[1]):
            name = res.input_names[k] if res.input_names else f"u{k + 1}"
            unit = res.input_units[k] if res.input_units and res.input_units[k] else ""
            ax.plot(res.t, res.u[:, k], color=f"C{k}", label=f"{name} ({unit})" if unit else name)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("control input" + (f" ({res.input_units[0]})" if res.input_units
                                         and res.input_units[0] else ""))
        ax.legend(loc="upper right")
        ax.set_title(title)
    return fig


def fig_sliding(res, reaching_time, band: float):
    """S(t) with the reaching band and the reaching time marked."""
    plt = pyplot()
    with plt.rc_context(PLOT_STYLE):
        fig, ax = plt.subplots(figsize=(7, 3), layout="constrained")
        for k in range(res.S.shape[1]):
            ax.plot(res.t, res.S[:, k], color=f"C{k}", label=f"S{k + 1}")
        ax.axhspan(-band, band, color="0.85", label=f"band |S| <= {band:g}")
        if reaching_time is not None:
            ax.axvline(reaching_time, color="k", ls="--", lw=1,
                       label=f"reaching time {reaching_time:.3f} s")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("switching function S")
        ax.legend(loc="upper right")
        ax.set_title("Sliding variable S = C(h) x")
    return fig


def fig_gains(res):
    """Adaptive gains rho0_hat, rho1_hat of (22)."""
    plt = pyplot()
    with plt.rc_context(PLOT_STYLE):
        fig, ax = plt.subplots(figsize=(7, 3), layout="constrained")
        ax.plot(res.t, res.rho[:, 0], label="rho0_hat")
        ax.plot(res.t, res.rho[:, 1], label="rho1_hat")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("adaptive gain (-)")
        ax.legend(loc="upper left")
        ax.set_title("Adaptive switching gains, laws (22)")
    return fig


def fig_memberships(res, rule_names):
    """Normalised grades h_i(t)."""
    plt = pyplot()
    with plt.rc_context(PLOT_STYLE):
        fig, ax = plt.subplots(figsize=(7, 3), layout="constrained")
        for i in range(res.h.shape[1]):
            ax.plot(res.t, res.h[:, i], label=f"h{i + 1} ({rule_names[i]})")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("grade h_i (-)")
        ax.set_ylim(-0.05, 1.05)
        ax.legend(loc="center right")
        ax.set_title("Normalised rule grades")
    return fig


def fig_paper_surface(res_paper, res_corrected, state_indices=(0, 2)):
    """The same scenario on the paper's surface (Theorem 1) and on the corrected one."""
    plt = pyplot()
    with plt.rc_context(PLOT_STYLE):
        k = len(state_indices) + 1
        fig, axes = plt.subplots(k, 1, figsize=(7, 2.0 * k + 0.6), sharex=True,
                                 layout="constrained")
        for ax, i in zip(axes, state_indices, strict=False):
            ax.plot(res_corrected.t, res_corrected.x[:, i], label="corrected surface")
            ax.plot(res_paper.t, res_paper.x[:, i], label="paper's surface (Theorem 1)",
                    color="C3")
            ax.set_ylabel(_label(res_corrected, i))
        axes[0].legend(loc="upper left")
        axes[-1].plot(res_corrected.t, res_corrected.u[:, 0], label="corrected surface")
        axes[-1].plot(res_paper.t, res_paper.u[:, 0], color="C3", label="paper's surface")
        axes[-1].set_ylabel("u" + (f" ({res_corrected.input_units[0]})"
                                   if res_corrected.input_units and res_corrected.input_units[0]
                                   else ""))
        axes[-1].set_xlabel("time (s)")
        norm = float(np.linalg.norm(res_paper.x[-1])) if res_paper.x.size else float("nan")
        fig.suptitle(f"Same scenario on the paper's surface (Theorem 1): {res_paper.status} at "
                     f"t = {res_paper.t_end:g} s, ||x|| = {norm:.3g}")
    return fig


def fig_overlay(results: dict, title: str, state_indices=(0, 2)):
    """x1, x3 and u of several controllers on one scenario (``results``: label -> result)."""
    plt = pyplot()
    first = next(iter(results.values()))
    idx = [i for i in state_indices if i < first.x.shape[1]]
    with plt.rc_context(PLOT_STYLE):
        k = len(idx) + 1
        fig, axes = plt.subplots(k, 1, figsize=(7.5, 2.1 * k + 1.0), sharex=True,
                                 layout="constrained")
        for c, res in enumerate(results.values()):
            for ax, i in zip(axes, idx, strict=False):
                ax.plot(res.t, res.x[:, i], color=f"C{c}", label=res.label)
            axes[-1].plot(res.t, res.u[:, 0], color=f"C{c}", label=res.label)
        for ax, i in zip(axes, idx, strict=False):
            ax.set_ylabel(_label(first, i))
        unit = first.input_units[0] if first.input_units and first.input_units[0] else ""
        axes[-1].set_ylabel(f"u ({unit}, symlog)" if unit else "u (symlog)")
        # peaks of different controllers differ by orders of magnitude
        axes[-1].set_yscale("symlog", linthresh=10.0)
        axes[-1].set_xlabel("time (s)")
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncols=2, fontsize=8)
        fig.suptitle(title)
    return fig
