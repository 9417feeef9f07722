"""Pictures of the paper tables (matplotlib PNGs, small: 100 dpi, a few tens of kB each).

* :func:`plot_rates`: bars of UGR (or success) per hand for several series (readings or
  energies), each with its 95 % Wilson interval as a whisker, and the paper's values as
  black ticks;
* :func:`plot_seed_curves`: unique successes against the number of seeds, one line per
  energy and hand (mean over the objects);
* :func:`plot_entropy_histograms`: the per-set joint entropy H of each hand.

Figures are made and saved with the rigid plots' helpers (pyplot on the Agg backend; an
atomic 100-dpi PNG, the figure closed).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from graspsmith.errors import ShapeError
from graspsmith.rigid.evaluate.plots import _mpl as _plt
from graspsmith.rigid.evaluate.plots import _savefig as _save
from graspsmith.scale.benchmark.pool import Pooled


def plot_rates(series: Mapping[str, Mapping[str, Pooled]], path: str | Path, *, what: str = "ugr",
               paper: Mapping[str, float] | None = None, title: str = "") -> Path:
    """Grouped bars per hand: one bar per series, whiskers = 95 % Wilson interval.

    Args:
        series: label -> hand -> :class:`Pooled` (hands without grasps are left empty).
        path: the PNG to write (atomically).
        what: ``ugr`` or ``success``.
        paper: hand -> the paper's value, drawn as a black tick over the group.
        title: the figure title.
    Raises:
        ShapeError: no series, or ``what`` is neither ``ugr`` nor ``success``.
    """
    if not series:
        raise ShapeError("plot_rates needs at least one series, got none")
    if what not in ("ugr", "success"):
        raise ShapeError(f"what must be 'ugr' or 'success', got {what!r}")
    hands = list(dict.fromkeys(h for s in series.values() for h in s))
    plt = _plt()
    fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(hands) * len(series) + 2.5), 3.8))
    width = 0.8 / len(series)
    x = np.arange(len(hands))
    for k, (label, by_hand) in enumerate(series.items()):
        ys, lo, hi = [], [], []
        for h in hands:
            p = by_hand.get(h)
            ci = None if p is None else (p.ugr_interval() if what == "ugr" else p.success_interval())
            v = None if p is None else (p.ugr if what == "ugr" else p.success_rate)
            ys.append(np.nan if v is None else v)
            lo.append(0.0 if ci is None or v is None else v - ci[0])
            hi.append(0.0 if ci is None or v is None else ci[1] - v)
        ax.bar(x + (k - (len(series) - 1) / 2) * width, np.nan_to_num(ys), width, label=label,
               yerr=np.array([lo, hi]), capsize=2, error_kw={"elinewidth": 0.8})
    if paper:
        for i, h in enumerate(hands):
            if h in paper:
                ax.plot([i - 0.42, i + 0.42], [paper[h]] * 2, color="k", lw=1.5,
                        label="paper (GraspQP)" if i == min(j for j, hh in enumerate(hands) if hh in paper) else None)
    ax.set_xticks(x, hands, rotation=25 if len(hands) > 4 else 0)
    ax.set_ylim(0, 1.3)
    ax.set_yticks(np.linspace(0, 1, 6))
    ax.set_ylabel("UGR" if what == "ugr" else "success rate")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, ncol=min(4, len(series) + 1), loc="upper left")
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def plot_seed_curves(curves: Mapping[str, Mapping[str, Mapping[int, int | None]]], path: str | Path, *,
                     title: str = "") -> Path:
    """Unique successful grasps against seeds: per energy and hand, the mean over objects.

    Args:
        curves: energy label -> ``"<object> | <hand> | <type>"`` -> {N: unique successes}.
        path: the PNG to write.
    Raises:
        ShapeError: no curves.
    """
    if not curves:
        raise ShapeError("plot_seed_curves needs at least one curve, got none")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for label, sets in curves.items():
        hands = sorted({k.split(" | ")[1] for k in sets})
        for hand in hands:
            by_n: dict[int, list[int]] = {}
            for key, vals in sets.items():
                if key.split(" | ")[1] != hand:
                    continue
                for n, v in vals.items():
                    if v is not None:
                        by_n.setdefault(n, []).append(v)
            n_sets = sum(1 for k in sets if k.split(" | ")[1] == hand)
            ns = sorted(n for n, v in by_n.items() if len(v) == n_sets)  # every object has it
            if ns:
                ax.plot(ns, [np.mean(by_n[n]) for n in ns], marker="o", label=f"{label}, {hand}")
    if not ax.lines:
        ax.text(0.5, 0.5, "no prefix evaluated on every object yet", ha="center", va="center",
                transform=ax.transAxes)
    ax.set_xscale("log", base=2)
    ax.set_xlabel("seeds per object (nested prefixes)")
    ax.set_ylabel("unique successful grasps (mean over objects)")
    ax.grid(alpha=0.3)
    if ax.lines:
        ax.legend(fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def plot_entropy_histograms(values: Mapping[str, Sequence[float]], path: str | Path, *,
                            title: str = "", bins: int = 12) -> Path:
    """One histogram of per-set joint entropy H [nats] per hand (small multiples).

    Raises:
        ShapeError: no hand.
    """
    if not values:
        raise ShapeError("plot_entropy_histograms needs at least one hand, got none")
    plt = _plt()
    hands = list(values)
    ncols = min(4, len(hands))
    nrows = -(-len(hands) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(2.4 * ncols, 1.9 * nrows), squeeze=False, sharex=True)
    top = max((max(v) for v in values.values() if len(v)), default=1.0)
    for ax, hand in zip(axes.flat, hands, strict=False):
        v = np.asarray(values[hand], dtype=np.float64)
        ax.hist(v, bins=bins, range=(0.0, max(top, 1e-6)), color="tab:blue")
        ax.set_title(f"{hand} ({len(v)} sets)", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(hands):]:
        ax.axis("off")
    fig.supxlabel("H: mean joint entropy of a set's successful grasps [nats]", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


__all__ = ["plot_entropy_histograms", "plot_rates", "plot_seed_curves"]
