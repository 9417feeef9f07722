"""Grids of grasp renders: labelled tiles in one PNG."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from graspsmith.data.atomic import atomic_write_bytes
from graspsmith.errors import ConfigError, ShapeError
from graspsmith.rigid.evaluate.render import GraspRenderer, ViewCfg
from graspsmith.rigid.evaluate.scene import GraspScene
from graspsmith.rigid.evaluate.trial import GraspInput

#: Grey of the grid's borders and empty cells.
GRID_RGB = (215, 215, 215)


def _font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1 has one bitmap size
        return ImageFont.load_default()


def grasp_grid(images: Sequence[np.ndarray], labels: Sequence[str] | None = None,
               ncols: int = 4, *, label_height: int = 18, pad: int = 2) -> np.ndarray:
    """Tile equally sized images into a grid, each with its label on a strip above it.

    Args:
        images: N images, each (H, W, 3) uint8.
        labels: N strings (or None for no label strips); a ``\n`` starts a second line (the
            font shrinks to fit the strip).
        ncols: columns (>= 1); the last row is padded with the grid's grey.
        label_height: height of a label strip [px].
        pad: grey border around each tile [px].
    Returns:
        (rows * (H + label_height + 2 pad), ncols * (W + 2 pad), 3) uint8, rows = ceil(N / ncols).
    Raises:
        ShapeError: no images, images of different shapes, or a label count other than N.
    """
    from PIL import Image, ImageDraw

    if ncols < 1:
        raise ConfigError(f"ncols must be >= 1, got {ncols}")
    if len(images) == 0:
        raise ShapeError("grasp_grid needs at least one image, got 0")
    arrs = [np.asarray(a) for a in images]
    shape = arrs[0].shape
    for i, a in enumerate(arrs):
        if a.shape != shape or a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
            raise ShapeError(f"image {i} is {a.shape} {a.dtype}; every image must be "
                             f"(H, W, 3) uint8 like image 0 {shape}")
    if labels is not None and len(labels) != len(arrs):
        raise ShapeError(f"{len(labels)} labels for {len(arrs)} images")
    H, W = shape[0], shape[1]
    lh = label_height if labels is not None else 0
    th, tw = H + lh + 2 * pad, W + 2 * pad
    nrows = math.ceil(len(arrs) / ncols)
    canvas = Image.new("RGB", (ncols * tw, nrows * th), GRID_RGB)
    draw = ImageDraw.Draw(canvas)
    lines = max((str(t).count("\n") + 1 for t in labels), default=1) if labels is not None else 1
    font = _font(max(8, (lh - 4) // lines - 2)) if lh else None
    for i, a in enumerate(arrs):
        r, c = divmod(i, ncols)
        x, y = c * tw + pad, r * th + pad
        canvas.paste(Image.fromarray(a), (x, y + lh))
        if labels is not None:
            draw.text((x + 2, y + 2), str(labels[i]), fill=(0, 0, 0), font=font)
    return np.asarray(canvas, dtype=np.uint8)


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write an (H, W, 3) uint8 image as PNG, atomically."""
    import io

    from PIL import Image

    a = np.asarray(image)
    if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
        raise ShapeError(f"image must be (H, W, 3) uint8, got {a.shape} {a.dtype}")
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format="PNG")
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)


def write_grasp_grid(path: str | Path, scene: GraspScene, grasps: Sequence[GraspInput], *,
                     success: Sequence[bool | None] | None = None,
                     contact_points: Any = None, contact_normals: Any = None,
                     labels: Sequence[str] | None = None, ncols: int = 4,
                     view: ViewCfg | None = None, label_height: int = 18) -> Path:
    """Render grasps of one object (one scene) and write them as one PNG grid.

    Args:
        path: the ``.png`` to write (atomically).
        scene: the test scene of the grasps' run.
        grasps: N grasps.
        success: N outcomes (None entries: unknown), or None for all unknown.
        contact_points: (N, C, 3) float, object frame [m], or None.
        contact_normals: (N, C, 3) float, object frame, or None.
        labels: N tile labels; default ``"#<grasp_id> ok|fail"``.
        ncols: grid columns.
        view: camera settings (default :class:`ViewCfg`).
        label_height: height of each label strip [px] (about 14 px per line of text).
    Returns:
        ``path``.
    """
    n = len(grasps)
    outcome: list[bool | None] = [None] * n if success is None else list(success)
    if len(outcome) != n:
        raise ShapeError(f"{len(outcome)} success values for {n} grasps")
    cps = None if contact_points is None else np.asarray(contact_points, dtype=np.float64)
    cns = None if contact_normals is None else np.asarray(contact_normals, dtype=np.float64)
    for name, a in (("contact_points", cps), ("contact_normals", cns)):
        if a is not None and (a.ndim != 3 or a.shape[0] != n or a.shape[2] != 3):
            raise ShapeError(f"{name} must have shape (N={n}, C, 3), got {a.shape}")
    if labels is None:
        word = {True: "ok", False: "fail", None: "?"}
        labels = [f"#{g.grasp_id} {word[s]}" for g, s in zip(grasps, outcome, strict=True)]
    images = []
    with GraspRenderer(scene, view) as r:
        for i, g in enumerate(grasps):
            images.append(r.render(g, success=outcome[i],
                                   contact_points=None if cps is None else cps[i],
                                   contact_normals=None if cns is None else cns[i]))
    return write_png(path, grasp_grid(images, labels, ncols, label_height=label_height))


__all__ = ["GRID_RGB", "grasp_grid", "write_grasp_grid", "write_png"]
