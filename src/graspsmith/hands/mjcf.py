"""Locate a hand's MJCF/URDF offline and reduce it to the hand alone (MuJoCo ``MjSpec``).

The reduced model keeps the root body's subtree only: the root's own joints (a free joint
or a wrist joint) are removed, since the root gets a free pose anyway; the bodies
above the root lose their joints and geoms (an arm or forearm), every other top-level body
is deleted, and actuators/tendons/equalities/sensors/keyframes that referred to removed
joints go too. The root body then sits at the world origin with identity orientation, so
a full ``qpos`` of the reduced model is exactly the hand's joint vector.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import logging
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from graspsmith.errors import AssetNotFoundError, HandModelError
from graspsmith.hands.spec import HandSpec

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ModelSource:
    """Where a hand model file came from.

    Attributes:
        package: distribution name (``None`` for a user file).
        version: installed version (``None`` for a user file).
        file: absolute path of the MJCF/URDF.
    """

    package: str | None
    version: str | None
    file: Path

    def as_dict(self) -> dict:
        return {"package": self.package, "version": self.version, "file": str(self.file)}


def resolve_model_file(spec: HandSpec) -> ModelSource:
    """Find the model file of ``spec`` in an installed package or next to its YAML.

    Raises:
        AssetNotFoundError: the package is not installed or the file is missing.
    """
    if spec.model_package is None:
        p = Path(spec.model_relpath).expanduser()
        if not p.is_absolute():
            p = ((spec.base_dir or spec.yaml_path.parent) / p).resolve()
        if not p.is_file():
            raise AssetNotFoundError(f"{spec.yaml_path}: model file not found: {p}")
        return ModelSource(None, None, p)
    module = spec.model_package.replace("-", "_")
    found = importlib.util.find_spec(module)
    if found is None or not found.submodule_search_locations:
        raise AssetNotFoundError(
            f"hand {spec.name!r} needs the package {spec.model_package!r} "
            f"(pip install --no-deps {spec.model_package})"
        )
    root = Path(list(found.submodule_search_locations)[0])
    p = root / spec.model_relpath
    if not p.is_file():
        raise AssetNotFoundError(f"hand {spec.name!r}: {p} not found in package {spec.model_package}")
    try:
        version = importlib.metadata.version(spec.model_package)
    except importlib.metadata.PackageNotFoundError:
        version = None
    return ModelSource(spec.model_package, version, p)


def _ancestors(body: mujoco.MjsBody, world: mujoco.MjsBody) -> list[mujoco.MjsBody]:
    out = []
    b = body.parent
    while b is not None and b.name != world.name:
        out.append(b)
        b = b.parent
    return out  # nearest first


def build_hand_mjspec(spec: HandSpec, source: ModelSource) -> mujoco.MjSpec:
    """Load the model file and reduce it to the hand (see module docstring).

    Args:
        spec: the hand metadata.
        source: the resolved model file.
    Returns:
        An uncompiled ``MjSpec`` whose compiled model has the root body at the world origin.
    Raises:
        HandModelError: the file does not compile or the root body is missing.
    """
    try:
        ms = mujoco.MjSpec.from_file(str(source.file))
    except Exception as exc:  # mujoco raises ValueError with the parser message
        raise HandModelError(f"{source.file}: MuJoCo cannot load it: {exc}") from exc
    # keep fixed links as bodies (URDF roots are otherwise fused into the world) and repair
    # inertias that violate the triangle inequality (as some URDF exports do)
    ms.compiler.fusestatic = False
    ms.compiler.balanceinertia = True
    if spec.angle == "radian":
        ms.compiler.degree = False
    elif spec.angle == "degree":
        ms.compiler.degree = True
    names = [b.name for b in ms.bodies]
    root = ms.body(spec.root_body)
    if root is None:
        raise HandModelError(
            f"{spec.yaml_path}: field 'root_body': no body {spec.root_body!r} in {source.file}; "
            f"bodies: {names}"
        )
    world = ms.worldbody
    removed: set[str] = set()
    ancestors = _ancestors(root, world)
    keep_top = ancestors[-1] if ancestors else root
    # drop other top-level bodies (objects, other arms)
    for b in list(world.bodies):
        if b.name != keep_top.name:
            removed.update(j.name for j in _subtree_joints(b))
            ms.delete(b)
    # strip ancestors (arm/forearm): no joints, no geoms, no sibling branches
    chain = {a.name for a in ancestors} | {root.name}
    for a in ancestors:
        for j in list(a.joints):
            removed.add(j.name)
            ms.delete(j)
        for g in list(a.geoms):
            ms.delete(g)
        for child in list(a.bodies):
            if child.name not in chain:
                removed.update(j.name for j in _subtree_joints(child))
                ms.delete(child)
    # the root body gets a free pose: its own joints (a free joint, a wrist) are redundant
    for j in list(root.joints):
        removed.add(j.name)
        ms.delete(j)
    for j in list(ms.joints):
        if j.type == mujoco.mjtJoint.mjJNT_FREE:
            raise HandModelError(f"{source.file}: free joint {j.name!r} below the root body {root.name!r}")
    _delete_dangling(ms, removed)
    _keep_live_excludes(ms)
    _apply_spec_edits(ms, spec, source)
    for k in list(ms.keys):
        ms.delete(k)
    ms.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # place the root at the world origin
    try:
        m = ms.compile()
    except Exception as exc:
        raise HandModelError(f"{source.file}: reduced hand model does not compile: {exc}") from exc
    _exclude_base_children(ms, m)
    if ancestors or np.any(np.asarray(root.pos) != 0) or np.any(np.asarray(root.quat) != [1, 0, 0, 0]):
        d = mujoco.MjData(m)
        mujoco.mj_kinematics(m, d)
        rid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, root.name)
        tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, keep_top.name)
        R_wr, p_wr = d.xmat[rid].reshape(3, 3), d.xpos[rid]
        R_wt, p_wt = d.xmat[tid].reshape(3, 3), d.xpos[tid]
        # new top pose so that the root lands at identity: T'_wt = T_wr^-1 T_wt
        R_new = R_wr.T @ R_wt
        p_new = R_wr.T @ (p_wt - p_wr)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, R_new.reshape(-1))
        keep_top.pos = p_new
        keep_top.quat = quat
        if hasattr(keep_top, "alt"):
            keep_top.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    return ms


COUPLING_PREFIX = "graspsmith_coupling_"


def _apply_spec_edits(ms: mujoco.MjSpec, spec: HandSpec, source: ModelSource) -> None:
    """Drop listed equalities, override joint limits, add the YAML couplings as equalities."""
    eq_names = [e.name for e in ms.equalities]
    for name in spec.drop_equalities:
        e = ms.equality(name)
        if e is None:
            raise HandModelError(
                f"{spec.yaml_path}: field 'drop_equalities': no equality {name!r} in {source.file}; "
                f"equalities: {eq_names}"
            )
        ms.delete(e)
    joint_names = [j.name for j in ms.joints]
    for jn, (lo, hi) in spec.joint_limits:
        j = ms.joint(jn)
        if j is None:
            raise HandModelError(f"{spec.yaml_path}: field 'joint_limits': no joint {jn!r}; joints: {joint_names}")
        j.range = [lo, hi]
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    for c in spec.couplings:
        jd, jv = ms.joint(c.joint), ms.joint(c.driver)
        if jd is None or jv is None:
            bad = c.joint if jd is None else c.driver
            raise HandModelError(f"{spec.yaml_path}: field 'couplings': no joint {bad!r}; joints: {joint_names}")
        # YAML: q_dep = P(q_drv) (absolute); MuJoCo: q_dep - ref_dep = Q(q_drv - ref_drv)
        P = np.polynomial.Polynomial(c.polycoef)
        Q = P(np.polynomial.Polynomial([float(jv.ref), 1.0])) - float(jd.ref)
        coef = np.zeros(5)
        coef[: len(Q.coef)] = Q.coef[:5]
        e = ms.add_equality()
        e.type = mujoco.mjtEq.mjEQ_JOINT
        e.name = COUPLING_PREFIX + c.joint
        e.name1, e.name2 = c.joint, c.driver
        data = np.zeros(len(e.data))
        data[:5] = coef
        e.data = data


def _subtree_joints(body: mujoco.MjsBody) -> list:
    out = list(body.joints)
    for c in body.bodies:
        out.extend(_subtree_joints(c))
    return out


def _delete_dangling(ms: mujoco.MjSpec, removed: set[str]) -> None:
    """Delete elements that refer to removed joints (actuators, tendons, equalities, sensors)."""
    if not removed:
        return
    dead_tendons = set()
    for t in list(ms.tendons):
        names = {w.target for w in t.path}
        if names & removed:
            dead_tendons.add(t.name)
            ms.delete(t)
    for a in list(ms.actuators):
        if a.target in removed or a.target in dead_tendons:
            ms.delete(a)
    for e in list(ms.equalities):
        if e.name1 in removed or e.name2 in removed or e.name1 in dead_tendons:
            ms.delete(e)
    for s in list(ms.sensors):
        ms.delete(s)
    log.debug("removed joints %s and tendons %s", sorted(removed), sorted(dead_tendons))


def _keep_live_excludes(ms: mujoco.MjSpec) -> None:
    """Keep every ``<contact><exclude>`` pair of the original model whose two bodies are
    still in the reduced hand (the simulator needs them: without the palm/finger-base pairs
    the palm collides with the finger bases and the 2F-85 linkage locks itself); drop the
    pairs that name a removed body (an arm link)."""
    live = {b.name for b in ms.bodies}
    for x in list(ms.excludes):
        if x.bodyname1 not in live or x.bodyname2 not in live:
            ms.delete(x)


#: Name prefix of the ``<exclude>`` pairs added by :func:`_exclude_base_children`.
BASE_EXCLUDE_PREFIX = "graspsmith_base_"


def _exclude_base_children(ms: mujoco.MjSpec, m: mujoco.MjModel) -> None:
    """Exclude contacts between the hand base and the links hinged directly to it.

    In the original model the hand hangs from a movable arm or free joint, so MuJoCo's
    parent filter skips contacts between each link and its parent. In the reduced model the
    base (the root body and the stripped bodies above it) has no joint: it is welded to the
    world, and MuJoCo never filters against world-welded bodies, so e.g. Shadow's knuckles
    would touch the palm and the Robotiq knuckles their base. An explicit exclude per
    (base body, child link) pair keeps what the simulator saw in the original, whether the
    reduced model is used with a fixed base or on a free joint.
    """
    static = {b for b in range(1, m.nbody) if int(m.body_weldid[b]) == 0}
    existing = {frozenset((x.bodyname1, x.bodyname2)) for x in ms.excludes}
    for b in range(1, m.nbody):
        if b in static or int(m.body_parentid[b]) not in static:
            continue
        child = m.body(b).name
        for s in sorted(static):
            if int(m.body_geomnum[s]) == 0:
                continue
            pair = frozenset((m.body(s).name, child))
            if pair in existing:
                continue
            x = ms.add_exclude()
            x.name = f"{BASE_EXCLUDE_PREFIX}{m.body(s).name}_{child}"
            x.bodyname1, x.bodyname2 = m.body(s).name, child
            existing.add(pair)


def place_root(ms: mujoco.MjSpec, root_body: str, rotation: np.ndarray, translation: np.ndarray) -> None:
    """Move a reduced hand spec so its root body is at ``(rotation, translation)`` in world.

    Args:
        ms: spec from :func:`build_hand_mjspec` (root currently at identity).
        root_body: the root body's name.
        rotation: (3, 3) root orientation in the world/object frame.
        translation: (3,) root position [m].
    """
    top = ms.body(root_body)
    while top.parent is not None and top.parent.name != ms.worldbody.name:
        top = top.parent
    R_t = np.zeros(9)
    mujoco.mju_quat2Mat(R_t, np.asarray(top.quat, dtype=float))
    R_t = R_t.reshape(3, 3)
    R = np.asarray(rotation, dtype=float)
    p = np.asarray(translation, dtype=float)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (R @ R_t).reshape(-1))
    top.pos = R @ np.asarray(top.pos, dtype=float) + p
    top.quat = quat


__all__ = ["ModelSource", "build_hand_mjspec", "place_root", "resolve_model_file"]
