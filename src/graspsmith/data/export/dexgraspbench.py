"""Export a graspsmith run directory to DexGraspBench's grasp files (an outside judge).

DexGraspBench (JYChen18/DexGraspBench) replays one grasp per ``.npy`` file: a pickled dict

======================  ===========================================================
``obj_path``            folder of a processed object (``info/simplified.json``,
                        ``urdf/meshes/convex_piece_*.obj``)
``obj_scale``           uniform scale applied to those meshes
``obj_pose``            (7,) object pose in the world, ``[x, y, z, qw, qx, qy, qz]``
``pregrasp_qpos``,      (7 + J,) each: the pose of the **world frame of its hand MJCF**
``grasp_qpos``,         (a free joint, ``[x, y, z, qw, qx, qy, qz]``) followed by the J
``squeeze_qpos``        hand joints in the order of its compiled hand model
======================  ===========================================================

Its hand models are its own MJCFs (Menagerie-derived), ours are the run's
``hand_model.xml``. The two differ in where the hand sits in its model's world frame (ours
may be a reduced model whose root body carries an offset; its Shadow hand, for example,
puts ``rh_palm`` at ``z = 0.034`` and its LEAP palm at ``z = 0.1`` upside down). The
conversion therefore goes through a body both models share, the hand's root link
(``palm`` / ``rh_palm``)::

    T_obj_theirworld = T_obj_ourworld @ T_ourworld_root(q) @ inv(T_theirworld_root)

with ``T_ourworld_root(q)`` from MuJoCo forward kinematics of our model at the grasp and
``T_theirworld_root`` constant (its root link has no joint above it; checked). Joints are
mapped by name (:class:`HandMapping`). :func:`fk_residual` verifies a mapping by placing
both models and comparing the world positions of every body they share.

Objects are written in its object layout from convex pieces given by the caller (the
benchmark script passes the pieces our own evaluator collides with,
``graspsmith.rigid.evaluate.object_collision.convex_decomposition``), already scaled, so
``obj_scale`` is 1 and the object frame is the world frame (``obj_pose`` = identity). ``info/simplified.json`` states the summed piece volume as the
"mass at density 1", so the judge's own mass rule (it sets the density so that the object
weighs ``task.obj_mass``) gives exactly that mass in simulation.

Nothing here imports or needs the external repository; only :func:`fk_residual` reads its
hand MJCF, given by path.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from graspsmith.data.atomic import atomic_path, atomic_write_json
from graspsmith.data.grasp_set import GraspSet
from graspsmith.errors import ConfigError, HandModelError, ShapeError, StoreError

#: Identity object pose in its ``[x, y, z, qw, qx, qy, qz]`` convention.
IDENTITY_POSE = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class HandMapping:
    """How one of our hands corresponds to one of its hands.

    Attributes:
        ours: our registered hand name.
        theirs: its hand config name (``config/hand/<theirs>.yaml``).
        their_xml: its hand MJCF, relative to its checkout.
        root_body: the link both models share and that anchors the root frames.
        joint_renames: their joint name -> our joint name where they differ (else equal).
    """

    ours: str
    theirs: str
    their_xml: str
    root_body: str
    joint_renames: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("ours", "theirs", "their_xml", "root_body"):
            if not getattr(self, name):
                raise ConfigError(f"HandMapping.{name} must be non-empty, got {getattr(self, name)!r}")


#: The hands DexGraspBench ships (its ``config/hand``) that we also have. Joint names agree
#: (both come from MuJoCo Menagerie); the root link is the palm.
HAND_MAPPINGS: dict[str, HandMapping] = {
    "allegro": HandMapping("allegro", "allegro", "assets/hand/allegro/right_hand.xml", "palm"),
    "shadow": HandMapping("shadow", "shadow", "assets/hand/shadow/right_hand.xml", "rh_palm"),
    "leap": HandMapping("leap", "leap", "assets/hand/leap/right_hand.xml", "palm"),
}


def mapping_for(hand_name: str) -> HandMapping:
    """The :class:`HandMapping` of our hand ``hand_name``.

    Raises:
        ConfigError: DexGraspBench ships no model of that hand.
    """
    try:
        return HAND_MAPPINGS[hand_name]
    except KeyError:
        raise ConfigError(f"DexGraspBench has no model of hand {hand_name!r}; "
                          f"it ships {sorted(HAND_MAPPINGS)}") from None


# ------------------------------------------------------------------------------ rigid maths


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz quaternions -> (..., 3, 3) rotation matrices (normalised first)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def mat_to_quat(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit wxyz quaternions with w >= 0."""
    from scipy.spatial.transform import Rotation

    R = np.asarray(R, dtype=np.float64)
    xyzw = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat()
    q = xyzw[:, [3, 0, 1, 2]]
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    return q.reshape(*R.shape[:-2], 4)


def _pose_matrix(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(N, 3) translations and (N, 4) wxyz quaternions -> (N, 4, 4) homogeneous transforms."""
    T = np.tile(np.eye(4), (len(t), 1, 1))
    T[:, :3, :3] = quat_to_mat(q)
    T[:, :3, 3] = t
    return T


# ------------------------------------------------------------------------------ hand models


@dataclass(frozen=True)
class _Model:
    """A compiled MJCF hand: its joint order and a kinematics helper."""

    model: Any  # mujoco.MjModel
    joint_names: tuple[str, ...]

    @staticmethod
    def load(xml: str | os.PathLike) -> _Model:
        import mujoco

        try:
            m = mujoco.MjModel.from_xml_path(str(xml))
        except Exception as exc:  # mujoco raises ValueError with the parser message
            raise HandModelError(f"cannot load hand model {str(xml)!r}: {exc}") from exc
        names = []
        for j in range(m.njnt):
            jt = int(m.jnt_type[j])
            if jt in (int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)):
                raise HandModelError(f"{str(xml)!r}: joint {m.joint(j).name!r} is not a 1-DoF joint")
            names.append(m.joint(j).name)
        return _Model(m, tuple(names))

    def body_poses(self, qpos: np.ndarray) -> dict[str, np.ndarray]:
        """Body name -> (4, 4) pose in the model's world frame at joint positions ``qpos`` (Q,)."""
        import mujoco

        d = mujoco.MjData(self.model)
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        out = {}
        for b in range(1, self.model.nbody):
            T = np.eye(4)
            T[:3, :3] = d.xmat[b].reshape(3, 3)
            T[:3, 3] = d.xpos[b]
            out[self.model.body(b).name] = T
        return out

    def root_is_fixed(self, body: str) -> bool:
        """Whether no joint lies between the world and ``body``."""
        m = self.model
        try:
            b = m.body(body).id
        except KeyError:
            raise HandModelError(f"hand model has no body {body!r}") from None
        while b > 0:
            if m.body_jntnum[b] > 0:
                return False
            b = int(m.body_parentid[b])
        return True


@dataclass(frozen=True)
class QposMap:
    """Our MuJoCo joint order -> its joint order, with its root-link offset.

    Attributes:
        their_joint_names: (J,) its joint order.
        source: (J,) int, column of our ``mujoco_qpos`` for each of its joints.
        T_theirworld_root: (4, 4) its root link in its model's world frame.
        their_range: (J, 2) its joint limits [rad | m].
    """

    their_joint_names: tuple[str, ...]
    source: np.ndarray
    T_theirworld_root: np.ndarray
    their_range: np.ndarray


def build_qpos_map(mapping: HandMapping, our_joint_names: Sequence[str], their_xml: str | os.PathLike) -> QposMap:
    """Match its joints to ours by name and find its root-link offset.

    Raises:
        HandModelError: a joint of its model has no counterpart among ``our_joint_names``,
            or its root link moves with a joint.
    """
    theirs = _Model.load(their_xml)
    ours = list(our_joint_names)
    missing = [n for n in theirs.joint_names if mapping.joint_renames.get(n, n) not in ours]
    if missing:
        raise HandModelError(f"{mapping.ours} -> {mapping.theirs}: its joints {missing} have no "
                             f"counterpart among ours {ours}")
    source = np.array([ours.index(mapping.joint_renames.get(n, n)) for n in theirs.joint_names], dtype=np.int64)
    if not theirs.root_is_fixed(mapping.root_body):
        raise HandModelError(f"{str(their_xml)!r}: root link {mapping.root_body!r} moves with a joint")
    m = theirs.model
    T = theirs.body_poses(np.asarray(m.qpos0, dtype=np.float64))[mapping.root_body]
    rng = np.asarray(m.jnt_range, dtype=np.float64).reshape(-1, 2)
    return QposMap(theirs.joint_names, source, T, rng)


def root_poses(our_xml: str | os.PathLike, root_body: str, qpos: np.ndarray) -> np.ndarray:
    """(N, 4, 4) pose of ``root_body`` in our model's world frame at each row of ``qpos`` (N, Q)."""
    ours = _Model.load(our_xml)
    if root_body not in [ours.model.body(b).name for b in range(ours.model.nbody)]:
        raise HandModelError(f"{str(our_xml)!r} has no body {root_body!r}")
    if ours.root_is_fixed(root_body):
        T = ours.body_poses(np.asarray(ours.model.qpos0, dtype=np.float64))[root_body]
        return np.tile(T, (len(qpos), 1, 1))
    return np.stack([ours.body_poses(q)[root_body] for q in qpos])


def convert_poses(translation: np.ndarray, quaternion_wxyz: np.ndarray, T_ourworld_root: np.ndarray,
                  T_theirworld_root: np.ndarray) -> np.ndarray:
    """Its (N, 7) free-joint poses ``[x, y, z, qw, qx, qy, qz]`` of its hand's world frame.

    Args:
        translation: (N, 3) our hand root (model world frame) in the object frame [m].
        quaternion_wxyz: (N, 4) its orientation.
        T_ourworld_root: (N, 4, 4) the shared root link in our model's world frame.
        T_theirworld_root: (4, 4) the same link in its model's world frame.
    """
    t = np.asarray(translation, dtype=np.float64).reshape(-1, 3)
    q = np.asarray(quaternion_wxyz, dtype=np.float64).reshape(-1, 4)
    if len(t) != len(q) or len(T_ourworld_root) != len(t):
        raise ShapeError(f"convert_poses: {len(t)} translations, {len(q)} quaternions, "
                         f"{len(T_ourworld_root)} root poses")
    T = _pose_matrix(t, q) @ T_ourworld_root @ np.linalg.inv(T_theirworld_root)  # (N, 4, 4)
    return np.concatenate([T[:, :3, 3], mat_to_quat(T[:, :3, :3])], axis=1)


# ------------------------------------------------------------------------------ grasps


@dataclass(frozen=True)
class ConvertedGrasps:
    """A grasp set in its convention.

    Attributes:
        grasp_ids: (N,) our grasp ids.
        pregrasp_qpos, grasp_qpos, squeeze_qpos: (N, 7 + J) its hand qpos per stage.
        their_joint_names: (J,) the joint columns after the 7 pose values.
        out_of_range: (N,) number of its joints outside its joint limits at the grasp
            (by more than 1e-4), before any clipping (none is done).
    """

    grasp_ids: np.ndarray
    pregrasp_qpos: np.ndarray
    grasp_qpos: np.ndarray
    squeeze_qpos: np.ndarray
    their_joint_names: tuple[str, ...]
    out_of_range: np.ndarray


def convert_grasp_set(gs: GraspSet, our_xml: str | os.PathLike, their_xml: str | os.PathLike,
                      mapping: HandMapping | None = None) -> ConvertedGrasps:
    """Our grasps -> its pregrasp / grasp / squeeze qpos (the CLI-free core of the export).

    Args:
        gs: a grasp set with the stage datasets (``pregrasp_mujoco_qpos``,
            ``squeeze_mujoco_qpos``; graspsmith >= 0.2 writes them).
        our_xml: the run's ``hand_model.xml`` (the frame ``gs``'s poses refer to).
        their_xml: its hand MJCF (in its checkout).
        mapping: default :func:`mapping_for` of ``gs.hand_name``.
    Raises:
        StoreError: the set lacks the stage datasets.
    """
    mapping = mapping or mapping_for(gs.hand_name)
    if gs.pregrasp_mujoco_qpos is None or gs.squeeze_mujoco_qpos is None:
        raise StoreError(f"grasp set of {gs.hand_name!r} has no pregrasp/squeeze stages "
                         "(written by an early development build); regenerate it")
    qm = build_qpos_map(mapping, gs.mujoco_joint_names, their_xml)
    T_root = root_poses(our_xml, mapping.root_body, np.asarray(gs.mujoco_qpos, dtype=np.float64))
    pose = convert_poses(gs.translation, gs.quaternion_wxyz, T_root, qm.T_theirworld_root)  # (N, 7)

    def stage(qpos: np.ndarray) -> np.ndarray:
        return np.concatenate([pose, np.asarray(qpos, dtype=np.float64)[:, qm.source]], axis=1)

    grasp = stage(gs.mujoco_qpos)
    joints = grasp[:, 7:]
    oor = ((joints < qm.their_range[:, 0] - 1e-4) | (joints > qm.their_range[:, 1] + 1e-4)).sum(axis=1)
    return ConvertedGrasps(np.asarray(gs.grasp_ids), stage(gs.pregrasp_mujoco_qpos), grasp,
                           stage(gs.squeeze_mujoco_qpos), qm.their_joint_names, oor.astype(np.int64))


@dataclass(frozen=True)
class FkResidual:
    """Agreement of the two hand models at a converted grasp.

    Attributes:
        bodies: names of the bodies both models have (the fingertips among them).
        max_mm: (N,) largest distance [mm] between the two models' positions of a shared body.
        per_body_mm: (N, B) the distances, columns ``bodies``.
    """

    bodies: tuple[str, ...]
    max_mm: np.ndarray
    per_body_mm: np.ndarray


def fk_residual(gs: GraspSet, converted: ConvertedGrasps, our_xml: str | os.PathLike,
                their_xml: str | os.PathLike, stage: str = "grasp") -> FkResidual:
    """Place our model at our grasp and its model at the converted one; compare body positions.

    Every body name both models share is compared in the object frame.
    """
    ours, theirs = _Model.load(our_xml), _Model.load(their_xml)
    our_q = {"grasp": gs.mujoco_qpos, "pregrasp": gs.pregrasp_mujoco_qpos,
             "squeeze": gs.squeeze_mujoco_qpos}.get(stage)
    if our_q is None:
        raise StoreError(f"fk_residual: stage {stage!r} unknown or not stored in the grasp set")
    their_q = getattr(converted, f"{stage}_qpos")
    T_obj_our = _pose_matrix(np.asarray(gs.translation, np.float64), np.asarray(gs.quaternion_wxyz, np.float64))
    T_obj_their = _pose_matrix(their_q[:, :3], their_q[:, 3:7])
    rows, names = [], None
    for i in range(len(their_q)):
        a = ours.body_poses(np.asarray(our_q[i], np.float64))
        b = theirs.body_poses(their_q[i, 7:])
        if names is None:
            names = tuple(n for n in b if n in a)
            if not names:
                raise HandModelError("the two hand models share no body name")
        rows.append([np.linalg.norm((T_obj_our[i] @ a[n])[:3, 3] - (T_obj_their[i] @ b[n])[:3, 3]) for n in names])
    per = np.asarray(rows, dtype=np.float64).reshape(len(their_q), -1) * 1e3
    return FkResidual(names or (), per.max(axis=1) if per.size else np.zeros(0), per)


# ------------------------------------------------------------------------------ objects


def export_object(mesh, out_dir: str | os.PathLike, pieces: Sequence[tuple[np.ndarray, np.ndarray]]) -> Path:
    """Write an object in its processed-object layout (already scaled; ``obj_scale`` = 1).

    Args:
        mesh: the scaled object mesh (``trimesh.Trimesh``, object frame [m]).
        out_dir: the object folder to write (created).
        pieces: convex pieces ((V, 3) vertices, (F, 3) faces) in the object frame [m].
    Returns:
        ``out_dir``. It holds ``mesh/simplified.obj`` (the mesh), ``urdf/meshes/
        convex_piece_NNN.obj`` (the convex hull of each piece) and ``info/simplified.json``
        (``scale`` 1, ``density`` 1, ``mass`` = summed piece volume [m^3]). Files already in
        ``urdf/meshes`` are removed first.
    """
    import trimesh

    if not pieces:
        raise ConfigError("export_object needs at least one convex piece")
    out = Path(out_dir)
    (out / "urdf" / "meshes").mkdir(parents=True, exist_ok=True)
    (out / "mesh").mkdir(parents=True, exist_ok=True)
    (out / "info").mkdir(parents=True, exist_ok=True)
    # The judge loads every file of urdf/meshes: pieces of an earlier export (or temporaries
    # of a killed one) would become part of the object.
    for old in (out / "urdf" / "meshes").iterdir():
        if old.is_file():
            old.unlink()
    volume = 0.0
    for k, (v, f) in enumerate(pieces):
        hull = trimesh.Trimesh(np.asarray(v, np.float64), np.asarray(f, np.int64), process=False).convex_hull
        volume += float(hull.volume)
        with atomic_path(out / "urdf" / "meshes" / f"convex_piece_{k:03d}.obj") as tmp:
            hull.export(str(tmp), file_type="obj")
    with atomic_path(out / "mesh" / "simplified.obj") as tmp:
        mesh.export(str(tmp), file_type="obj")
    ext = np.asarray(mesh.bounds[1] - mesh.bounds[0], dtype=np.float64)
    atomic_write_json(out / "info" / "simplified.json", {
        "scale": 1.0, "density": 1.0, "mass": volume,
        "gravity_center": np.asarray(mesh.center_mass if mesh.is_volume else mesh.centroid).tolist(),
        "obb": ext.tolist(), "note": "written by graspsmith.data.export.dexgraspbench; metres, already scaled"})
    return out


def write_grasp_files(converted: ConvertedGrasps, obj_dir: str | os.PathLike, grasp_dir: str | os.PathLike,
                      obj_name: str) -> list[Path]:
    """One ``.npy`` per grasp under ``grasp_dir/obj_name/<grasp_id>.npy`` (its input files).

    The object sits at the world origin (``obj_pose`` identity, ``obj_scale`` 1), so our
    object frame is its world frame. Each write is atomic; an existing file is replaced.
    """
    if os.sep in obj_name or not obj_name:
        raise ConfigError(f"object folder name must be one path component, got {obj_name!r}")
    folder = Path(grasp_dir) / obj_name
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, gid in enumerate(converted.grasp_ids):
        doc = {"obj_path": str(Path(obj_dir).resolve()), "obj_scale": 1.0, "obj_pose": IDENTITY_POSE.copy(),
               "pregrasp_qpos": converted.pregrasp_qpos[i], "grasp_qpos": converted.grasp_qpos[i],
               "squeeze_qpos": converted.squeeze_qpos[i], "graspsmith_grasp_id": int(gid)}
        path = folder / f"{int(gid)}.npy"
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.save(fh, np.asarray(doc, dtype=object), allow_pickle=True)
        paths.append(path)
    return paths


def object_dir_name(object_id: str, scale: float) -> str:
    """A folder name for an object id and scale, e.g. ``ycb_006_mustard_bottle_s1``."""
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in object_id)
    return f"{safe}_s{scale:g}"


def export_summary(converted: ConvertedGrasps, residual: FkResidual | None) -> dict:
    """A JSON-ready summary of one export (joint map, limit violations, FK residual)."""
    out: dict = {"n_grasps": len(converted.grasp_ids), "their_joint_names": list(converted.their_joint_names),
                 "grasps_with_joints_out_of_their_range": int((converted.out_of_range > 0).sum())}
    if residual is not None:
        out["fk_residual_mm"] = {"max": float(residual.max_mm.max()) if residual.max_mm.size else 0.0,
                                 "median_of_max": float(np.median(residual.max_mm)) if residual.max_mm.size else 0.0,
                                 "bodies": list(residual.bodies)}
    return json.loads(json.dumps(out))


#: scaled object mesh (``trimesh.Trimesh``) -> (convex pieces ((V, 3), (F, 3)), JSON-able summary)
Decompose = Callable[[Any], tuple[Sequence[tuple[np.ndarray, np.ndarray]], dict]]


@dataclass(frozen=True)
class RunExport:
    """What :func:`export_run` wrote.

    Attributes:
        hand: its hand config name (``hand=<hand>`` on its command line).
        obj_dir: the processed object folder.
        grasp_files: one ``.npy`` per grasp.
        converted: the converted qpos.
        residual: the FK check at the grasp.
        summary: :func:`export_summary` plus the object's convex decomposition.
    """

    hand: str
    obj_dir: Path
    grasp_files: tuple[Path, ...]
    converted: ConvertedGrasps
    residual: FkResidual
    summary: dict


def export_run(run_dir: str | os.PathLike, checkout: str | os.PathLike, grasp_dir: str | os.PathLike,
               object_root: str | os.PathLike, decompose: Decompose) -> RunExport:
    """Export one ``rigid generate`` run directory for DexGraspBench.

    Reads ``run_dir/grasps.h5`` (checked) and ``run_dir/hand_model.xml``, converts the
    grasps for its hand model at ``checkout/<their_xml>``, checks the conversion by forward
    kinematics, and writes the object under ``object_root`` and the grasp files under
    ``grasp_dir``.

    Args:
        decompose: scaled object mesh -> (convex pieces, a JSON-able summary). Pass our
            evaluator's decomposition (``graspsmith.rigid.evaluate.object_collision.
            convex_decomposition``, as ``benchmarks/dexgraspbench_judge.py`` does) so that
            both judges collide with the same object; it is a parameter because the data
            layer does not import the pipelines.

    Raises:
        StoreError: the run is not finished or damaged, or lacks the stage datasets.
        ConfigError: its checkout ships no model of the run's hand.
    """
    from graspsmith.data.grasp_io import read_grasp_set
    from graspsmith.objects import load_object

    run = Path(run_dir)
    h5, our_xml = run / "grasps.h5", run / "hand_model.xml"
    for p in (h5, our_xml):
        if not p.is_file():
            raise StoreError(f"{str(run)!r} is not a finished run directory: {p.name} is missing")
    gs = read_grasp_set(h5)
    mapping = mapping_for(gs.hand_name)
    their_xml = Path(checkout) / mapping.their_xml
    if not their_xml.is_file():
        raise ConfigError(f"{str(their_xml)!r} not found: is {str(checkout)!r} a DexGraspBench checkout "
                          "with its third_party/mujoco_menagerie?")
    converted = convert_grasp_set(gs, our_xml, their_xml, mapping)
    residual = fk_residual(gs, converted, our_xml, their_xml)
    spec = gs.object_id if gs.object_id.startswith(("ycb:", "primitive:")) or gs.object_source is None \
        else gs.object_source
    obj = load_object(spec, scale=gs.object_scale)
    pieces, dec_summary = decompose(obj.mesh)
    obj_dir = export_object(obj.mesh, Path(object_root) / object_dir_name(gs.object_id, gs.object_scale), pieces)
    files = write_grasp_files(converted, obj_dir, grasp_dir, object_dir_name(gs.object_id, gs.object_scale))
    summary = export_summary(converted, residual)
    summary.update({"hand": gs.hand_name, "their_hand": mapping.theirs, "object": gs.object_id,
                    "object_scale": gs.object_scale, "decomposition": dec_summary})
    return RunExport(mapping.theirs, obj_dir, tuple(files), converted, residual, summary)


__all__ = ["HAND_MAPPINGS", "IDENTITY_POSE", "ConvertedGrasps", "FkResidual", "HandMapping", "Decompose", "QposMap", "RunExport",
           "build_qpos_map", "convert_grasp_set", "convert_poses", "export_object", "export_run", "export_summary",
           "fk_residual", "mapping_for", "mat_to_quat", "object_dir_name", "quat_to_mat", "root_poses",
           "write_grasp_files"]
