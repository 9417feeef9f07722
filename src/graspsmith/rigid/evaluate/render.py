"""Offscreen MuJoCo renders of rigid grasps in their test scene.

* :class:`GraspRenderer` / :func:`render_grasp` draw one grasp in its test scene
  (:mod:`~graspsmith.rigid.evaluate.scene`), placed exactly as a trial places it
  (:func:`~graspsmith.rigid.evaluate.trial.set_grasp_pose`: the stored grasp configuration,
  before any simulation), or any simulated state of it (:meth:`GraspRenderer.render_state`,
  used by :mod:`~graspsmith.rigid.evaluate.view`). The camera's direction is fixed in the
  **object frame**, so the object looks the same in every tile of an object's grid and the
  hands differ; its distance is fitted to the bounding sphere of hand and object, so no
  hand is cropped. The object is tinted by the outcome (green success, red failure, grey
  unknown); contacts are yellow spheres, the outward surface normals blue arrows.
* Grids of renders: :mod:`~graspsmith.rigid.evaluate.grid`; plots:
  :mod:`~graspsmith.rigid.evaluate.plots`; the HTML index:
  :mod:`~graspsmith.rigid.evaluate.html_index`.

Offscreen OpenGL: the ``MUJOCO_GL`` environment variable chooses the backend when it is set
(``egl``, ``osmesa`` or ``glfw``). When it is not, the first render selects ``egl``, which
works headless on a GPU driver and, without one, on Mesa's llvmpipe (Debian packages
``libegl1 libopengl0 libegl-mesa0 libgl1-mesa-dri``, see ``scripts/install.sh``). MuJoCo
reads ``MUJOCO_GL`` once, when ``mujoco`` is imported, and this package imports ``mujoco``
early, so the context class is picked here explicitly instead of relying on that.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from graspsmith.errors import ConfigError, DependencyMissingError, ShapeError
from graspsmith.rigid.evaluate.scene import GraspScene
from graspsmith.rigid.evaluate.trial import GraspInput, set_grasp_pose

#: Debian packages of headless EGL rendering on Mesa (llvmpipe when there is no GPU).
EGL_PACKAGES = ("libegl1", "libopengl0", "libegl-mesa0", "libgl1-mesa-dri")

#: Object tint by outcome (RGBA in [0, 1]).
SUCCESS_RGBA = (0.20, 0.75, 0.30, 1.0)
FAILURE_RGBA = (0.85, 0.20, 0.20, 1.0)
UNKNOWN_RGBA = (0.60, 0.60, 0.60, 1.0)
CONTACT_RGBA = (1.00, 0.85, 0.05, 1.0)
NORMAL_RGBA = (0.10, 0.35, 1.00, 1.0)
PUSH_RGBA = (0.85, 0.25, 0.85, 1.0)
BACKGROUND_RGB = (255, 255, 255)

_GL_MODULES = {"egl": "mujoco.egl", "osmesa": "mujoco.osmesa", "glfw": "mujoco.glfw"}
_GL_OFF = ("disable", "disabled", "off", "false", "0")


def gl_backend() -> str:
    """The offscreen OpenGL backend the next render uses: ``MUJOCO_GL`` if set, else ``egl``.

    Raises:
        ConfigError: ``MUJOCO_GL`` disables rendering or names an unknown backend.
    """
    name = os.environ.get("MUJOCO_GL", "").strip().lower()
    if not name:
        return "egl"
    if name in _GL_OFF:
        raise ConfigError(f"MUJOCO_GL={name!r} disables rendering; unset it or use egl/osmesa")
    if name in ("glx", "enable", "enabled", "on", "true", "1"):
        return "glfw"
    if name not in _GL_MODULES:
        raise ConfigError(f"MUJOCO_GL={name!r} is not a backend graspsmith renders with; "
                          f"use one of {sorted(_GL_MODULES)}")
    return name


def _gl_context(width: int, height: int) -> Any:
    """A current offscreen OpenGL context of at least ``width`` x ``height`` pixels."""
    if not os.environ.get("MUJOCO_GL", "").strip():
        os.environ["MUJOCO_GL"] = "egl"  # the choice, visible to anything that asks later
    name = gl_backend()
    hint = (f"install the Debian packages {' '.join(EGL_PACKAGES)} (scripts/install.sh)"
            if name == "egl" else "install libosmesa6" if name == "osmesa" else
            "a display is needed; use MUJOCO_GL=egl on a headless machine")
    try:
        ctx = importlib.import_module(_GL_MODULES[name]).GLContext(width, height)
        ctx.make_current()
    except Exception as exc:
        raise DependencyMissingError(
            f"MuJoCo offscreen rendering with MUJOCO_GL={name} failed ({type(exc).__name__}: "
            f"{exc}); {hint}") from exc
    return ctx


@dataclass(frozen=True)
class ViewCfg:
    """Camera and drawing settings of a grasp render.

    The camera looks from the direction (``azimuth``, ``elevation``) of the **object
    frame** (azimuth about the object's +z from its +x, elevation above its xy-plane), with
    the object's +z up on screen. With ``fit`` (the default) it looks at the centre of the
    bounding box of hand and object and stands just far enough away for their bounding
    sphere to fit the image, so no part of the hand is cropped; without, it looks at the
    object's centre from ``distance`` object radii.

    Attributes:
        width, height: image size [px].
        azimuth: [deg]. elevation: [deg], in (-90, 90).
        fit: frame hand and object together (see above).
        margin: with ``fit``, the bounding sphere's radius times this fills the shorter side
            of the image (>= 1).
        distance: without ``fit``, the camera distance in radii of the object's bounding
            sphere (> 1).
        fovy: vertical field of view [deg].
        hand_alpha: opacity of the hand geoms in [0, 1] (below 1 shows contacts behind
            fingers).
        contact_radius: contact sphere radius [m]; None: 2.5 % of the framed half height
            or width (the larger), clipped to [2, 10] mm.
        normal_length: normal arrow length [m]; None: 50 % of the object's radius, clipped
            to [1.5, 5] cm.
    """

    width: int = 320
    height: int = 240
    azimuth: float = -60.0
    elevation: float = 30.0
    fit: bool = True
    margin: float = 1.05
    distance: float = 4.0
    fovy: float = 45.0
    hand_alpha: float = 0.8
    contact_radius: float | None = None
    normal_length: float | None = None

    def __post_init__(self) -> None:
        for k in ("width", "height"):
            v = getattr(self, k)
            if not (isinstance(v, int | np.integer) and 1 <= v <= 8192):
                raise ConfigError(f"ViewCfg.{k} must be an integer in [1, 8192] px, got {v!r}")
        if not -90.0 < self.elevation < 90.0:
            raise ConfigError(f"ViewCfg.elevation must lie in (-90, 90) deg, got {self.elevation}")
        if not (self.distance > 1.0 and math.isfinite(self.distance)):
            raise ConfigError(f"ViewCfg.distance must be a finite number > 1 (object radii), got {self.distance}")
        if not (1.0 <= self.margin <= 10.0):
            raise ConfigError(f"ViewCfg.margin must lie in [1, 10], got {self.margin}")
        if not 1.0 <= self.fovy <= 150.0:
            raise ConfigError(f"ViewCfg.fovy must lie in [1, 150] deg, got {self.fovy}")
        if not 0.0 <= self.hand_alpha <= 1.0:
            raise ConfigError(f"ViewCfg.hand_alpha must lie in [0, 1], got {self.hand_alpha}")
        for k in ("contact_radius", "normal_length"):
            v = getattr(self, k)
            if v is not None and not (v > 0 and math.isfinite(v)):
                raise ConfigError(f"ViewCfg.{k} must be None or a finite number > 0 [m], got {v}")


def _object_points(m: mujoco.MjModel, geoms: np.ndarray) -> np.ndarray:
    """(P, 3) vertices of the object's mesh geoms in the object (body) frame [m]."""
    pts = []
    for g in geoms:
        mid = int(m.geom_dataid[g])
        if mid < 0:
            continue
        v = m.mesh_vert[m.mesh_vertadr[mid]: m.mesh_vertadr[mid] + m.mesh_vertnum[mid]]
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, m.geom_quat[g])
        pts.append(v @ R.reshape(3, 3).T + m.geom_pos[g])
    if not pts:
        raise ShapeError("the scene's object has no mesh geoms to frame")
    return np.concatenate(pts)


def _geom_points(m: mujoco.MjModel, geoms: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """(geom id, (V, 3) points in the geom's frame [m]) whose box bounds each geom: a mesh's
    vertices, else the corners of the box around its bounding sphere."""
    out = []
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64)
    for g in geoms:
        mid = int(m.geom_dataid[g])
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and mid >= 0:
            a = int(m.mesh_vertadr[mid])
            out.append((int(g), np.asarray(m.mesh_vert[a: a + int(m.mesh_vertnum[mid])], dtype=np.float64)))
        else:
            out.append((int(g), float(m.geom_rbound[g]) * corners))
    return out


def _as_points(name: str, a: Any) -> np.ndarray | None:
    if a is None:
        return None
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ShapeError(f"{name} must have shape (C, 3), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ShapeError(f"{name} must be finite")
    return arr


@dataclass(frozen=True)
class CameraFrame:
    """Where the camera of a render looks, fixed for a sequence of frames.

    Attributes:
        p_wo: (3,) object origin in the scene's world (the hand frame) [m].
        R_wo: (3, 3) object frame -> world rotation.
        centre: (3,) the point looked at, object frame [m].
        half_extent: (3,) half sizes [m] of the box around ``centre`` that the image must
            show, along the camera's right, up and backward axes.
    """

    p_wo: np.ndarray
    R_wo: np.ndarray
    centre: np.ndarray
    half_extent: np.ndarray

    @property
    def radius(self) -> float:
        """Radius of the box's bounding sphere [m]."""
        return float(np.linalg.norm(self.half_extent))


class GraspRenderer:
    """Offscreen renders of grasps in one test scene; holds one OpenGL context.

    It simulates nothing and leaves ``scene.data`` alone (it works on its own ``MjData``).
    Use as a context manager, or call :meth:`close`.

    Args:
        scene: the scene from :func:`~graspsmith.rigid.evaluate.scene.build_scene`.
        view: camera and drawing settings (default :class:`ViewCfg`).
    Raises:
        DependencyMissingError: no OpenGL context could be made (the message names the
            packages to install).
    """

    def __init__(self, scene: GraspScene, view: ViewCfg | None = None) -> None:
        self.view = ViewCfg() if view is None else view
        m = scene.model
        self._scene = dataclasses.replace(scene, data=mujoco.MjData(m))
        self._object_geoms = {int(g) for g in scene.object_geoms}
        pts = _object_points(m, scene.object_geoms)
        self._object_pts = pts  # (P, 3) object frame [m]
        self._hand_geoms = _geom_points(m, np.flatnonzero(scene.hand_body_mask[m.geom_bodyid]))
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        self.object_centre = 0.5 * (lo + hi)  # (3,) object frame [m]
        self.object_radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-4)  # [m]
        w, h = self.view.width, self.view.height
        # The offscreen buffer is sized by the model's visual settings (no effect on physics).
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), w)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), h)
        self._gl = _gl_context(w, h)
        self._con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._scn = mujoco.MjvScene(m, maxgeom=m.ngeom + 2000)
        self._opt = mujoco.MjvOption()
        self._cam = mujoco.MjvCamera()
        self._rect = mujoco.MjrRect(0, 0, w, h)

    def __enter__(self) -> GraspRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Free the OpenGL resources (idempotent)."""
        if getattr(self, "_con", None) is not None:
            self._gl.make_current()
            self._con.free()
            self._con = None
        if getattr(self, "_gl", None) is not None:
            self._gl.free()
            self._gl = None

    def _view_axes(self) -> np.ndarray:
        """(3, 3) rows: the camera's right, up and backward (towards the camera) axes in the
        object frame."""
        v = self.view
        az, el = math.radians(v.azimuth), math.radians(v.elevation)
        back = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        up = np.array([0.0, 0.0, 1.0]) - math.sin(el) * back
        up /= np.linalg.norm(up)
        return np.stack([np.cross(-back, up), up, back])

    def _hand_points(self) -> np.ndarray:
        """(P, 3) world points of the hand's geoms in the current ``data``: mesh vertices,
        and the bounding-sphere box corners of primitives."""
        d = self._scene.data
        out = [np.zeros((0, 3))]
        for g, local in self._hand_geoms:
            R = d.geom_xmat[g].reshape(3, 3)
            out.append(local @ R.T + d.geom_xpos[g])
        return np.concatenate(out)

    def camera_frame(self, qpos: np.ndarray | None = None) -> CameraFrame:
        """The camera that frames hand and object in state ``qpos`` ((nq,), the scene's
        generalized coordinates; default: the renderer's last drawn state)."""
        s, v = self._scene, self.view
        d = s.data
        if qpos is not None:
            self._set_qpos(qpos)
        p_wo = d.xpos[s.object_body].copy()
        R_wo = d.xmat[s.object_body].reshape(3, 3).copy()
        axes = self._view_axes()
        if not v.fit:
            r = self.object_radius
            return CameraFrame(p_wo, R_wo, self.object_centre.copy(), np.array([r, r, r]))
        hand_o = (self._hand_points() - p_wo) @ R_wo  # (P, 3) object frame
        pts = np.concatenate([self._object_pts, hand_o]) @ axes.T  # (P, 3) view axes
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre = axes.T @ (0.5 * (lo + hi))
        return CameraFrame(p_wo, R_wo, centre, np.maximum(0.5 * (hi - lo), 1e-4))

    def _camera(self, f: CameraFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Camera position, forward and up in the scene's world frame [m], and its distance
        from the point looked at [m]."""
        v = self.view
        right, up, back = self._view_axes()
        if v.fit:
            # The box's near face at the distance where its half width and height fit the
            # frustum: every point behind that face then lies inside the image.
            tan_v = math.tan(math.radians(v.fovy) / 2)
            tan_h = tan_v * v.width / v.height
            hx, hy, hz = v.margin * f.half_extent
            dist = max(hx / tan_h, hy / tan_v) + hz
        else:
            dist = v.distance * self.object_radius
        look = f.p_wo + f.R_wo @ f.centre
        pos = look + dist * (f.R_wo @ back)
        return pos, -(f.R_wo @ back), f.R_wo @ up, dist

    def render(self, grasp: GraspInput, *, success: bool | None = None,
               contact_points: Any = None, contact_normals: Any = None) -> np.ndarray:
        """Render one grasp at its stored configuration (as a trial places it).

        Args:
            grasp: the grasp; its stored pose and ``qpos`` place hand and object.
            success: tints the object green (True), red (False) or grey (None).
            contact_points: (C, 3) float, object frame [m], drawn as spheres.
            contact_normals: (C, 3) float, object frame, outward unit normals at
                ``contact_points``, drawn as arrows (needs ``contact_points``).
        Returns:
            (H, W, 3) uint8 RGB image, row 0 at the top.
        Raises:
            ShapeError: contacts of the wrong shape, or normals without points.
        """
        s = self._scene
        set_grasp_pose(s, grasp)
        mujoco.mj_forward(s.model, s.data)
        return self._draw(self.camera_frame(), success, contact_points, contact_normals, None)

    def render_state(self, qpos: np.ndarray, frame: CameraFrame | None = None, *,
                     success: bool | None = None, push: np.ndarray | None = None) -> np.ndarray:
        """Render a simulated state of the scene (a trial's ``data.qpos``).

        Args:
            qpos: (nq,) the scene's generalized coordinates.
            frame: the camera (from :meth:`camera_frame`; keep one for a whole replay so the
                object's motion shows); default: framed on this state.
        Raises:
            ShapeError: ``qpos`` is not (nq,).
            success: object tint, as in :meth:`render`.
            push: (3,) the push force's direction in the world (hand) frame, drawn as a
                magenta arrow leaving the object along it, or None.
        Returns:
            (H, W, 3) uint8 RGB image.
        """
        self._set_qpos(qpos)
        return self._draw(self.camera_frame() if frame is None else frame, success, None, None, push)

    def _set_qpos(self, qpos: np.ndarray) -> None:
        s = self._scene
        q = np.asarray(qpos, dtype=np.float64)
        if q.shape != (s.model.nq,):
            raise ShapeError(f"qpos must have shape ({s.model.nq},), got {q.shape}")
        s.data.qpos[:] = q
        mujoco.mj_forward(s.model, s.data)

    def _draw(self, f: CameraFrame, success: bool | None, contact_points: Any,
              contact_normals: Any, push: np.ndarray | None) -> np.ndarray:
        """Render the current ``data`` (after ``mj_forward``) through camera ``f``."""
        if self._con is None:
            raise ConfigError("this GraspRenderer is closed")
        pts = _as_points("contact_points", contact_points)
        nrm = _as_points("contact_normals", contact_normals)
        if nrm is not None and (pts is None or nrm.shape != pts.shape):
            raise ShapeError(f"contact_normals {nrm.shape} need contact_points of the same shape, "
                             f"got {None if pts is None else pts.shape}")
        s, v = self._scene, self.view
        m, d = s.model, s.data
        p_wo = d.xpos[s.object_body].copy()  # object frame -> world (= hand frame), now
        R_wo = d.xmat[s.object_body].reshape(3, 3).copy()
        pos, fwd, up, dist = self._camera(f)
        # A free camera sets the frustum (near/far planes from the model's extent); the GL
        # cameras are then overwritten with the object-frame view.
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._cam.lookat[:] = f.p_wo + f.R_wo @ f.centre
        self._cam.distance = dist
        mujoco.mjv_updateScene(m, d, self._opt, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL, self._scn)
        near = max(1e-3, 0.05 * f.radius)
        half_h = near * math.tan(math.radians(v.fovy) / 2)
        for c in self._scn.camera:
            c.pos[:] = pos
            c.forward[:] = fwd
            c.up[:] = up
            c.frustum_near = near
            c.frustum_far = 100.0 * (dist + f.radius)
            c.frustum_center = 0.0
            c.frustum_width = half_h * v.width / v.height
            c.frustum_bottom = -half_h
            c.frustum_top = half_h
        self._set_lights(pos, fwd, f.R_wo)
        self._add_geom(lambda g: self._backdrop(g, pos, fwd, up, dist + 3.0 * f.radius))
        tint = SUCCESS_RGBA if success is True else FAILURE_RGBA if success is False else UNKNOWN_RGBA
        for i in range(self._scn.ngeom):
            g = self._scn.geoms[i]
            if g.objtype != mujoco.mjtObj.mjOBJ_GEOM:
                continue
            if int(g.objid) in self._object_geoms:
                g.rgba[:] = tint
            elif v.hand_alpha < 1.0:
                g.rgba[3] = g.rgba[3] * v.hand_alpha
        # Markers scale with the framed view, so they stay visible however big the hand.
        r = v.contact_radius or float(np.clip(0.025 * f.half_extent[:2].max(), 0.002, 0.01))
        length = v.normal_length or float(np.clip(0.5 * self.object_radius, 0.015, 0.05))
        if pts is not None:
            pw = p_wo + pts @ R_wo.T  # (C, 3) world
            nw = None if nrm is None else nrm @ R_wo.T
            for k in range(len(pw)):
                self._add_geom(lambda g, k=k: mujoco.mjv_initGeom(
                    g, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([r, 0.0, 0.0]), pw[k],
                    np.eye(3).reshape(-1), np.array(CONTACT_RGBA, dtype=np.float32)))
                if nw is not None:
                    self._add_geom(lambda g, k=k: self._arrow(g, pw[k], pw[k] + length * nw[k], 0.3 * r))
        if push is not None:
            u = np.asarray(push, dtype=np.float64)
            u = u / max(float(np.linalg.norm(u)), 1e-12)
            com = d.xipos[s.object_body].copy()
            # From just outside the object along the push, a third of the view long.
            a = com + 0.6 * self.object_radius * u
            b = a + 0.35 * float(f.half_extent[:2].max()) * u
            self._add_geom(lambda g: self._arrow(g, a, b, 1.5 * r, PUSH_RGBA))
        self._gl.make_current()
        mujoco.mjr_render(self._rect, self._scn, self._con)
        rgb = np.empty((v.height, v.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(rgb, None, self._rect, self._con)
        return np.ascontiguousarray(np.flipud(rgb))

    def _set_lights(self, cam_pos: np.ndarray, cam_fwd: np.ndarray, R_wo: np.ndarray) -> None:
        """Replace the scene's lights: a headlight at the camera and a key light from the
        object's +z side (the model's own lights and headlight sit in the hand frame and
        would light each grasp differently)."""
        scn = self._scn
        key = R_wo @ np.array([0.3, -0.2, -1.0]) / np.linalg.norm([0.3, -0.2, -1.0])
        lights = ((cam_pos, cam_fwd, 0.25, 0.55, 1), (cam_pos - 2.0 * key, key, 0.05, 0.35, 0))
        scn.nlight = len(lights)
        for light, (p, direction, ambient, diffuse, head) in zip(scn.lights, lights, strict=False):
            light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
            light.pos[:] = p
            light.dir[:] = direction
            light.ambient[:] = ambient
            light.diffuse[:] = diffuse
            light.specular[:] = 0.15
            light.headlight = head
            light.castshadow = 0
            light.attenuation[:] = (1.0, 0.0, 0.0)

    def _backdrop(self, g: Any, cam_pos: np.ndarray, fwd: np.ndarray, up: np.ndarray,
                  dist: float) -> None:
        """A flat, unlit box ``dist`` [m] in front of the camera, behind hand and object,
        filling the view (MuJoCo clears to black, and depth cannot tell the background where
        geoms are transparent)."""
        v = self.view
        half_h = 1.2 * dist * math.tan(math.radians(v.fovy) / 2)
        half_w = half_h * v.width / v.height
        right = np.cross(fwd, up)
        mat = np.stack([right, up, -fwd], axis=1)  # columns: box x, y, z in the world
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_BOX, np.array([half_w, half_h, 1e-3]),
                            cam_pos + dist * fwd, mat.reshape(-1),
                            np.array([*np.asarray(BACKGROUND_RGB) / 255.0, 1.0], dtype=np.float32))
        g.emission = 1.0
        g.specular = 0.0
        g.shininess = 0.0
        g.reflectance = 0.0

    @staticmethod
    def _arrow(g: Any, a: np.ndarray, b: np.ndarray, width: float,
               rgba: tuple[float, ...] = NORMAL_RGBA) -> None:
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3),
                            np.eye(3).reshape(-1), np.array(rgba, dtype=np.float32))
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, width, a, b)

    def _add_geom(self, init: Any) -> None:
        scn = self._scn
        if scn.ngeom >= scn.maxgeom:
            return  # the scene is full: further markers are dropped, as MuJoCo does
        init(scn.geoms[scn.ngeom])
        scn.ngeom += 1


def render_grasp(scene: GraspScene, grasp: GraspInput, *, success: bool | None,
                 contact_points: Any = None, contact_normals: Any = None,
                 width: int = 320, height: int = 240, view: ViewCfg | None = None) -> np.ndarray:
    """Render one grasp (see :meth:`GraspRenderer.render`); makes and frees an OpenGL
    context, so use :class:`GraspRenderer` for many grasps.

    Args:
        width, height: image size [px] (they override ``view``'s).
    Returns:
        (height, width, 3) uint8 RGB.
    """
    cfg = dataclasses.replace(ViewCfg() if view is None else view, width=width, height=height)
    with GraspRenderer(scene, cfg) as r:
        return r.render(grasp, success=success, contact_points=contact_points,
                        contact_normals=contact_normals)


__all__ = [
    "BACKGROUND_RGB", "CONTACT_RGBA", "EGL_PACKAGES", "FAILURE_RGBA", "NORMAL_RGBA", "SUCCESS_RGBA",
    "PUSH_RGBA", "UNKNOWN_RGBA", "CameraFrame", "GraspRenderer", "ViewCfg", "gl_backend", "render_grasp",
]
