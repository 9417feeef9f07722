"""A single pinhole depth camera looking at the table: partial point clouds of cloth.

Camera frame (OpenCV): x right, y down, z forward (optical axis). Pixel (u, v) has its ray
``((u - cx) / fx, (v - cy) / fy, 1)`` in the camera frame. Only the cloth is rendered (the
table is treated as segmented away); rays are cast with Embree
(:meth:`graspsmith.geometry.raycast.RayCaster.first_hit`), so only the surface the camera
sees comes back. Depth noise is Gaussian along the optical axis (z-depth).

Default camera: 160 x 120 px, fx = fy = 140 px (about 60 x 47 degrees field of view),
principal point at the image centre, centre at (0, -0.8, 1.2) m looking at the table
origin with world +z up in the image (about 56 degrees below horizontal, 1.44 m away).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from graspsmith.errors import ConfigError, ShapeError
from graspsmith.geometry.raycast import RayCaster


@dataclass(frozen=True)
class DepthCamera:
    """Pinhole depth camera.

    Attributes:
        width: image width [px].
        height: image height [px].
        fx: focal length along u [px].
        fy: focal length along v [px].
        cx: principal point u [px] (None: image centre).
        cy: principal point v [px] (None: image centre).
        position: (3,) camera centre, world frame [m].
        look_at: (3,) point on the optical axis, world frame [m].
        up: (3,) world direction that appears up in the image.
        depth_noise_std: std of Gaussian z-depth noise [m] (0: none).
    """

    width: int = 160
    height: int = 120
    fx: float = 140.0
    fy: float = 140.0
    cx: float | None = None
    cy: float | None = None
    position: tuple[float, float, float] = (0.0, -0.8, 1.2)
    look_at: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    depth_noise_std: float = 0.0

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if not (isinstance(v, int) and 1 <= v <= 4096):
                raise ConfigError(f"DepthCamera.{name} must be an int in [1, 4096], got {v!r}")
        for name in ("fx", "fy"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"DepthCamera.{name} must be > 0 [px], got {v!r}")
        if not (math.isfinite(self.depth_noise_std) and self.depth_noise_std >= 0):
            raise ConfigError(f"DepthCamera.depth_noise_std must be >= 0 [m], got {self.depth_noise_std!r}")
        for name in ("position", "look_at", "up"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.isfinite(v).all():
                raise ConfigError(f"DepthCamera.{name} must be 3 finite numbers, got {getattr(self, name)!r}")
        fwd = np.subtract(self.look_at, self.position)
        if np.linalg.norm(fwd) < 1e-9 or np.linalg.norm(np.cross(fwd, self.up)) < 1e-9:
            raise ConfigError(
                f"DepthCamera: look_at {self.look_at} must differ from position {self.position} "
                f"and not be parallel to up {self.up}"
            )

    def intrinsics(self) -> np.ndarray:
        """(3, 3) float K matrix [px]."""
        cx = (self.width - 1) / 2 if self.cx is None else self.cx
        cy = (self.height - 1) / 2 if self.cy is None else self.cy
        return np.array([[self.fx, 0.0, cx], [0.0, self.fy, cy], [0.0, 0.0, 1.0]])

    def T_world_camera(self) -> np.ndarray:
        """(4, 4) float pose of the camera in the world (maps camera-frame points to world)."""
        p = np.asarray(self.position, float)
        z = np.asarray(self.look_at, float) - p
        z /= np.linalg.norm(z)
        x = np.cross(z, np.asarray(self.up, float))
        x /= np.linalg.norm(x)
        y = np.cross(z, x)  # image down
        T = np.eye(4)
        T[:3, :3] = np.stack([x, y, z], axis=1)
        T[:3, 3] = p
        return T

    def to_dict(self) -> dict:
        return {
            "width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy,
            "cx": self.cx, "cy": self.cy, "position": list(self.position),
            "look_at": list(self.look_at), "up": list(self.up),
            "depth_noise_std": self.depth_noise_std,
        }


@dataclass(frozen=True)
class PointCloud:
    """What one depth camera sees of a cloth.

    Attributes:
        points: (N, 3) float, world frame [m] (with depth noise when configured).
        face_index: (N,) int, the cloth triangle each pixel ray hit.
        vertex_index: (N,) int, the hit triangle's vertex nearest the (noise-free) hit.
        pixels: (N, 2) int (u, v) pixel of each point.
        depth: (N,) float z-depth in the camera frame [m] (noisy when configured).
        camera: the camera.
    """

    points: np.ndarray
    face_index: np.ndarray
    vertex_index: np.ndarray
    pixels: np.ndarray
    depth: np.ndarray
    camera: DepthCamera


def render_point_cloud(vertices: np.ndarray, faces: np.ndarray, camera: DepthCamera,
                       rng: np.random.Generator | None = None) -> PointCloud:
    """Cast one ray per pixel and keep the first cloth hit.

    Args:
        vertices: (V, 3) float cloth vertices, world frame [m].
        faces: (F, 3) int triangles.
        camera: the camera.
        rng: generator for the depth noise (required when ``depth_noise_std > 0``).
    Returns:
        :class:`PointCloud` (N = pixels whose ray hits the cloth).
    """
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ShapeError(f"vertices must be (V, 3) and faces (F, 3), got {v.shape} and {f.shape}")
    if camera.depth_noise_std > 0 and rng is None:
        raise ConfigError("render_point_cloud: depth_noise_std > 0 needs an rng")
    K = camera.intrinsics()
    T = camera.T_world_camera()
    uu, vv = np.meshgrid(np.arange(camera.width), np.arange(camera.height))
    pix = np.stack([uu.ravel(), vv.ravel()], axis=1)  # (P, 2)
    d_cam = np.stack([(pix[:, 0] - K[0, 2]) / K[0, 0], (pix[:, 1] - K[1, 2]) / K[1, 1],
                      np.ones(len(pix))], axis=1)  # (P, 3), z = 1
    d_world = d_cam @ T[:3, :3].T
    origins = np.broadcast_to(T[:3, 3], d_world.shape).copy()
    face, loc = RayCaster(v, f).first_hit(origins, d_world)
    hit = face >= 0
    face, loc, pix, d_cam = face[hit], loc[hit], pix[hit], d_cam[hit]
    depth = (loc - T[:3, 3]) @ T[:3, 2]  # (N,) z-depth
    tri = f[face]  # (N, 3)
    dist = np.linalg.norm(v[tri] - loc[:, None, :], axis=2)
    vid = tri[np.arange(len(tri)), dist.argmin(axis=1)]
    if camera.depth_noise_std > 0:
        assert rng is not None  # checked at the top
        depth = depth + rng.normal(0.0, camera.depth_noise_std, size=depth.shape)
        loc = T[:3, 3] + (d_cam * depth[:, None]) @ T[:3, :3].T
    return PointCloud(points=loc, face_index=face, vertex_index=vid, pixels=pix.astype(np.int64),
                      depth=depth, camera=camera)


__all__ = ["DepthCamera", "PointCloud", "render_point_cloud"]
