"""The export side of a hand: its reduced MuJoCo model as an ``MjSpec``, a standalone MJCF
file (with copies of its meshes) and the MuJoCo ``qpos`` of a joint vector.

The runtime side (kinematics, contact candidates, collision spheres) is
:class:`graspsmith.hands.model.HandModel`; each hand holds one :class:`MujocoExport` as
``hand.export``.
"""

from __future__ import annotations

import functools
import hashlib
import shutil
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch

from graspsmith.errors import HandModelError, ShapeError
from graspsmith.hands.build import add_excludes
from graspsmith.hands.coupling import JointCoupling
from graspsmith.hands.mjcf import ModelSource, build_hand_mjspec, place_root
from graspsmith.hands.spec import HandSpec


@functools.lru_cache(maxsize=32)
def _asset_elements(ms: mujoco.MjSpec, base: Path) -> list[tuple[Any, Path]]:
    """(element, absolute file) of every mesh, texture and height field with a file.

    Relative files are found as MuJoCo does: meshes and height fields under ``meshdir``,
    textures under ``texturedir``, both relative to the model file's folder ``base``.
    """
    out: list[tuple[Any, Path]] = []
    for elems, d in ((ms.meshes, ms.meshdir), (ms.hfields, ms.meshdir), (ms.textures, ms.texturedir)):
        for e in elems:
            f = getattr(e, "file", "")
            if not f:
                continue
            p = Path(f)
            out.append((e, p if p.is_absolute() else base / (d or "") / p))
    return out


def _copy_assets(ms: mujoco.MjSpec, base: Path, xml_dir: Path, assets_dir: str) -> None:
    """Copy the spec's asset files into ``xml_dir / assets_dir`` and point the spec there."""
    from graspsmith.data.atomic import atomic_path

    if Path(assets_dir).is_absolute() or ".." in Path(assets_dir).parts:
        raise HandModelError(f"assets_dir must be a folder name relative to the model file, got {assets_dir!r}")
    dest = xml_dir / assets_dir
    used: dict[str, Path] = {}
    for e, src in _asset_elements(ms, base):
        if not src.is_file():
            raise HandModelError(f"{base}: asset file {src} of the hand model is missing")
        rel = Path(e.file)
        if rel.is_absolute() or ".." in rel.parts or used.get(rel.as_posix(), src) != src:
            tag = hashlib.sha256(str(src).encode()).hexdigest()[:8]
            rel = Path(f"{tag}_{src.name}")
        used[rel.as_posix()] = src
        target = dest / rel
        if not (target.is_file() and target.read_bytes() == src.read_bytes()):
            with atomic_path(target) as tmp:
                shutil.copyfile(src, tmp)
        e.file = rel.as_posix()
    ms.modelfiledir = str(xml_dir)  # so compiling for to_xml finds the copies
    ms.meshdir = assets_dir
    ms.texturedir = assets_dir


class MujocoExport:
    """The reduced MuJoCo model of one hand (root at the origin, no free joint, the spec's
    couplings as equalities) and the map from independent joints to its ``qpos``.

    Args:
        spec: the hand's metadata.
        source: its resolved model file.
        rest_excludes: contact exclusions found at the rest pose (see ``hands.build``).
        mj_model: the compiled reduced model (``qpos0`` and joint addresses).
        coupling: independent joints -> all joints.
    """

    def __init__(self, spec: HandSpec, source: ModelSource, rest_excludes: Any, mj_model: mujoco.MjModel,
                 coupling: JointCoupling) -> None:
        self.spec, self.source, self.mj_model, self.coupling = spec, source, mj_model, coupling
        self._rest_excludes = rest_excludes
        self._qpos0 = np.asarray(mj_model.qpos0, dtype=np.float64)
        self._qpos_adr = [int(mj_model.jnt_qposadr[j]) for j in range(mj_model.njnt)]

    def mujoco_spec(self, translation: np.ndarray | None = None,
                    rotation: np.ndarray | None = None) -> mujoco.MjSpec:
        """A fresh ``MjSpec`` of the reduced hand, root placed at the given pose.

        Its compiled ``qpos`` layout is that of :meth:`to_qpos`. The integrator is
        ``implicitfast``.

        Args:
            translation: (3,) root position in the world [m] (default origin).
            rotation: (3, 3) root orientation (default identity).
        """
        ms = build_hand_mjspec(self.spec, self.source)
        add_excludes(ms, self._rest_excludes)
        if translation is not None or rotation is not None:
            place_root(ms, self.spec.root_body,
                       np.eye(3) if rotation is None else np.asarray(rotation, dtype=float),
                       np.zeros(3) if translation is None else np.asarray(translation, dtype=float))
        return ms

    def asset_files(self) -> list[tuple[str, Path]]:
        """Every file the reduced model loads: ``(file attribute as in the model, absolute path)``
        of each mesh, texture and height field, in model order."""
        ms = self.mujoco_spec()
        return [(str(e.file), p) for e, p in _asset_elements(ms, self.source.file.parent)]

    def write_xml(self, path: str | Path, translation: np.ndarray | None = None,
                  rotation: np.ndarray | None = None, assets_dir: str | None = None) -> Path:
        """Write the reduced hand (see :meth:`mujoco_spec`) as a standalone MJCF file.

        With ``assets_dir`` (a folder name relative to the file, e.g. ``"hand_assets"``) every
        mesh, texture and height field the model loads is copied there and ``meshdir`` /
        ``texturedir`` point to it relatively (MuJoCo resolves them against the model
        file's folder), so the file and the folder can be copied anywhere together. Without
        it the directories are made absolute (the file then loads only on this machine).
        Either way it loads with ``mujoco.MjModel.from_xml_path`` with the ``qpos`` layout of
        :meth:`to_qpos`. Written atomically (each copied asset too).

        Args:
            path: target ``.xml`` file.
            translation, rotation: optional root pose, as in :meth:`mujoco_spec`.
            assets_dir: folder for copies of the assets, relative to ``path``'s folder.
        Returns:
            The written path.
        """
        from graspsmith.data.atomic import atomic_write_bytes

        ms = self.mujoco_spec(translation, rotation)
        base = self.source.file.parent
        if assets_dir is not None:
            _copy_assets(ms, base, Path(path).parent, assets_dir)
        else:
            for attr in ("meshdir", "texturedir"):
                d = getattr(ms, attr)
                setattr(ms, attr, str(base / d) if d and not Path(d).is_absolute() else (d or str(base)))
        try:
            xml = ms.to_xml()
        except Exception as exc:
            raise HandModelError(f"{self.source.file}: cannot write the reduced hand as MJCF: {exc}") from exc
        atomic_write_bytes(path, xml.encode())
        return Path(path)

    def to_qpos(self, q: torch.Tensor | np.ndarray) -> np.ndarray:
        """Full MuJoCo ``qpos`` of the reduced hand model (:meth:`mujoco_spec`).

        Args:
            q: (B, D) or (D,) independent joints [rad or m].
        Returns:
            (B, nq) float64 numpy array, couplings applied.
        Raises:
            ShapeError: ``q`` is not (B, D).
        """
        qt = torch.as_tensor(np.asarray(q.detach().cpu() if isinstance(q, torch.Tensor) else q),
                             dtype=torch.float64)
        if qt.ndim == 1:
            qt = qt[None]
        n_dof = len(self.coupling.independent)
        if qt.ndim != 2 or qt.shape[1] != n_dof:
            raise ShapeError(f"{self.spec.name}: q must have shape (B, {n_dof}), got {tuple(qt.shape)}")
        full = self.coupling.full(qt).numpy()
        out = np.tile(self._qpos0, (full.shape[0], 1))
        out[:, self._qpos_adr] = full
        return out

    def joints_in_file(self) -> int:
        """Joints of the original model file (before the reduction)."""
        return len(mujoco.MjSpec.from_file(str(self.source.file)).joints)


__all__ = ["MujocoExport"]
