"""Top view of what a method saw and the two grasps it proposed (``cloth predict --draw``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def draw_grasps(path: str | Path, points: np.ndarray, poses, labels, heat=None,
                title: str = "") -> Path:
    """PNG, top view: the input points (grey, or coloured by the method's per-point values),
    each grasp's centre and closing axis (the jaws' opening, 85 mm).

    Args:
        path: output file.
        points: (N, 3) float world frame [m]: the point cloud or mesh the method saw.
        poses: the grasp poses (:class:`~graspsmith.cloth.evaluate.gripper.GraspPose`).
        labels: one label per pose.
        heat: optional ``(points (M, 3), values (M,))`` drawn instead of ``points``
            (:attr:`~graspsmith.cloth.methods.base.GraspProposal.heat`).
        title: figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from graspsmith.data.atomic import atomic_path

    fig, ax = plt.subplots(figsize=(5, 5), dpi=110)
    if heat is not None:
        p, val = np.asarray(heat[0]), np.asarray(heat[1])
        sc = ax.scatter(p[:, 0], p[:, 1], c=val, s=6, cmap="viridis")
        fig.colorbar(sc, ax=ax, label="graspability")
    else:
        p = np.asarray(points)
        ax.scatter(p[:, 0], p[:, 1], c="0.6", s=4)
    for k, pose in enumerate(poses):
        c, x = pose.position, pose.closing * 0.0425
        ax.plot([c[0] - x[0], c[0] + x[0]], [c[1] - x[1], c[1] + x[1]], "r-", lw=2)
        ax.plot(c[0], c[1], "ro")
        ax.annotate(f"arm {k}: {labels[k]}", (c[0], c[1]), color="r", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path


__all__ = ["draw_grasps"]
