"""Campaign summary: success rates, time distributions, worst cases, envelopes and histograms.

Per controller: runs, ``success_rate`` (outcome ``converged``: completed and
||x(t_end)|| < ``success_norm``, 1e-2 by default as in ``fuzzysmc compare``), counts per
outcome, quantiles (min, 5 %, median, 95 %, max) of reaching and settling time over the runs
that have one, and the five worst runs (diverged first, then largest ||x(t_end)||) with their
parameters.
"""

from __future__ import annotations

import numpy as np

from .._figures import pyplot
from .._io import write_json_atomic, write_text_atomic
from ..analysis import Document, plots
from ..analysis import format_number as _fmt
from ..design import Verdict
from ._spec import CampaignSpec
from ._store import CampaignStore
from ._worker import CampaignPlan

__all__ = ["write_summary", "summarise"]

QUANTILES = (("min", 0.0), ("p05", 0.05), ("median", 0.5), ("p95", 0.95), ("max", 1.0))
WORST = 5


def _dist(values: np.ndarray) -> dict:
    v = values[np.isfinite(values)]
    out: dict = {"count": int(v.size)}
    for name, q in QUANTILES:
        out[name] = float(np.quantile(v, q)) if v.size else None
    out["mean"] = float(v.mean()) if v.size else None
    return out


def summarise(table, spec: CampaignSpec, plan: CampaignPlan) -> dict:
    """Summary dictionary of a campaign table (every chunk)."""
    cols = table.column_names
    value_cols = [c for c in cols if c.startswith(("p_", "d_", "x0_"))]
    data = {c: table.column(c).to_numpy(zero_copy_only=False)
            for c in cols if not c.endswith(("_trace", "_traj"))}
    out: dict = {}
    for c in plan.controllers:
        sel = data["controller"] == c.name
        outcomes = np.array([str(o).split(",")[0] for o in data["outcome"][sel]], dtype=object)
        kinds, counts = np.unique(outcomes, return_counts=True)
        norm = data["final_state_norm"][sel]
        diverged = data["status"][sel] != "completed"
        order = np.lexsort((-np.nan_to_num(norm, nan=np.inf), ~diverged))[:WORST]
        idx = np.flatnonzero(sel)[order]
        worst = [{"run": int(data["run"][i]), "outcome": str(data["outcome"][i]),
                  "final_state_norm": float(data["final_state_norm"][i]),
                  "t_end": float(data["t_end"][i]),
                  "values": {v: float(data[v][i]) for v in value_cols}} for i in idx]
        out[c.name] = {
            "label": c.label,
            "design_verdict": c.verdict,
            "certified": None if c.verdict == Verdict.NONE else c.verdict.certified,
            "runs": int(sel.sum()),
            "success_rate": float(np.mean(outcomes == "converged")) if sel.any() else 0.0,
            "outcomes": {str(k): int(n) for k, n in zip(kinds, counts, strict=True)},
            "diverged": int(np.sum(outcomes == "diverged")),
            # runs that left the controller model's validity region (their outcome says so too)
            "left_region": int(np.sum(data["left_region"][sel] == 1.0))
            if "left_region" in data else 0,
            "reaching_time": _dist(data["reaching_time"][sel]),
            "settling_time": _dist(data["settling_time"][sel]),
            "final_state_norm": _dist(norm),
            "max_abs_u": _dist(data["max_abs_u"][sel]),
            "worst": worst,
        }
    return out


def write_summary(store: CampaignStore, spec: CampaignSpec, plan: CampaignPlan,
                  manifest: dict) -> dict:
    """Write summary.json, summary.md and the figures into the campaign directory."""
    table = store.read_table()
    per = summarise(table, spec, plan)
    sim = plan.simulation
    figures = _figures(store, table, plan)
    summary = {
        "config": manifest.get("config"),
        "key": manifest["key"],
        "runs": spec.runs,
        "rows": table.num_rows,
        "complete": manifest["complete"],
        "seed": spec.seed,
        "step": sim.step,
        "horizon": sim.horizon,
        "uncertain": {**{f"p_{n}": d.describe() for n, d in spec.params},
                      **({"d_amplitude": spec.amplitude.describe()} if spec.amplitude else {}),
                      **({"d_frequency": spec.frequency.describe()} if spec.frequency else {}),
                      "x0": spec.x0_mode},
        "designs": manifest.get("designs"),
        "controllers": per,
        "figures": figures,
        "last_session": manifest.get("last_session"),
    }
    write_json_atomic(store.root / "summary.json", summary)
    write_text_atomic(store.root / "summary.md", _report(summary).markdown())
    return summary


def _figures(store: CampaignStore, table, plan: CampaignPlan) -> dict:
    """Envelopes of x1 and u1 over the runs and histograms of reaching / settling time."""
    plt = pyplot()
    sim = plan.simulation
    ctrl = table.column("controller").to_numpy(zero_copy_only=False)
    T = table.schema.field("x1_trace").type.list_size
    t = np.arange(T) * sim.record_every * sim.step
    names = {}
    with plt.rc_context(plots.PLOT_STYLE):
        fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
        for c in plan.controllers:
            sel = ctrl == c.name
            for ax, col in zip(axes, ("x1_trace", "u1_trace"), strict=True):
                tr = np.asarray(table.column(col).combine_chunks().flatten()).reshape(-1, T)[sel]
                with np.errstate(all="ignore"):
                    lo, hi = np.nanmin(tr, axis=0), np.nanmax(tr, axis=0)
                    med = np.nanmedian(tr, axis=0)
                line = ax.plot(t, med, label=f"{c.label} (median)")[0]
                ax.fill_between(t, lo, hi, color=line.get_color(), alpha=0.2)
        axes[0].set_ylabel("x1 (min-max over runs)")
        axes[1].set_ylabel("u1 (min-max over runs)")
        axes[1].set_yscale("symlog", linthresh=1.0)
        axes[1].set_xlabel("t (s)")
        axes[0].legend(fontsize=8)
        names["envelope"] = plots.save(fig, store.root / "envelope")
        plt.close(fig)
        fig, axes = plt.subplots(1, 2, figsize=(8, 3.2))
        for ax, col in zip(axes, ("reaching_time", "settling_time"), strict=True):
            v = table.column(col).to_numpy(zero_copy_only=False)
            for c in plan.controllers:
                vals = v[(ctrl == c.name) & np.isfinite(v)]
                if vals.size:
                    ax.hist(vals, bins=30, alpha=0.5, label=c.name)
            ax.set_xlabel(f"{col.replace('_', ' ')} (s)")
            ax.set_ylabel("runs")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8)
        names["histograms"] = plots.save(fig, store.root / "histograms")
        plt.close(fig)
    return names


def _report(summary: dict) -> Document:
    doc = Document("fuzzysmc campaign")
    doc.bullets([f"config: {summary['config']} (key {summary['key']})",
                 f"{summary['runs']} runs, seed {summary['seed']}, step {summary['step']:g} s, "
                 f"horizon {summary['horizon']:g} s" + ("" if summary["complete"]
                                                        else " (INCOMPLETE)"),
                 "uncertain: " + ", ".join(f"{k} {v}" for k, v in summary["uncertain"].items())])
    header = ["controller", "success", "outcomes", "left the model's region",
              "reaching time median [p05, p95] (s)", "settling time median [p05, p95] (s)",
              "max ‖x(t_end)‖"]
    rows = []
    for s in summary["controllers"].values():
        rt, st = s["reaching_time"], s["settling_time"]
        label = s["label"] + (" [UNCERTIFIED design]" if s.get("certified") is False else "")
        rows.append([label, f"{100 * s['success_rate']:.1f} %",
                     ", ".join(f"{k} {v}" for k, v in s["outcomes"].items()),
                     f"{s['left_region']} runs",
                     f"{_fmt(rt['median'])} [{_fmt(rt['p05'])}, {_fmt(rt['p95'])}]",
                     f"{_fmt(st['median'])} [{_fmt(st['p05'])}, {_fmt(st['p95'])}]",
                     _fmt(s["final_state_norm"]["max"])])
    doc.table(header, rows)
    for s in summary["controllers"].values():
        doc.heading(f"Worst runs: {s['label']}", 3)
        doc.table(["run", "outcome", "‖x(t_end)‖", "t_end", "values"],
                  [[w["run"], w["outcome"], _fmt(w["final_state_norm"]), _fmt(w["t_end"]),
                    ", ".join(f"{k} = {v:.4g}" for k, v in w["values"].items())]
                   for w in s["worst"]])
    figs = summary["figures"]
    doc.figure(figs["envelope"][0], "median and min-max envelope of x1 and u1 over the runs")
    doc.figure(figs["histograms"][0], "reaching and settling times")
    return doc
