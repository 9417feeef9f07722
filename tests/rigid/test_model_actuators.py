"""``rigid evaluate --actuators model``: the hand models' own actuators drive the joint targets."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from graspsmith.data.atomic import config_fingerprint
from graspsmith.errors import ConfigError, HandModelError
from graspsmith.hands import list_hands, load_hand
from graspsmith.objects import load_object
from graspsmith.rigid.evaluate.actuators import model_actuators
from graspsmith.rigid.evaluate.evaluate_cfg import EvaluateCfg, ProtocolCfg, servo_for
from graspsmith.rigid.evaluate.object_collision import convex_decomposition
from graspsmith.rigid.evaluate.scene import build_scene
from graspsmith.rigid.evaluate.trial import GraspInput, run_trial

#: Hands whose shipped actuators cannot hold every joint target, and the joint named.
REFUSED = {"ability": "thumb_q1",  # torque motors (ctrl is a force)
           "robotiq_3f": "finger_1_joint_2"}  # the file actuates each finger's joint 1 only

#: ``config_fingerprint(EvaluateCfg().to_dict())`` since the ``dexgraspbench`` protocol's
#: filter counts hand-hand contacts (``self_contacts_in_filter``, 750f9f1): a default report
#: made before (f7e65044..., unchanged from 7b6e3cf to bb452f4) is refused as a different
#: configuration, because its dexgraspbench verdicts would differ.
DEFAULT_FINGERPRINT = "c154df390d75b53fd8120e6859577bd3ce38206981529dc43cc81cbdc5e53afb"
#: The ``graspqp`` protocol alone, unchanged since before ``actuators`` existed (7b6e3cf):
#: its reports still resume.
GRASPQP_FINGERPRINT = "f055cb7aadcc3134a9607f84a35c1a77b1e71e75ba663dc10b51750ed50be854"


@pytest.fixture(scope="module")
def hand_xmls(tmp_path_factory):
    """name -> (hand, its exported hand_model.xml) for every bundled hand."""
    root = tmp_path_factory.mktemp("hands")
    out = {}
    for name in list_hands():
        hand = load_hand(name)
        out[name] = (hand, hand.write_mujoco_xml(root / name / "hand_model.xml", assets_dir="hand_assets"))
    return out


def _targets(hand, frac: float) -> np.ndarray:
    """(D,) joint targets at ``frac`` of each independent joint's range."""
    lo, hi = hand.lower.double().numpy(), hand.upper.double().numpy()
    return lo + frac * (hi - lo)


def _full(hand, q: np.ndarray) -> np.ndarray:
    """(D,) independent joints -> (J,) every joint of the reduced model."""
    return np.asarray(hand.to_mujoco_qpos(q[None]), dtype=np.float64).reshape(-1)


def _at(xml, hand, q: np.ndarray) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The hand model with its joints at the targets ``q`` (couplings applied), forward run."""
    m = mujoco.MjModel.from_xml_path(str(xml))
    d = mujoco.MjData(m)
    d.qpos[:] = _full(hand, q)
    mujoco.mj_forward(m, d)
    return m, d


def test_shadow_tendon_control_is_the_tendon_length_at_the_target(hand_xmls):
    hand, xml = hand_xmls["shadow"]
    cm = model_actuators(xml, tuple(hand.joint_names), "shadow")
    q = _targets(hand, 0.6)
    m, d = _at(xml, hand, q)
    ctrl = cm(q)
    byname = dict(zip(hand.joint_names, q, strict=True))
    for a in range(m.nu):
        if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_TENDON:
            t = int(m.actuator_trnid[a, 0])
            finger = m.tendon(t).name[3:5]  # rh_FFJ0 -> FF
            # J0 = J1 + J2 with J1 tied to J2: twice the J2 target, MuJoCo's own tendon length
            np.testing.assert_allclose(ctrl[a], 2 * byname[f"rh_{finger}J2"], rtol=0, atol=1e-12)
            np.testing.assert_allclose(ctrl[a], d.ten_length[t], rtol=0, atol=1e-12)
        else:
            np.testing.assert_allclose(ctrl[a], d.qpos[m.jnt_qposadr[m.actuator_trnid[a, 0]]], rtol=0, atol=1e-12)
    assert sum(a.transmission == "tendon" for a in cm.actuators) == 4


@pytest.mark.parametrize("name", sorted(set(list_hands()) - set(REFUSED)))
def test_control_makes_the_actuator_force_vanish_at_the_target(hand_xmls, name):
    """At the target configuration, with the mapped controls, MuJoCo's own actuator forces are
    zero (general and position actuators, joint and tendon transmissions, gear, couplings)."""
    hand, xml = hand_xmls[name]
    cm = model_actuators(xml, tuple(hand.joint_names), name)
    for frac in (0.2, 0.7):
        q = _targets(hand, frac)
        m, d = _at(xml, hand, q)
        np.testing.assert_allclose(cm.lengths(q), d.actuator_length, rtol=0, atol=1e-9)
        d.ctrl[:] = cm(q)
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(d.actuator_force, 0.0, rtol=0, atol=1e-9)


def test_control_is_clipped_to_the_control_range(hand_xmls):
    hand, xml = hand_xmls["allegro"]
    cm = model_actuators(xml, tuple(hand.joint_names), "allegro")
    q = _targets(hand, 0.5)
    q[1] = 10.0  # far beyond ffj1's range
    m = mujoco.MjModel.from_xml_path(str(xml))
    assert cm(q)[1] == m.actuator_ctrlrange[1, 1]


@pytest.mark.parametrize("name", list_hands())
def test_every_bundled_hand_builds_a_model_scene_or_is_refused(hand_xmls, name, tmp_path):
    """Every bundled hand either drives its joints to the targets with its own actuators in a
    free-space trial, or is refused in one line naming the hand and the joint."""
    hand, xml = hand_xmls[name]
    obj = load_object("primitive:box:x=0.04,y=0.04,z=0.04")
    dec = convex_decomposition(obj.mesh, cache_dir=tmp_path)
    proto = ProtocolCfg.graspqp(close_time=8.0)  # shipped kv / kp: Allegro 0.33 s, LEAP 0.7 s
    if name in REFUSED:
        with pytest.raises(HandModelError) as e:
            build_scene(xml, tuple(hand.joint_names), dec, proto, servo_for(hand.spec), "model", name)
        msg = str(e.value)
        assert "\n" not in msg and repr(name) in msg and repr(REFUSED[name]) in msg, msg
        return
    scene = build_scene(xml, tuple(hand.joint_names), dec, proto, servo_for(hand.spec), "model", name)
    assert scene.model.nu == mujoco.MjModel.from_xml_path(str(xml)).nu  # the shipped actuators, all kept
    q = hand.default_q.double().numpy()  # from the open pose to the rest pose (no self-contact)
    names = hand.all_joint_names
    full = _full(hand, q)
    g = GraspInput(0, np.array([1.0, 0.0, 0.0]), np.array([1.0, 0, 0, 0]),  # the object 1 m away
                   dict(zip(names, _full(hand, hand.open_q.double().numpy()), strict=True)), q, q, q)
    r = run_trial(scene, g, proto)
    assert r.reason == "never in contact", r
    reached = np.array([scene.data.qpos[scene.hand_qpos[n]] for n in names])
    # soft equality couplings (2F-140: 0.03 rad, under our servos too) hold the joints a little off
    np.testing.assert_allclose(reached, full, rtol=0, atol=2e-3 if scene.model.neq == 0 else 0.05)


def test_hand_without_actuators_is_refused(hand_xmls, tmp_path):
    hand, xml = hand_xmls["allegro"]
    ms = mujoco.MjSpec.from_file(str(xml))
    for a in list(ms.actuators):
        ms.delete(a)
    with pytest.raises(HandModelError, match=r"hand 'allegro': joint 'ffj0': the model has no actuators"):
        from graspsmith.rigid.evaluate.actuators import ControlMap

        ControlMap(ms.compile(), tuple(hand.joint_names), "allegro")


def test_default_config_is_unchanged_and_a_bad_value_is_refused():
    assert config_fingerprint(EvaluateCfg().to_dict()) == DEFAULT_FINGERPRINT
    graspqp_only = EvaluateCfg(protocols=(ProtocolCfg.graspqp(),))
    assert config_fingerprint(graspqp_only.to_dict()) == GRASPQP_FINGERPRINT
    assert EvaluateCfg(actuators="spec").to_dict() == EvaluateCfg().to_dict()
    assert EvaluateCfg(actuators="model").to_dict() == {**EvaluateCfg().to_dict(), "actuators": "model"}
    with pytest.raises(ConfigError, match=r"actuators must be one of \('spec', 'model'\), got 'shipped'"):
        EvaluateCfg(actuators="shipped")


GEARED = """<mujoco><compiler angle="radian"/><worldbody><body name="link"><joint name="j" type="hinge" axis="0 0 1" range="-1 1"
  armature="0.001" damping="0.05"/><geom type="capsule" fromto="0 0 0 0.05 0 0" size="0.01"/></body></worldbody>
  <actuator><position joint="j" kp="4" gear="2" ctrlrange="-2 2"/></actuator></mujoco>"""


def test_a_geared_actuator_gets_gear_times_the_target_and_reaches_it():
    from graspsmith.rigid.evaluate.actuators import ControlMap

    m = mujoco.MjModel.from_xml_string(GEARED)
    cm = ControlMap(m, ("j",), "geared")
    ctrl = cm(np.array([0.3]))
    np.testing.assert_allclose(ctrl, [0.6], rtol=0, atol=1e-12)  # MuJoCo's length is gear x q
    d = mujoco.MjData(m)
    d.ctrl[:] = ctrl
    for _ in range(2000):
        mujoco.mj_step(m, d)
    np.testing.assert_allclose(d.qpos, [0.3], rtol=0, atol=1e-4)
