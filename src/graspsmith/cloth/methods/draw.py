"""What a method saw and the two grasps it proposed (``cloth predict --draw``): seen from
above for cloth on the table, along the sheet's normal for a hanging cloth."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def draw_grasps(path: str | Path, points: np.ndarray, poses, labels, heat=None,
                title: str = "", plane_normal: np.ndarray | None = None) -> Path:
    """PNG: the input points (grey, or coloured by the method's per-point values), each
    grasp's centre and closing axis (the jaws' opening, 85 mm), and in a side view its
    approach (dashed, 5 cm).

    Args:
        path: output file.
        points: (N, 3) float world frame [m]: the point cloud or mesh the method saw.
        poses: the grasp poses (:class:`~graspsmith.cloth.evaluate.gripper.GraspPose`).
        labels: one label per pose.
        heat: optional ``(points (M, 3), values (M,))`` drawn instead of ``points``
            (:attr:`~graspsmith.cloth.methods.base.GraspProposal.heat`).
        title: figure title.
        plane_normal: (3,) horizontal normal of a hanging cloth's plane
            (:func:`~graspsmith.cloth.evaluate.hanging.hanging_plane_normal`): the view is
            along it, with the horizontal in-plane axis and height as axes; None: from above.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from graspsmith.data.atomic import atomic_path

    if plane_normal is None:
        axes, names = np.eye(3)[:2], ("x [m]", "y [m]")
    else:
        n = np.asarray(plane_normal, np.float64) * np.array([1.0, 1.0, 0.0])
        n = n / np.linalg.norm(n)
        axes, names = np.stack([np.cross([0.0, 0.0, 1.0], n), [0.0, 0.0, 1.0]]), ("along the sheet [m]", "z [m]")
    fig, ax = plt.subplots(figsize=(5, 5), dpi=110)
    if heat is not None:
        p, val = np.asarray(heat[0]) @ axes.T, np.asarray(heat[1])
        sc = ax.scatter(p[:, 0], p[:, 1], c=val, s=6, cmap="viridis")
        fig.colorbar(sc, ax=ax, label="graspability")
    else:
        p = np.asarray(points) @ axes.T
        ax.scatter(p[:, 0], p[:, 1], c="0.6", s=4)
    for k, pose in enumerate(poses):
        c, x = axes @ pose.position, axes @ (pose.closing * 0.0425)
        ax.plot([c[0] - x[0], c[0] + x[0]], [c[1] - x[1], c[1] + x[1]], "r-", lw=2)
        if plane_normal is not None:  # the approach, towards the centre
            a = axes @ (pose.approach * 0.05)
            ax.plot([c[0] - a[0], c[0]], [c[1] - a[1], c[1]], "r--", lw=1)
        ax.plot(c[0], c[1], "ro")
        ax.annotate(f"arm {k}: {labels[k]}", (c[0], c[1]), color="r", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path


__all__ = ["draw_grasps"]
