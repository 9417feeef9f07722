"""The refinement's self-contact phase: neighbouring fingers crossed through each other are
pulled apart, measured by the contacts MuJoCo itself finds between the hand's geoms.

The crossed grasps are two the default refinement left (leap on ycb:011_banana, seed 0,
7000 MALA* steps, the geom self-penetration term, before this phase existed): in grasp 0 the
index and middle fingers' medial links overlap by 22.9 mm in MuJoCo, which the descent
undoes; in grasp 8 by 29.1 mm, which only opening a finger undoes (``release_finger``)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from graspsmith.errors import ConfigError
from graspsmith.geometry.rotations import matrix_to_rot6d, quat_to_matrix
from graspsmith.hands import load_hand
from graspsmith.hands.self_collision import self_contact_depths
from graspsmith.objects import load_object
from graspsmith.rigid.energy.total import GraspEnergy
from graspsmith.rigid.energy.total_cfg import GraspEnergyCfg
from graspsmith.rigid.optimize.refine import _descend, refine
from graspsmith.rigid.optimize.refine_cfg import RefineCfg
from graspsmith.rigid.penetration_depth import PenetrationGauge
from graspsmith.rigid.pose import HandPose
from graspsmith.rigid.self_contact_gauge import SelfContactGauge
from graspsmith.tensor_cfg import TensorCfg

F32 = TensorCfg(dtype=torch.float32)
F64 = TensorCfg(dtype=torch.float64)
#: The crossed grasp as the run stored it (object frame, m; wxyz; rad) and its contacts.
TRANSLATION = [-0.05137231945991516, -0.018896756693720818, -0.05711646378040314]
QUATERNION = [0.15005646646022797, 0.8912816047668457, -0.4253711998462677, -0.0464700385928154]
Q = [0.2557191252708435, 0.25932565331459045, 0.4564531147480011, 0.958539605140686, 0.18613170087337494,
     -0.5605216026306152, 0.6130627989768982, 0.7859622240066528, 0.9688524603843689, 0.2760246992111206,
     0.7194452285766602, 0.2714213728904724, 1.4377585649490356, 0.3601546585559845, 0.3545866906642914,
     0.9652100205421448]
CONTACTS = [91, 25, 19, 59, 42, 69, 92, 63, 15, 15, 23, 59]
#: Grasp 8 of the same run.
TRANSLATION_8 = [-0.03306254372000694, -0.030583398416638374, -0.0435461588203907]
QUATERNION_8 = [0.1020120233297348, -0.9148147106170654, -0.3850870728492737, 0.0664498507976532]
Q_8 = [0.06933313608169556, 0.4282756447792053, 0.042509883642196655, 0.26077693700790405, 0.025198986753821373,
       -0.5025075674057007, 0.2943241000175476, 0.6454694867134094, 0.11192002892494202, -0.07043271511793137,
       0.12282586842775345, 0.6259927153587341, 0.7693645358085632, 0.6645253896713257, 0.5798152089118958,
       0.6571672558784485]
CONTACTS_8 = [21, 65, 46, 43, 49, 46, 50, 67, 16, 46, 27, 21]


def _pose(tcfg: TensorCfg, both: bool = False) -> HandPose:
    kw = tcfg.kw
    t, quat, q = [TRANSLATION], [QUATERNION], [Q]
    if both:
        t, quat, q = t + [TRANSLATION_8], quat + [QUATERNION_8], q + [Q_8]
    R = quat_to_matrix(torch.tensor(quat, **kw))
    return HandPose(torch.tensor(t, **kw), matrix_to_rot6d(R), torch.tensor(q, **kw))


@pytest.fixture(scope="module")
def crossed():
    hand = load_hand("leap", tensor_cfg=F32)
    obj = load_object("ycb:011_banana", tensor_cfg=F32)
    return hand, obj, _pose(F32, both=True), torch.tensor([CONTACTS, CONTACTS_8])


def test_the_phase_uncrosses_the_fingers_without_pushing_into_the_object(crossed):
    hand, obj, pose, idx = crossed
    self_gauge = SelfContactGauge(hand)
    gauge = PenetrationGauge(hand, obj, n_object_samples=8000)
    s0 = self_gauge(pose.q)
    d0 = gauge(pose.translation, pose.rotation, pose.q)
    assert (s0 > 0.02).all()  # 22.9 and 29.1 mm in MuJoCo
    frozen = HandPose.frozen_dims(torch.zeros(hand.n_dof, dtype=torch.bool))
    cfg = RefineCfg(n_steps=1, dense_steps=0)
    out = refine(GraspEnergy(hand, obj), pose, idx, frozen, cfg, gauge=gauge, self_gauge=self_gauge)
    s1 = self_gauge(out.q)
    d1 = gauge(out.translation, out.rotation, out.q)
    assert (s1 < 0.004).all(), f"MuJoCo's deepest self-contact {s0 * 1e3} mm -> {s1 * 1e3} mm"
    assert (d1 <= np.maximum(d0, cfg.target_depth) + 1e-9).all()
    assert float(hand.limit_violation(out.q).max()) <= 0.0
    # without the phase the one Adam step leaves the fingers crossed
    off = refine(GraspEnergy(hand, obj), pose, idx, frozen, RefineCfg(n_steps=1, dense_steps=0, self_steps=0),
                 gauge=gauge)
    assert (self_gauge(off.q) > 0.02).all()


def test_a_deep_crossing_needs_the_finger_release(crossed, monkeypatch):
    """Without a finger to open, the descent alone (150 steps) leaves grasp 8 crossed (> 2 cm)."""
    import graspsmith.rigid.optimize.refine as refine_module

    hand, obj, pose, idx = crossed
    monkeypatch.setattr(refine_module, "FINGER_OPENING", ())
    self_gauge = SelfContactGauge(hand)
    frozen = HandPose.frozen_dims(torch.zeros(hand.n_dof, dtype=torch.bool))
    p8 = pose.index(torch.tensor([False, True]))
    out = refine(GraspEnergy(hand, obj), p8, idx[1:], frozen, RefineCfg(n_steps=1, dense_steps=0, self_steps=150),
                 gauge=PenetrationGauge(hand, obj, n_object_samples=8000), self_gauge=self_gauge)
    assert float(self_gauge(out.q)[0]) > 0.02


def test_the_sphere_ablation_keeps_the_reference_refinement(crossed):
    hand, obj, pose, idx = crossed
    frozen = HandPose.frozen_dims(torch.zeros(hand.n_dof, dtype=torch.bool))
    energy = GraspEnergy(hand, obj, GraspEnergyCfg(self_penetration="spheres"))
    a = refine(energy, pose, idx, frozen, RefineCfg(n_steps=1, dense_steps=0))
    b = refine(energy, pose, idx, frozen, RefineCfg(n_steps=1, dense_steps=0, self_steps=0))
    assert torch.equal(a.flat(), b.flat())


def test_gauge_is_mujocos_deepest_self_contact():
    hand = load_hand("leap", tensor_cfg=F64)
    g = SelfContactGauge(hand)
    gen = torch.Generator().manual_seed(5)
    q = hand.lower + torch.rand(24, hand.n_dof, generator=gen, dtype=torch.float64) * (hand.upper - hand.lower)
    q = torch.cat([q, _pose(F64).q])
    d = mujoco.MjData(hand.mj_model)
    want = np.array([max(self_contact_depths(hand.mj_model, d, qp), default=0.0) for qp in hand.to_mujoco_qpos(q)])
    got = g(q)
    np.testing.assert_array_equal(got, want)
    assert got[-1] > 0.02
    # the dense energy sees every contact deeper than 2 mm and is zero where MuJoCo finds none
    t = torch.zeros(q.shape[0], 3, dtype=torch.float64)
    R = torch.eye(3, dtype=torch.float64).expand(q.shape[0], 3, 3)
    e = g.energy(t, R, q).detach().numpy()
    assert (e[got > 2e-3] > 0).all()
    assert (e[got == 0] == 0).all()


def test_dense_energy_gradient_float64():
    hand = load_hand("leap", tensor_cfg=F64)
    g = SelfContactGauge(hand, samples_per_link=60)
    p = _pose(F64)
    R = p.rotation.detach()
    q = p.q.detach().clone().requires_grad_(True)
    t = p.translation.detach()
    assert float(g.energy(t, R, q.detach())[0]) > 0
    assert torch.autograd.gradcheck(lambda x: g.energy(t, R, x), (q,), eps=1e-7, atol=1e-6)


def test_keep_best_ends_at_the_lowest_iterate():
    seen: list[float] = []

    def objective(p: HandPose, idx: torch.Tensor) -> torch.Tensor:
        v = (p.translation ** 2).sum(-1) + (p.q ** 2).sum(-1)
        seen.append(float(v[0].detach()))
        return v

    x0 = torch.tensor([[1.0, -0.5, 0.25, 1, 0, 0, 0, 1, 0, 0.3]], dtype=torch.float64)
    frozen = torch.zeros(10, dtype=torch.bool)
    out = _descend(objective, x0, torch.zeros(1, 1, dtype=torch.long), frozen, 40, 0.8, None, lambda q: q,
                   keep_best=True)
    final = float(objective(HandPose.from_flat(out), None)[0])
    assert final == pytest.approx(min(seen[:-1]))
    assert final < seen[0]


@pytest.mark.parametrize("bad", [dict(self_steps=-1), dict(self_learning_rate=0.0), dict(self_target=-1e-3),
                                 dict(self_weight=float("inf")), dict(self_root_scale=-0.5)])
def test_bad_self_phase_settings_are_refused(bad):
    with pytest.raises(ConfigError, match="self_"):
        RefineCfg(**bad)


def test_progress_counts_every_phase_once_in_order(crossed):
    """The callback sees 1 .. cfg.progress_steps once each: the first phase, the dense phase
    (passed over: no grasp needs it with a target this loose), the self-contact phase."""
    hand, obj, pose, idx = crossed
    frozen = HandPose.frozen_dims(torch.zeros(hand.n_dof, dtype=torch.bool))
    cfg = RefineCfg(n_steps=3, dense_steps=2, target_depth=1.0, self_steps=4)
    assert cfg.progress_phases() == (("refine", 3), ("dense", 4), ("self-contact", 8))
    seen: list[int] = []
    refine(GraspEnergy(hand, obj), pose, idx, frozen, cfg, progress=seen.append,
           self_gauge=SelfContactGauge(hand))
    assert seen == list(range(1, cfg.progress_steps + 1))
    assert RefineCfg.off().progress_steps == 0


def test_the_bar_labels_each_refinement_phase():
    from graspsmith.cli.progress import SynthesisBar

    bar = SynthesisBar(2, 10, RefineCfg(n_steps=3, dense_steps=2, self_steps=4).progress_phases(), disable=True)
    assert bar.total == 2 * (10 + 3 + 4 + 8)
    labels = [bar._label(s) for s in (1, 10, 11, 13, 14, 17, 18, 25)]
    assert labels == ["MALA*", "MALA*", "refine", "refine", "dense", "dense", "self-contact", "self-contact"]
