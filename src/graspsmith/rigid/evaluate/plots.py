"""Plots of the rigid pipeline: synthesis energy histories, success and UGR per hand."""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from graspsmith.data.atomic import atomic_path
from graspsmith.errors import ShapeError

#: Columns of a synthesis history file ``RUN/history/batch_KKKK.csv``, in this order.
HISTORY_COLUMNS = ("step", "energy_mean", "energy_min", "acceptance", "resets", "temperature",
                   "step_size")
#: Optional history columns: batch medians of the energy terms (written since 2026-12-15).
TERM_COLUMNS = ("median_fc", "median_dis", "median_pen", "median_spen", "median_joints")


def _mpl() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _savefig(fig: Any, path: str | Path) -> Path:
    plt = _mpl()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=100)
    finally:
        plt.close(fig)
    return Path(path)


def read_history(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a synthesis history CSV into columns (float arrays), checking the header.

    Raises:
        ShapeError: a column of :data:`HISTORY_COLUMNS` is missing or a value is not a number.
    """
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
        header = rows[0].keys() if rows else []
    missing = [c for c in HISTORY_COLUMNS if c not in header]
    if missing:
        raise ShapeError(f"{path}: history lacks the columns {missing}; it has {list(header)}")
    try:
        return {c: np.array([float(r[c]) for r in rows]) for c in HISTORY_COLUMNS + TERM_COLUMNS
                if c in header}
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{path}: a history value is not a number: {exc}") from exc


def _history_columns(src: Any) -> dict[str, np.ndarray]:
    if isinstance(src, str | os.PathLike):
        return read_history(src)
    cols = {c: np.asarray(src[c], dtype=np.float64).reshape(-1) for c in TERM_COLUMNS if c in src}
    for c in HISTORY_COLUMNS:
        if c not in src:
            raise ShapeError(f"history columns lack {c!r}; they have {sorted(src)}")
        cols[c] = np.asarray(src[c], dtype=np.float64).reshape(-1)
    n = len(cols["step"])
    bad = {c: len(a) for c, a in cols.items() if len(a) != n}
    if bad:
        raise ShapeError(f"history columns differ in length from step ({n}): {bad}")
    return cols


def plot_energy_history(histories: Any, path: str | Path, *, title: str | None = None) -> Path:
    """Plot synthesis histories over optimisation steps into a PNG (five panels).

    Panels: energy (mean and min over the batch, log scale when all > 0); Metropolis
    acceptance rate; resets (cumulative sum of the per-step counts); temperature; step size
    (log scales when positive).

    Args:
        histories: one history or a sequence of them, each a CSV path
            (``RUN/history/batch_KKKK.csv``) or a mapping of equal-length columns
            :data:`HISTORY_COLUMNS`; several are overlaid and labelled (file stem or index).
        path: the ``.png`` to write (atomically).
        title: figure title.
    Returns:
        ``path``.
    Raises:
        ShapeError: a history lacks a column, or its columns differ in length.
    """
    if isinstance(histories, str | os.PathLike | Mapping):
        histories = [histories]
    if len(histories) == 0:
        raise ShapeError("plot_energy_history needs at least one history, got 0")
    series = []
    for i, h in enumerate(histories):
        label = Path(h).stem if isinstance(h, str | os.PathLike) else f"batch {i}"
        series.append((label, _history_columns(h)))
    plt = _mpl()
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True)
    ax_e, ax_a, ax_r, ax_t, ax_s, ax_x = axes.ravel()
    terms = [k for k in TERM_COLUMNS if all(k in c and np.isfinite(c[k]).any() for _, c in series)]
    if not terms:
        ax_x.set_axis_off()
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    multi = len(series) > 1
    for k, (label, c) in enumerate(series):
        col = colours[k % len(colours)]
        tag = f"{label} " if multi else ""
        ax_e.plot(c["step"], c["energy_mean"], color=col, label=f"{tag}mean")
        ax_e.plot(c["step"], c["energy_min"], color=col, ls="--", label=f"{tag}min")
        ax_a.plot(c["step"], c["acceptance"], color=col, label=label)
        ax_r.plot(c["step"], np.cumsum(c["resets"]), color=col, label=label)
        ax_t.plot(c["step"], c["temperature"], color=col, label=label)
        ax_s.plot(c["step"], c["step_size"], color=col, label=label)
        for j, key in enumerate(terms):
            ax_x.plot(c["step"], c[key], color=colours[j % len(colours)], ls="-" if k == 0 else ":",
                      label=key.removeprefix("median_") if k == 0 else None)
    if terms:
        ax_x.set_title("energy terms (batch median, unweighted)")
        ax_x.set_yscale("symlog", linthresh=1e-4)
        ax_x.legend(fontsize=7)
        ax_x.set_xlabel("step")
        ax_x.grid(alpha=0.3)
    energies = np.concatenate([np.r_[c["energy_mean"], c["energy_min"]] for _, c in series])
    if np.all(energies > 0):
        ax_e.set_yscale("log")
    for ax, key in ((ax_t, "temperature"), (ax_s, "step_size")):
        if all(np.all(c[key] > 0) for _, c in series):
            ax.set_yscale("log")
    ax_e.set_title("energy (solid: batch mean, dashed: batch min)")
    ax_e.legend(fontsize=7)
    ax_a.set_title("Metropolis acceptance rate")
    ax_a.set_ylim(-0.02, 1.02)
    ax_r.set_title("resets (cumulative)")
    ax_t.set_title("temperature")
    ax_s.set_title("step size")
    if multi:
        ax_a.legend(fontsize=7)
    for ax in (ax_t, ax_s, ax_r):
        ax.set_xlabel("step")
        ax.xaxis.set_tick_params(labelbottom=True)
    for ax in (ax_e, ax_a, ax_r, ax_t, ax_s):
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return _savefig(fig, path)


def plot_success_per_hand(metrics: Mapping[str, Mapping[str, Any]], path: str | Path, *,
                          title: str | None = None) -> Path:
    """Bar chart of success rate and UGR per hand, one bar group per protocol.

    Args:
        metrics: ``{protocol: summary}`` where each summary is shaped like
            :func:`~graspsmith.rigid.evaluate.metrics.summarize` output (its ``per_hand``
            maps hand -> block with ``success_rate`` and ``ugr``, either may be None).
        path: the ``.png`` to write (atomically).
        title: figure title.
    Returns:
        ``path``.
    Raises:
        ShapeError: no protocols, or a summary without ``per_hand``.
    """
    if not metrics:
        raise ShapeError("plot_success_per_hand needs at least one protocol's summary, got none")
    for proto, summary in metrics.items():
        if "per_hand" not in summary:
            raise ShapeError(f"summary of protocol {proto!r} has no 'per_hand'; keys: {sorted(summary)}")
    protocols = list(metrics)
    hands = sorted({h for s in metrics.values() for h in s["per_hand"]})
    plt = _mpl()
    fig, axes = plt.subplots(1, 2, figsize=(max(6.0, 1.2 * len(hands) * len(protocols) + 3), 4),
                             sharey=True)
    width = 0.8 / len(protocols)
    x = np.arange(len(hands))
    for ax, key, name in ((axes[0], "success_rate", "success rate"), (axes[1], "ugr", "UGR")):
        for k, proto in enumerate(protocols):
            per = metrics[proto]["per_hand"]
            vals = [per.get(h, {}).get(key) for h in hands]
            ys = np.array([np.nan if v is None else float(v) for v in vals])
            bars = ax.bar(x + (k - (len(protocols) - 1) / 2) * width, np.nan_to_num(ys), width,
                          label=proto)
            for b, y in zip(bars, ys, strict=True):
                ax.annotate("n/a" if np.isnan(y) else f"{y:.2f}",
                            (b.get_x() + b.get_width() / 2, 0 if np.isnan(y) else y),
                            ha="center", va="bottom", fontsize=7)
        ax.set_xticks(x, hands, rotation=30 if len(hands) > 4 else 0)
        ax.set_ylim(0, 1.05)
        ax.set_title(name)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("fraction of generated grasps")
    axes[0].legend(title="protocol", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return _savefig(fig, path)


__all__ = ["HISTORY_COLUMNS", "TERM_COLUMNS", "plot_energy_history", "plot_success_per_hand",
           "read_history"]
