"""Grasp-set metrics (docs/metrics.md) on hand-made cases with known answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from graspsmith.errors import ConfigError, GraspsmithError, NonFiniteError, ShapeError
from graspsmith.rigid.evaluate.metrics import (
    EntropyCfg,
    MetricInputError,
    UniqueCfg,
    grasp_entropy,
    histogram_entropy,
    penetration_mm,
    rotation_vector,
    success_rate,
    unique_grasp_rate,
    unique_representatives,
)
from graspsmith.rigid.evaluate.metrics_summary import summarize

CFG = UniqueCfg(translation_tol=0.01, rotation_tol=math.radians(5), joint_tol=0.1)
ID = np.array([1.0, 0.0, 0.0, 0.0])


def quat_z(angle: float) -> np.ndarray:
    """Rotation about z by ``angle`` [rad], wxyz."""
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def grasps(n: int, d: int = 2):
    return np.zeros((n, 3)), np.tile(ID, (n, 1)), np.zeros((n, d)), np.ones(n, dtype=bool)


def n_unique(t, q, j, m, cfg=CFG) -> int:
    return int(unique_representatives(t, q, j, m, cfg).sum())


# ---------------------------------------------------------------- uniqueness, hand-made cases


def test_two_identical_successful_grasps_count_once():
    t, q, j, m = grasps(2)
    reps = unique_representatives(t, q, j, m, CFG)
    assert reps.tolist() == [True, False]


@pytest.mark.parametrize("what", ["translation", "rotation", "joint"])
def test_just_inside_counts_once_just_outside_counts_twice(what):
    for factor, expected in ((0.99, 1), (1.01, 2)):
        t, q, j, m = grasps(2)
        if what == "translation":
            t[1] = [0.0, CFG.translation_tol * factor, 0.0]
        elif what == "rotation":
            q[1] = quat_z(CFG.rotation_tol * factor)
        else:
            j[1, 1] = -CFG.joint_tol * factor
        assert n_unique(t, q, j, m) == expected, (what, factor)


def test_all_three_tolerances_must_hold():
    # close in pose, far in joints: two grasps; close in joints, far in pose: two grasps
    t, q, j, m = grasps(3)
    j[1, 0] = 0.5
    t[2, 2] = 0.05
    assert n_unique(t, q, j, m) == 3


def test_q_and_minus_q_are_the_same_grasp():
    t, q, j, m = grasps(2)
    q[0] = quat_z(2.0)
    q[1] = -quat_z(2.0)
    assert n_unique(t, q, j, m) == 1
    # across the w = 0 boundary: angles pi - e and pi + e (whose stored q has w < 0)
    q[0], q[1] = quat_z(math.pi - 0.01), quat_z(math.pi + 0.01)
    assert n_unique(t, q, j, m) == 1


def test_failed_grasp_never_counts():
    t, q, j, _ = grasps(3)
    j[1, 0] = 1.0  # a distinct but failed grasp
    m = np.array([True, False, True])
    reps = unique_representatives(t, q, j, m, CFG)
    assert reps.tolist() == [True, False, False]
    assert not unique_representatives(t, q, j, np.zeros(3, dtype=bool), CFG).any()


def test_leader_clustering_does_not_chain():
    # five grasps 0.6 tol apart on a line: connected components would give 1, leaders give
    # the greedy cover from the canonical (lexicographic) order: x = 0, 1.2, 2.4 (x tol)
    t, q, j, m = grasps(5)
    t[:, 0] = np.arange(5) * 0.6 * CFG.translation_tol
    reps = unique_representatives(t, q, j, m, CFG)
    assert reps.tolist() == [True, False, True, False, True]


def test_priority_picks_the_representative():
    t, q, j, m = grasps(2)
    t[1, 0] = 0.5 * CFG.translation_tol
    assert unique_representatives(t, q, j, m, CFG).tolist() == [True, False]
    assert unique_representatives(t, q, j, m, CFG, priority=[1.0, 0.0]).tolist() == [False, True]


def test_zero_joints_and_empty_set():
    t, q, j, m = grasps(2, d=0)
    assert n_unique(t, q, j, m) == 1
    assert unique_representatives(np.zeros((0, 3)), np.zeros((0, 4)), np.zeros((0, 4)),
                                  np.zeros(0, dtype=bool)).shape == (0,)


def random_grasps(rng: np.random.Generator, n: int, d: int, spread: float):
    """Grasps around a few centres, so that duplicates occur."""
    centres = rng.integers(0, 3, n)
    t = centres[:, None] * 0.02 + rng.normal(0, spread * CFG.translation_tol, (n, 3))
    axis = rng.normal(size=(3, 3))[centres] + rng.normal(0, 0.1 * spread, (n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    ang = centres * 0.3 + rng.normal(0, spread * CFG.rotation_tol, n)
    q = np.concatenate([np.cos(ang / 2)[:, None], np.sin(ang / 2)[:, None] * axis], axis=1)
    j = centres[:, None] * 0.3 + rng.normal(0, spread * CFG.joint_tol, (n, d))
    m = rng.random(n) < 0.8
    return t, q, j, m


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 40), d=st.integers(0, 4),
       spread=st.sampled_from([0.2, 0.5, 1.5]))
def test_property_permutation_and_sign_invariance(seed, n, d, spread):
    rng = np.random.default_rng(seed)
    t, q, j, m = random_grasps(rng, n, d, spread)
    reps = unique_representatives(t, q, j, m, CFG)
    k = int(reps.sum())
    assert reps[~m].sum() == 0
    # leaders are pairwise non-duplicates, and every successful grasp has a leader near it
    lead = np.flatnonzero(reps)
    for i in np.flatnonzero(m):
        near = [(np.linalg.norm(t[i] - t[a]) <= CFG.translation_tol
                 and 2 * math.acos(min(1.0, abs(float(q[i] @ q[a])) / np.linalg.norm(q[i])
                                       / np.linalg.norm(q[a]))) <= CFG.rotation_tol + 1e-9
                 and (d == 0 or np.abs(j[i] - j[a]).max() <= CFG.joint_tol)) for a in lead]
        assert any(near)
        if reps[i]:
            assert sum(near) == 1  # only itself
    perm = rng.permutation(n)
    assert int(unique_representatives(t[perm], q[perm], j[perm], m[perm], CFG).sum()) == k
    flip = np.where(rng.random((n, 1)) < 0.5, -1.0, 1.0)
    assert np.array_equal(unique_representatives(t, q * flip, j, m, CFG), reps)


# ---------------------------------------------------------------- entropy


def test_uniform_histogram_gives_log_bins_and_constant_gives_zero():
    b = 8
    centres = (np.arange(b) + 0.5) / b
    assert histogram_entropy(np.repeat(centres, 5), 0.0, 1.0, b) == pytest.approx(math.log(b))
    assert histogram_entropy(np.repeat(centres, 5), 0.0, 1.0, b, log_base=2) == pytest.approx(3.0)
    assert histogram_entropy(np.full(17, 0.3), 0.0, 1.0, b) == 0.0
    # two equally filled bins: log 2; the upper edge belongs to the last bin
    assert histogram_entropy([0.0, 1.0], 0.0, 1.0, b) == pytest.approx(math.log(2))
    assert math.isnan(histogram_entropy([], 0.0, 1.0, b))


def test_grasp_entropy_joint_position_orientation():
    b = 32
    n = 2 * b
    lim = np.array([[-1.0, 1.0], [0.0, 2.0]])
    j = np.zeros((n, 2))
    j[:, 0] = -1.0 + (np.arange(n) % b + 0.5) * 2.0 / b  # uniform over its range
    j[:, 1] = 0.7  # constant
    t = np.zeros((n, 3))
    t[:, 0] = -0.1 + (np.arange(n) % b + 0.5) * 0.2 / b  # uniform on the default range
    q = np.tile(ID, (n, 1))
    m = np.ones(n, dtype=bool)
    r = grasp_entropy(t, q, j, lim, m, EntropyCfg(n_bins=b))
    assert r.per_joint == pytest.approx((math.log(b), 0.0))
    assert r.joint == pytest.approx(math.log(b) / 2)  # mean over joints
    assert r.position == pytest.approx(math.log(b) / 3)  # x uniform, y and z constant
    assert r.orientation == 0.0
    assert r.n_samples == n and r.n_clipped_position == 0 and r.n_clipped_joint == 0
    # failed grasps are left out; no limits leaves the joint entropy undefined
    m[1:] = False
    r = grasp_entropy(t, q, j, None, m)
    assert math.isnan(r.joint) and r.position == 0.0 and r.n_samples == 1


def test_orientation_entropy_ignores_quaternion_sign():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    t, j = np.zeros((50, 3)), np.zeros((50, 0))
    a = grasp_entropy(t, q, j).orientation
    b = grasp_entropy(t, -q, j).orientation
    assert a == b and a > 0
    r = rotation_vector(np.array([quat_z(0.5), -quat_z(0.5)]))
    np.testing.assert_allclose(r, [[0, 0, 0.5], [0, 0, 0.5]], atol=1e-12)


def test_positions_outside_the_range_are_counted_at_the_edge():
    t = np.array([[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]])
    r = grasp_entropy(t, np.tile(ID, (2, 1)), np.zeros((2, 0)))
    assert r.n_clipped_position == 2
    assert r.position == pytest.approx(math.log(2) / 3)


# ---------------------------------------------------------------- scalars


def test_penetration_success_rate_and_ugr():
    assert penetration_mm([0.0, 0.001, 0.002, 0.005]) == pytest.approx(2.0)
    assert math.isnan(penetration_mm(np.zeros(0)))
    assert success_rate(np.array([True, False, True, True])) == 0.75
    assert unique_grasp_rate(3, 4) == 0.75
    assert math.isnan(unique_grasp_rate(0, 0))
    with pytest.raises(MetricInputError, match="-0.001"):
        penetration_mm([0.0, -0.001])
    with pytest.raises(MetricInputError):
        unique_grasp_rate(5, 4)


# ---------------------------------------------------------------- summarize


def tiny_table() -> list[dict]:
    """Allegro (2 joints here) and a gripper (1 joint); hand-computed metrics below."""
    rows = []

    def add(hand, gtype, obj, success, x, joints, pen_mm):
        rows.append({"hand": hand, "grasp_type": gtype, "object": obj, "success": success,
                     "translation": [x, 0.0, 0.0], "quaternion_wxyz": ID.tolist(),
                     "joints": joints, "max_penetration_m": pen_mm / 1000, "seed": 0})

    # allegro / power / mug: 4 grasps, 3 successful, two of them duplicates -> 2 unique
    add("allegro", "power", "mug", True, 0.0, [0.0, 0.0], 1.0)
    add("allegro", "power", "mug", True, 0.001, [0.05, 0.0], 1.0)  # duplicate of the first
    add("allegro", "power", "mug", True, 0.05, [0.0, 0.0], 2.0)
    add("allegro", "power", "mug", False, 0.09, [1.0, 1.0], 0.0)
    # allegro / pinch / mug: 2 grasps, identical to the power ones but another set -> 1 unique
    add("allegro", "pinch", "mug", True, 0.0, [0.0, 0.0], 0.0)
    add("allegro", "pinch", "mug", False, 0.0, [0.0, 0.0], 4.0)
    # gripper / pinch / box: 2 grasps, both successful and distinct -> 2 unique
    add("gripper", "pinch", "box", True, 0.0, [0.01], 0.0)
    add("gripper", "pinch", "box", True, 0.0, [0.5], 0.0)
    return rows


def test_summarize_tiny_mixed_table():
    limits = {"allegro": np.array([[0.0, 1.0], [0.0, 1.0]]), "gripper": np.array([[0.0, 1.0]])}
    ecfg = EntropyCfg(n_bins=2)
    s = summarize(tiny_table(), joint_limits=limits, unique_cfg=CFG, entropy_cfg=ecfg)
    o = s["overall"]
    assert (o["n_grasps"], o["n_sets"], o["n_success"], o["n_unique_success"]) == (8, 3, 6, 5)
    assert o["success_rate"] == 6 / 8 and o["ugr"] == 5 / 8
    assert o["penetration_mm"] == pytest.approx(8.0 / 8)
    # entropy per set (2 bins on [0, 1]): power/mug joint 0 values 0, .05, 0 -> one bin, H 0;
    # gripper joint 0.01 and 0.5 -> two bins, log 2; pinch/mug a single grasp -> 0
    # position (default +-0.1 m range, 2 bins): power/mug x = 0, .001, .05 -> one bin -> 0
    assert s["per_hand"]["gripper"]["entropy"]["joint"] == pytest.approx(math.log(2))
    assert s["per_hand"]["allegro"]["entropy"]["joint"] == 0.0
    assert o["entropy"]["joint"] == pytest.approx(math.log(2) / 3)  # mean over 3 sets
    assert o["entropy"]["n_sets"] == 3
    pinch = s["per_grasp_type"]["pinch"]
    assert (pinch["n_grasps"], pinch["n_success"], pinch["n_unique_success"]) == (4, 3, 3)
    assert pinch["ugr"] == 3 / 4 and pinch["penetration_mm"] == pytest.approx(1.0)
    assert s["per_grasp_type"]["power"]["ugr"] == 2 / 4
    assert s["per_object"]["mug"]["n_unique_success"] == 3
    assert s["per_object"]["box"]["success_rate"] == 1.0
    assert s["config"]["unique"]["joint_tol"] == 0.1
    json.dumps(s, allow_nan=False)  # plain JSON: no NaN, no numpy scalars


def test_summarize_columns_form_equals_records_form_and_none_for_undefined():
    rows = tiny_table()
    cols = {k: [r[k] for r in rows] for k in rows[0]}
    cols["success"] = np.array(cols["success"])
    assert summarize(cols) == summarize(rows)
    s = summarize(rows, group_keys=("hand", "seed"))  # no joint limits given
    assert s["overall"]["entropy"]["joint"] is None
    assert set(s) == {"config", "overall", "per_hand", "per_seed"}
    failed = [dict(r, success=False) for r in rows]
    e = summarize(failed)["overall"]
    assert e["ugr"] == 0.0 and e["entropy"]["position"] is None and e["entropy"]["n_sets"] == 0
    assert summarize([])["overall"]["success_rate"] is None


# ---------------------------------------------------------------- bad input


def test_bad_shapes_and_values_raise():
    t, q, j, m = grasps(3)
    with pytest.raises(ShapeError, match=r"\(3, 4\)"):
        unique_representatives(t, q[:, :3], j, m)
    with pytest.raises(ShapeError, match=r"\(2,\)"):
        unique_representatives(t, q, j, m[:2])
    with pytest.raises(ShapeError, match="bool"):
        unique_representatives(t, q, j, m.astype(int))
    with pytest.raises(ShapeError, match=r"\(3, D\)"):
        unique_representatives(t, q, j[:2], m)
    bad = t.copy()
    bad[1, 2] = np.nan
    with pytest.raises(NonFiniteError, match=r"\(1, 2\)"):
        unique_representatives(bad, q, j, m)
    with pytest.raises(MetricInputError, match="norm 2"):
        unique_representatives(t, 2 * q, j, m)
    with pytest.raises(ShapeError, match=r"\(2, 2\)"):
        grasp_entropy(t, q, j, np.zeros((3, 2)), m)
    with pytest.raises(MetricInputError, match="lower > upper"):
        grasp_entropy(t, q, j, [[0.0, 1.0], [1.0, 0.0]], m)
    rows = tiny_table()
    rows[1]["joints"] = [0.0, 0.0, 0.0]
    with pytest.raises(ShapeError, match="allegro"):
        summarize(rows)
    with pytest.raises(MetricInputError, match="max_penetration_m"):
        summarize([{k: v for k, v in r.items() if k != "max_penetration_m"} for r in tiny_table()])
    with pytest.raises(MetricInputError, match="colour"):
        summarize(tiny_table(), group_keys=("colour",))
    assert issubclass(MetricInputError, GraspsmithError)


@pytest.mark.parametrize("kw", [{"translation_tol": -1.0}, {"rotation_tol": 4.0},
                                {"joint_tol": float("nan")}])
def test_unique_cfg_validates(kw):
    with pytest.raises(ConfigError):
        UniqueCfg(**kw)


@pytest.mark.parametrize("kw", [{"n_bins": 0}, {"log_base": 1.0}, {"position_range": (0.1, -0.1)}])
def test_entropy_cfg_validates(kw):
    with pytest.raises(ConfigError):
        EntropyCfg(**kw)
