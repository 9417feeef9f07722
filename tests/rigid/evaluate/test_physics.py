"""The MuJoCo disturbance test on hand-made grasps, every hand's scene, and the exported model."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from graspsmith.hands import list_hands, load_hand
from graspsmith.objects import load_object
from graspsmith.rigid.evaluate.evaluate_cfg import ProtocolCfg, servo_for
from graspsmith.rigid.evaluate.object_collision import convex_decomposition
from graspsmith.rigid.evaluate.scene import build_scene
from graspsmith.rigid.evaluate.trial import GraspInput, run_trial

PAD_Z = 0.152  # [m] height of the 2F-85 pads' centre above its base at driver 0.4 rad
PAD_INNER_X = 0.0239  # [m] inner face of each pad at driver 0.4 rad (|x|)


@pytest.fixture(scope="module")
def gripper(tmp_path_factory):
    hand = load_hand("robotiq_2f85")
    xml = tmp_path_factory.mktemp("hand") / "hand_model.xml"
    hand.write_mujoco_xml(xml)
    return hand, xml


def _box_grasp(hand, half_x: float, q: float, squeeze: float, pre: float) -> GraspInput:
    qpos = hand.to_mujoco_qpos(np.array([[q]]))[0]
    pre_qpos = hand.to_mujoco_qpos(np.array([[pre]]))[0]
    names = hand.all_joint_names
    return GraspInput(0, np.array([0.0, 0.0, -PAD_Z]), np.array([1.0, 0, 0, 0]),
                      dict(zip(names, qpos, strict=True)), np.array([pre]), np.array([q]),
                      np.array([squeeze]), dict(zip(names, pre_qpos, strict=True)))


def _scene(gripper, tmp_path, half_x: float, proto: ProtocolCfg):
    hand, xml = gripper
    obj = load_object(f"primitive:box:x={2 * half_x},y=0.04,z=0.05")
    dec = convex_decomposition(obj.mesh, cache_dir=tmp_path)
    assert dec.method == "hull" and len(dec.pieces) == 1
    return build_scene(xml, tuple(hand.joint_names), dec, proto, servo_for(hand.spec))


@pytest.mark.parametrize("name", ["graspqp", "dexgraspbench"])
def test_parallel_gripper_squeezing_a_box_holds(gripper, tmp_path, name):
    proto = ProtocolCfg.named(name)
    scene = _scene(gripper, tmp_path, PAD_INNER_X - 0.0005, proto)
    r = run_trial(scene, _box_grasp(gripper[0], 0, 0.4, 0.55, 0.25), proto)
    assert r.reason == "ok", r
    assert r.success and r.held.all()
    assert r.n_contacts >= 2 and r.n_contact_links >= 2  # both fingers
    assert np.nanmax(r.displacement) < proto.max_translation
    assert r.initial_penetration < 1e-3


def test_open_gripper_is_never_in_contact(gripper, tmp_path):
    proto = ProtocolCfg.graspqp()
    scene = _scene(gripper, tmp_path, PAD_INNER_X - 0.0005, proto)
    r = run_trial(scene, _box_grasp(gripper[0], 0, 0.0, 0.0, 0.0), proto)
    assert r.reason == "never in contact"
    assert not r.success and not r.success_any_axis and not r.held.any()


def test_finger_ten_mm_inside_is_flagged(gripper, tmp_path):
    hand, _ = gripper
    proto = ProtocolCfg.dexgraspbench(use_pregrasp=False, max_initial_penetration=0.005)
    scene = _scene(gripper, tmp_path, PAD_INNER_X + 0.010, proto)
    r = run_trial(scene, _box_grasp(hand, 0, 0.4, 0.55, 0.4), proto)
    assert r.reason == "initial penetration too deep"
    assert not r.success
    assert r.initial_penetration == pytest.approx(0.010, abs=1.5e-3)
    # the geometric gauge on the collision geometry sees the same depth
    from graspsmith.rigid.penetration_depth import PenetrationGauge

    obj = load_object(f"primitive:box:x={2 * (PAD_INNER_X + 0.010)},y=0.04,z=0.05")
    d = PenetrationGauge(hand, obj)(torch.tensor([[0.0, 0.0, -PAD_Z]]), torch.eye(3)[None],
                                    torch.tensor([[0.4]]))
    assert d[0] == pytest.approx(0.010, abs=1e-3)


def _hand_with_far_object(name: str, tmp_path, hand_q):
    """Every hand's test scene with a small sphere 0.5 m away, the hand at ``hand_q``
    (default: its default pose) and all servos commanded fully closed."""
    hand = load_hand(name)
    xml = tmp_path / "hand_model.xml"
    hand.write_mujoco_xml(xml)
    obj = load_object("primitive:sphere:r=0.02")
    dec = convex_decomposition(obj.mesh, cache_dir=tmp_path)
    scene = build_scene(xml, tuple(hand.joint_names), dec, ProtocolCfg.graspqp(), servo_for(hand.spec))
    m, d = scene.model, scene.data
    mujoco.mj_resetData(m, d)
    q = hand.default_q if hand_q is None else hand_q
    for jn, v in zip(hand.all_joint_names, hand.to_mujoco_qpos(q[None])[0], strict=True):
        d.qpos[scene.hand_qpos[jn]] = v
    d.qpos[scene.object_qpos[:3]] = [0.0, 0.0, 0.5]  # away from the hand
    d.qpos[scene.object_qpos[3]] = 1.0
    d.ctrl[:] = hand.upper.double().numpy()  # close fully
    return hand, scene


@pytest.mark.parametrize("name", list_hands())
def test_every_hand_steps_with_an_object_without_warning(name, tmp_path):
    hand, scene = _hand_with_far_object(name, tmp_path, hand_q=None)
    m, d = scene.model, scene.data
    for _ in range(int(1.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    assert all(d.warning[w].number == 0 for w in range(len(mujoco.mjtWarning.__members__) - 1)), name
    assert np.isfinite(d.qpos).all()


@pytest.mark.parametrize("name", list_hands())
def test_hand_model_has_no_self_contact_at_rest(name, tmp_path):
    hand = load_hand(name)
    xml = tmp_path / "hand_model.xml"
    hand.write_mujoco_xml(xml)
    m = mujoco.MjModel.from_xml_path(str(xml))
    d = mujoco.MjData(m)
    for q in (hand.open_q, hand.default_q):
        d.qpos[:] = hand.to_mujoco_qpos(q[None])[0]
        mujoco.mj_forward(m, d)
        deep = [c.dist for c in d.contact[: d.ncon] if c.dist < -1e-4]
        assert not deep, f"{name}: {len(deep)} self-contacts, deepest {min(deep):.4f} m"


def test_exported_model_keeps_the_original_exclusions(tmp_path):
    hand = load_hand("allegro")
    xml = tmp_path / "hand_model.xml"
    hand.write_mujoco_xml(xml)
    orig = {frozenset((x.bodyname1, x.bodyname2)) for x in mujoco.MjSpec.from_file(str(hand.model_path)).excludes}
    got = {frozenset((x.bodyname1, x.bodyname2)) for x in mujoco.MjSpec.from_file(str(xml)).excludes}
    assert orig and orig <= got


@pytest.mark.parametrize("name", ["robotiq_2f85", "robotiq_2f140"])
def test_grippers_close_fully(name, tmp_path):
    hand, scene = _hand_with_far_object(name, tmp_path, hand_q=load_hand(name).lower)
    m, d = scene.model, scene.data
    lo, hi = hand.lower.double().numpy(), hand.upper.double().numpy()
    for _ in range(int(1.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    q = np.array([d.qpos[scene.hand_qpos[j]] for j in hand.joint_names])
    obj = set(scene.object_geoms.tolist())
    fingers_meet = any(int(c.geom1) not in obj and int(c.geom2) not in obj for c in d.contact[: d.ncon])
    # closed: at the joint limit, or stopped only by its own fingers meeting (2F-140)
    assert np.all(q >= lo + 0.9 * (hi - lo)) or (fingers_meet and np.all(q >= lo + 0.5 * (hi - lo))), (
        f"{name}: reached {q} of {hi}")


def test_replay_example_places_the_hand_like_graspsmith(tmp_path):
    """examples/replay_grasp.py (mujoco + h5py only) puts every hand body where
    graspsmith's kinematics put it, also for Shadow, whose top body has its own offset."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    from graspsmith.geometry.rotations import quat_to_matrix
    from graspsmith.rigid.optimize.mala_cfg import MalaCfg
    from graspsmith.rigid.synthesize import synthesize
    from graspsmith.rigid.synthesize_cfg import SynthesisCfg

    cfg = SynthesisCfg(hand="shadow", object="ycb:006_mustard_bottle", num_grasps=2, batch_size=2,
                       mala=MalaCfg(n_steps=3))
    res = synthesize(cfg, out=tmp_path / "run")
    script = Path(__file__).resolve().parents[3] / "examples" / "replay_grasp.py"
    out = subprocess.run([sys.executable, str(script), str(tmp_path / "run"), "1"], capture_output=True,
                         text=True, check=True)
    doc = json.loads(out.stdout)
    gs = res.grasps
    hand = load_hand("shadow")
    fk = hand.forward_kinematics(torch.tensor(gs.translation[1:2], dtype=torch.float32),
                                 quat_to_matrix(torch.tensor(gs.quaternion_wxyz[1:2], dtype=torch.float32)),
                                 torch.tensor(gs.joint_values[1:2], dtype=torch.float32))
    for i, name in enumerate(hand.link_names):
        np.testing.assert_allclose(doc["bodies"][name], fk.link_pos[0, i].double().numpy(), atol=2e-5)
    assert doc["object_collides_as"] == "convex hull of its mesh" and doc["placed_contacts"] >= 0
