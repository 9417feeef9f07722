"""Replay a stored graspsmith grasp in MuJoCo with nothing but ``mujoco``, ``numpy`` and ``h5py``.

Usage: python examples/replay_grasp.py RUN_DIR [GRASP_INDEX] [--kp 10 --kv 0.1 --torque 1.0]

What it does, in the scene's world frame = the hand-root frame of ``RUN_DIR/hand_model.xml``
(gravity off, as in ``rigid evaluate``'s graspqp protocol):

1. **place**: the stored hand pose (``translation``, ``quaternion_wxyz``) is the hand root
   in the object frame, so the object goes on a free joint at its inverse
   (``p = -R^T t``, ``q = conj(q_hand)``) and the hand's joints take the stored
   ``pregrasp_mujoco_qpos``;
2. **approach** (0.4 s): one position servo per independent joint (``joint_names``) moves
   from ``pregrasp_joint_values`` to ``joint_values`` while the object is held still;
3. **grasp** (0.2 s) holds the targets; **squeeze** (0.3 s) moves them to
   ``squeeze_joint_values`` (the fingers press ~1 cm further into the object);
4. **push**: the object is released and pushed along its own +x with 3 N for 0.5 s; it
   *held* if its centre of mass moved less than 3 cm.

It prints one JSON line: the contacts and deepest contact after placing, the squeezed
contacts, and the push's displacement.

**How MuJoCo forms collision geometry.** MuJoCo collides every mesh geom as the **convex
hull** of its vertices. So an object mesh loaded here as one geom (``object_source``)
collides as its hull: a concave object (a mug, a bowl, the mustard bottle's neck) is
"filled in", and the hand's fingers that sit in a concavity are reported as *inside* it.
That is why a user found this script's "deepest contact" at 6.6 mm on the README demo
(Allegro, mustard bottle) where the report's penetration D was 1.03 mm (the mean per-grasp
maximum, measured on the object's true surface against the hand's collision geoms). ``rigid evaluate`` instead splits
non-convex objects into convex pieces (CoACD, ``graspsmith.rigid.evaluate.object_collision``)
and uses its stated per-hand servos, contact softness and friction, so its outcomes can
differ from this sketch's; ``graspsmith rigid view RUN --grasp K`` replays exactly what
the evaluation scored. The hand's own collision geoms are primitives or convex meshes
(check ``hand_model.xml``), so they collide as written. Box and sphere primitive objects
(``primitive:box:x=..,y=..,z=..``) are made here as MuJoCo primitives, exactly.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import h5py
import mujoco
import numpy as np

APPROACH, GRASP, SQUEEZE, PUSH = 0.4, 0.2, 0.3, 0.5  # stage durations [s]
PUSH_FORCE, HELD_WITHIN = 3.0, 0.03  # [N], [m]
OBJECT_MASS = 0.2  # [kg]


def read_grasp(run_dir: Path, i: int) -> dict:
    with h5py.File(run_dir / "grasps.h5", "r") as f:
        g = {k: f[k][i].astype(np.float64) for k in (
            "translation", "quaternion_wxyz", "joint_values", "mujoco_qpos")}
        for k in ("pregrasp_joint_values", "squeeze_joint_values", "pregrasp_mujoco_qpos"):
            g[k] = f[k][i].astype(np.float64) if k in f else None
        g["joint_names"] = list(f["joint_names"].asstr()[()])
        g["mujoco_joint_names"] = list(f["mujoco_joint_names"].asstr()[()])
        g["object_id"] = str(f.attrs["object_id"])
        src = f.attrs.get("object_source")
        g["object_source"] = None if src is None else str(src)
        g["object_scale"] = float(f.attrs["object_scale"])
        g["n_grasps"] = int(f["translation"].shape[0])
    if g["pregrasp_joint_values"] is None:  # files without stages: start at the grasp
        g["pregrasp_joint_values"] = g["squeeze_joint_values"] = g["joint_values"]
        g["pregrasp_mujoco_qpos"] = g["mujoco_qpos"]
    return g


def add_object(spec: mujoco.MjSpec, g: dict) -> None:
    body = spec.worldbody.add_body()
    body.name = "object"
    body.add_freejoint()
    geom = body.add_geom()
    geom.friction = [1.0, 0.005, 0.0001]
    geom.solref = [0.004, 1.0]
    geom.priority = 1
    m = re.fullmatch(r"primitive:(box|sphere):(.*)", g["object_id"])
    if m:
        dims = dict(kv.split("=") for kv in m.group(2).split(","))
        s = g["object_scale"]
        if m.group(1) == "box":
            geom.type = mujoco.mjtGeom.mjGEOM_BOX
            geom.size = [s * float(dims[k]) / 2 for k in ("x", "y", "z")]
        else:
            geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
            geom.size = [s * float(dims["r"]), 0, 0]
    elif g["object_source"] and Path(g["object_source"]).is_file():
        mesh = spec.add_mesh()
        mesh.name = "object_mesh"
        mesh.file = g["object_source"]
        mesh.scale = [g["object_scale"]] * 3
        geom.type = mujoco.mjtGeom.mjGEOM_MESH  # collides as the mesh's convex hull
        geom.meshname = mesh.name
    else:
        raise SystemExit(f"cannot rebuild object {g['object_id']!r} with mujoco alone")
    geom.mass = OBJECT_MASS


def build(run_dir: Path, g: dict, kp: float, kv: float, torque: float) -> tuple[mujoco.MjModel, mujoco.MjData]:
    spec = mujoco.MjSpec.from_file(str(run_dir / "hand_model.xml"))
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.timestep = 0.002
    for a in list(spec.actuators):
        spec.delete(a)
    for j in spec.joints:
        j.armature = max(float(j.armature), 0.001)
    for name in g["joint_names"]:
        a = spec.add_actuator()
        a.target = name
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=kp, kv=kv)
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-torque, torque]
    add_object(spec, g)
    model = spec.compile()
    return model, mujoco.MjData(model)


def hand_object_contacts(model: mujoco.MjModel, data: mujoco.MjData) -> list[float]:
    """Signed distance [m] of each hand-object contact (negative: overlapping)."""
    obj = model.body("object").id
    return [float(c.dist) for c in data.contact[: data.ncon]
            if (model.geom_bodyid[c.geom1] == obj) != (model.geom_bodyid[c.geom2] == obj)]


def replay(run_dir: Path, i: int, kp: float = 10.0, kv: float = 0.1, torque: float = 1.0) -> dict:
    g = read_grasp(run_dir, i)
    model, data = build(run_dir, g, kp, kv, torque)
    obj = model.body("object").id
    jnt = model.body_jntadr[obj]
    qa, da = model.jnt_qposadr[jnt], model.jnt_dofadr[jnt]
    # 1. place: the object at the inverse of the stored hand pose, the hand at the pregrasp.
    q = g["quaternion_wxyz"] / np.linalg.norm(g["quaternion_wxyz"])
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q)
    R = R.reshape(3, 3)
    for name, v in zip(g["mujoco_joint_names"], g["pregrasp_mujoco_qpos"], strict=True):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = v
    pose = np.concatenate([-R.T @ g["translation"], [q[0], -q[1], -q[2], -q[3]]])
    data.qpos[qa: qa + 7] = pose
    mujoco.mj_forward(model, data)
    placed = hand_object_contacts(model, data)

    def stage(start: np.ndarray, end: np.ndarray, seconds: float) -> None:
        n = max(1, round(seconds / model.opt.timestep))
        for k in range(n):
            data.ctrl[:] = start + (k + 1) / n * (end - start)
            data.qpos[qa: qa + 7] = pose  # the object is held during the stages
            data.qvel[da: da + 6] = 0.0
            mujoco.mj_step(model, data)

    # 2.-3. approach, grasp, squeeze.
    data.ctrl[:] = g["pregrasp_joint_values"]
    stage(g["pregrasp_joint_values"], g["joint_values"], APPROACH)
    stage(g["joint_values"], g["joint_values"], GRASP)
    stage(g["joint_values"], g["squeeze_joint_values"], SQUEEZE)
    data.qpos[qa: qa + 7] = pose
    data.qvel[da: da + 6] = 0.0
    mujoco.mj_forward(model, data)
    squeezed = hand_object_contacts(model, data)
    # 4. one push along the object's +x, released.
    com0 = data.xipos[obj].copy()
    worst = 0.0
    for _ in range(round(PUSH / model.opt.timestep)):
        data.xfrc_applied[obj, :3] = R.T @ np.array([PUSH_FORCE, 0.0, 0.0])  # object +x in the world
        mujoco.mj_step(model, data)
        worst = max(worst, float(np.linalg.norm(data.xipos[obj] - com0)))
    return {
        "grasp": i,
        "of": g["n_grasps"],
        "object": g["object_id"],
        "object_collides_as": "convex hull of its mesh" if g["object_source"] and not
        g["object_id"].startswith("primitive:") else "MuJoCo primitive",
        "placed_contacts": len(placed),
        "deepest_contact_mm": round(-1e3 * min(placed), 3) if placed else None,
        "squeezed_contacts": len(squeezed),
        "push_+x_displacement_mm": round(1e3 * worst, 2),
        "push_+x_held": worst < HELD_WITHIN,
        "note": "MuJoCo collides a mesh geom as its convex hull, so deepest_contact_mm is not the "
                "report's D; `graspsmith rigid view` replays exactly what `rigid evaluate` scored",
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("index", type=int, nargs="?", default=0)
    ap.add_argument("--kp", type=float, default=10.0, help="servo stiffness [N m/rad]")
    ap.add_argument("--kv", type=float, default=0.1, help="servo damping [N m s/rad]")
    ap.add_argument("--torque", type=float, default=1.0, help="servo torque limit [N m]")
    a = ap.parse_args()
    print(json.dumps(replay(a.run, a.index, a.kp, a.kv, a.torque)))
