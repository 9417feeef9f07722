"""Pictures of cloth-evaluation trials and coverage distributions (matplotlib, Agg).

:func:`render_trial` draws one trial as three orthographic panels:

1. *before*: the input state seen from above, coloured by height (a hanging cloth: seen along
   the normal of its best-fit vertical plane);
2. *grasp*: an oblique view of the input state with both grippers' finger boxes (green =
   grasp succeeded, red = failed, with the reason) and the captured vertices;
3. *after stretch*: the final state seen along the stretching plane's normal with the
   gripper positions, and the coverage; if the cloth was not lifted, the state as it lies.

Meshes are drawn as depth-sorted polygons (painter's algorithm), which is exact enough for
pictures and much faster than ``mplot3d``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from graspsmith.cloth.evaluate.coverage import plane_basis
from graspsmith.cloth.evaluate.grasp import gripper_volumes
from graspsmith.data.atomic import atomic_path

_BOX_EDGES = [(0, 1), (0, 2), (0, 4), (1, 3), (1, 5), (2, 3), (2, 6), (3, 7), (4, 5), (4, 6), (5, 7), (6, 7)]


def _mpl():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    return plt, PolyCollection


def _view_axes(kind: str, normal: np.ndarray | None = None) -> np.ndarray:
    """(3, 3) rows: screen x, screen y, towards-viewer (depth) directions."""
    if kind == "top":
        return np.eye(3)
    if kind == "oblique":
        az, el = np.deg2rad(-60.0), np.deg2rad(35.0)
        view = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        right = np.cross([0.0, 0.0, 1.0], view)
        right /= np.linalg.norm(right)
        up = np.cross(view, right)
        return np.stack([right, up, view])
    n = np.asarray(normal, np.float64)
    n = n / np.linalg.norm(n)
    b = plane_basis(n)
    if b[1, 2] < 0:  # keep world up pointing up on screen
        b = np.stack([-b[0], -b[1]])
    return np.stack([b[0], b[1], np.cross(b[0], b[1])])


def draw_mesh(ax, vertices: np.ndarray, faces: np.ndarray, axes: np.ndarray, cmap: str = "viridis") -> None:
    """Draw a mesh with depth-sorted polygons on a 2D axis.

    Args:
        ax: matplotlib axes.
        vertices: (V, 3) float world [m].
        faces: (F, 3) int.
        axes: (3, 3) view rows (screen x, screen y, towards viewer).
    """
    _, PolyCollection = _mpl()
    p = np.asarray(vertices, np.float64) @ axes.T  # (V, 3)
    tri = p[np.asarray(faces)]  # (F, 3, 3)
    order = np.argsort(tri[:, :, 2].mean(axis=1))  # far first
    z = np.asarray(vertices)[:, 2][np.asarray(faces)].mean(axis=1)
    span = max(float(np.ptp(z)), 1e-6)
    import matplotlib

    colors = matplotlib.colormaps[cmap]((z[order] - z.min()) / span * 0.8 + 0.1)
    pc = PolyCollection(tri[order, :, :2], facecolors=colors, edgecolors=(0, 0, 0, 0.15), linewidths=0.2)
    ax.add_collection(pc)
    lo, hi = p[:, :2].min(axis=0), p[:, :2].max(axis=0)
    pad = 0.05 * max(float((hi - lo).max()), 0.1)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")


def _draw_gripper(ax, pose, gripper, axes: np.ndarray, color: str) -> None:
    vol = gripper_volumes(gripper)
    for box in (*vol.fingers, *vol.swept[2:]):
        c = pose.to_world(box.corners()) @ axes.T
        for a, b in _BOX_EDGES:
            ax.plot(c[[a, b], 0], c[[a, b], 1], color=color, lw=1.0)


def render_trial(path: str | Path, outcome, cfg) -> Path:
    """Write one trial's three-panel PNG (module docstring).

    Args:
        path: target PNG path (written atomically).
        outcome: a :class:`~.records.TrialOutcome` with state and proposal.
        cfg: the :class:`~.eval_cfg.ClothEvalCfg` (gripper geometry).
    """
    plt, _ = _mpl()
    st, prop, rec = outcome.state, outcome.proposal, outcome.record
    faces = st.asset.faces
    v = np.asarray(st.vertices)
    fig, axs = plt.subplots(1, 3, figsize=(13, 4.4))
    ax = axs[0]
    hanging = getattr(rec, "setting", "table") == "hanging"
    if hanging:  # seen along the normal of the vertical plane it hangs in
        from graspsmith.cloth.evaluate.hanging import hanging_plane_normal

        before_axes = _view_axes("plane", hanging_plane_normal(v))
    else:
        before_axes = _view_axes("top")
    draw_mesh(ax, v, faces, before_axes)
    for k, pose in enumerate(prop.poses):
        q = before_axes[:2] @ pose.position
        ax.plot(*q, marker="x", color="k", ms=9)
        ax.annotate(f"{k}", q, textcoords="offset points", xytext=(5, 5))
    view = "hanging" if hanging else "top"
    ax.set_title(f"before ({view}) - cov {rec.coverage_before:.2f}" if rec.coverage_before is not None else "before")
    ax = axs[1]
    ob = _view_axes("oblique")
    draw_mesh(ax, v, faces, ob)
    for pose, chk in zip(prop.poses, outcome.checks, strict=False):
        color = "tab:green" if chk.success else "tab:red"
        _draw_gripper(ax, pose, cfg.gripper, ob, color)
        if len(chk.captured):
            q = v[chk.captured] @ ob.T
            ax.scatter(q[:, 0], q[:, 1], s=8, color=color, zorder=5)
        lo, hi = ax.get_xlim(), ax.get_ylim()
        tip = pose.to_world(np.array([[0.0, 0.0, -cfg.gripper.finger_length - 0.1]])) @ ob.T
        ax.set_xlim(min(lo[0], tip[0, 0]), max(lo[1], tip[0, 0]))
        ax.set_ylim(min(hi[0], tip[0, 1]), max(hi[1], tip[0, 1]))
    reasons = [r or "ok" for r in rec.grasp_reasons]
    ax.set_title("grasp: " + " | ".join(f"{k}: {r}" for k, r in enumerate(reasons)), fontsize=8)
    ax = axs[2]
    if outcome.after is not None and rec.plane_normal is not None:
        draw_mesh(ax, outcome.after, faces, _view_axes("plane", np.array(rec.plane_normal)))
        if rec.gripper_positions is not None:
            g = np.asarray(rec.gripper_positions) @ _view_axes("plane", np.array(rec.plane_normal)).T
            ax.scatter(g[:, 0], g[:, 1], marker="v", s=60, color="k", zorder=5)
        ax.set_title(f"after stretch - coverage {rec.coverage:.2f}")
    else:
        draw_mesh(ax, v, faces, before_axes)
        cov = "n/a" if rec.coverage is None else f"{rec.coverage:.2f}"
        ax.set_title(f"not lifted ({rec.status}) - coverage {cov}", fontsize=9)
    for a in axs:
        a.set_xticks([])
        a.set_yticks([])
    fig.suptitle(f"{rec.method} on {rec.sample_id} ({rec.cloth_type})", fontsize=10)
    return _save(fig, path)


def plot_coverage(records_by_method: Mapping[str, Sequence], path: str | Path) -> Path:
    """Coverage distributions: a histogram per method and a box plot per cloth type.

    Args:
        records_by_method: method name -> trial records (objects or dicts with ``status``,
            ``coverage``, ``cloth_type``).
        path: target PNG (written atomically).
    """
    plt, _ = _mpl()

    def get(r, k):
        return r[k] if isinstance(r, dict) else getattr(r, k)

    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    bins = np.linspace(0.0, 1.1, 23)
    labels, data = [], []
    for name, recs in records_by_method.items():
        cov = [get(r, "coverage") for r in recs if get(r, "status") == "ok" and get(r, "coverage") is not None]
        axs[0].hist(cov, bins=bins, alpha=0.5, label=f"{name} (n={len(cov)}, mean {np.mean(cov) if cov else float('nan'):.2f})")
        for t in sorted({get(r, "cloth_type") for r in recs if get(r, "cloth_type")}):
            c = [get(r, "coverage") for r in recs if get(r, "cloth_type") == t and get(r, "status") == "ok"
                 and get(r, "coverage") is not None]
            if c:
                labels.append(f"{name}\n{t}")
                data.append(c)
    axs[0].set_xlabel("coverage (unfolded area / flat area)")
    axs[0].set_ylabel("trials")
    axs[0].legend(fontsize=8)
    if data:
        axs[1].boxplot(data, tick_labels=labels)
    axs[1].set_ylabel("coverage")
    axs[1].set_ylim(0, 1.1)
    axs[1].tick_params(axis="x", labelsize=7)
    return _save(fig, path)


def compare_reports(report_dirs: Sequence[str | Path], path: str | Path) -> Path:
    """Coverage plot of several report directories (one per method) side by side."""
    by: dict[str, list] = {}
    for d in report_dirs:
        d = Path(d)
        meta = json.loads((d / "metrics.json").read_text())
        recs = [json.loads(line) for line in (d / "trials.jsonl").read_text().splitlines() if line.strip()]
        by[f"{meta.get('method', d.name)} ({d.name})"] = recs
    return plot_coverage(by, path)



def _save(fig, path: str | Path) -> Path:
    """Lay out, write atomically as PNG and close a matplotlib figure."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=90)
    plt.close(fig)
    return path

__all__ = ["compare_reports", "draw_mesh", "plot_coverage", "render_trial"]
