"""Pictures of the rigid evaluation: offscreen grasp renders, grids, plots, the HTML index.

The render tests build a small scene in the test (Robotiq 2F-85 around a primitive box),
since run directories are not in git. They need an offscreen OpenGL backend (EGL on Mesa by
default, see scripts/install.sh); the HTML test needs Chromium and skips without it.
"""

from __future__ import annotations

import csv
import shutil
import subprocess
import tempfile
from pathlib import Path

import mujoco
import numpy as np
import pytest

from graspsmith.errors import ConfigError, ShapeError
from graspsmith.hands import load_hand
from graspsmith.objects import load_object
from graspsmith.rigid.evaluate import grid as G
from graspsmith.rigid.evaluate import html_index as HI
from graspsmith.rigid.evaluate import plots as P
from graspsmith.rigid.evaluate import render as R
from graspsmith.rigid.evaluate.evaluate_cfg import ProtocolCfg, servo_for
from graspsmith.rigid.evaluate.object_collision import convex_decomposition
from graspsmith.rigid.evaluate.scene import build_scene
from graspsmith.rigid.evaluate.trial import GraspInput, set_grasp_pose

HAND = "robotiq_2f85"
BOX = "primitive:box:x=0.04,y=0.03,z=0.05"
W, H = 160, 120


@pytest.fixture(scope="module")
def box_scene(tmp_path_factory):
    """(scene, grasp, contact points (2, 3), normals (2, 3)): the box between the pads."""
    tmp = tmp_path_factory.mktemp("render_scene")
    hand = load_hand(HAND)
    xml = hand.write_mujoco_xml(tmp / "hand_model.xml")
    obj = load_object(BOX)
    dec = convex_decomposition(obj.mesh, cache_dir=tmp / "convex")
    scene = build_scene(xml, hand.joint_names, dec, ProtocolCfg.named("graspqp"), servo_for(hand.spec))
    m, d = scene.model, scene.data
    hm = hand.mj_model
    full = hand.to_mujoco_qpos(np.array([[0.3]]))[0]  # couplings applied
    qpos = {hm.joint(j).name: float(full[hm.jnt_qposadr[j]]) for j in range(hm.njnt)}
    mujoco.mj_resetData(m, d)
    for name, v in qpos.items():
        d.qpos[scene.hand_qpos[name]] = v
    mujoco.mj_forward(m, d)
    pads = [np.flatnonzero(m.geom_bodyid == mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b))
            for b in ("left_pad", "right_pad")]
    pad_pos = np.stack([d.geom_xpos[p].mean(axis=0) for p in pads])  # (2, 3) hand frame
    centre = pad_pos.mean(axis=0)  # (3,) hand frame: the box centre goes here
    # Hand root in the object frame (identity rotation): translation = -centre.
    g = GraspInput(0, -centre, np.array([1.0, 0.0, 0.0, 0.0]), qpos, np.zeros(1), np.zeros(1), np.zeros(1))
    # Contacts: the box faces nearest to each pad, object frame.
    pad_obj = pad_pos - centre  # (2, 3)
    axis = int(np.argmax(np.abs(pad_obj[0] - pad_obj[1])))
    half = np.array([0.02, 0.015, 0.025])
    pts = np.zeros((2, 3))
    nrm = np.zeros((2, 3))
    for k in range(2):
        s = np.sign(pad_obj[k, axis])
        pts[k, axis] = s * half[axis]
        nrm[k, axis] = s
    return scene, g, pts, nrm


def _colour_fraction(img: np.ndarray, rgba: tuple) -> float:
    """Fraction of pixels whose hue is that of ``rgba`` (dominant channel and clearly
    saturated)."""
    c = int(np.argmax(rgba[:3]))
    a = img.astype(np.int32)
    others = np.delete(a, c, axis=2).max(axis=2)
    return float(np.mean(a[:, :, c] > others + 40))


def test_render_shape_content_and_tint(box_scene):
    scene, g, pts, nrm = box_scene
    qpos_before = scene.data.qpos.copy()
    with R.GraspRenderer(scene, R.ViewCfg(width=W, height=H)) as r:
        ok = r.render(g, success=True, contact_points=pts, contact_normals=nrm)
        bad = r.render(g, success=False, contact_points=pts, contact_normals=nrm)
        unknown = r.render(g, success=None)
    for img in (ok, bad, unknown):
        assert img.shape == (H, W, 3) and img.dtype == np.uint8
        assert img.reshape(-1, 3).std(axis=0).max() > 10.0, "a uniform image"
    green_ok, green_bad = _colour_fraction(ok, R.SUCCESS_RGBA), _colour_fraction(bad, R.SUCCESS_RGBA)
    red_ok, red_bad = _colour_fraction(ok, R.FAILURE_RGBA), _colour_fraction(bad, R.FAILURE_RGBA)
    # The whole gripper is framed, so the 4 cm box covers about 2 % of the image.
    assert green_ok > 0.01 and green_bad < 0.2 * green_ok, (green_ok, green_bad)
    assert red_bad > 0.01 and red_ok < 0.2 * red_bad, (red_ok, red_bad)
    assert _colour_fraction(unknown, R.SUCCESS_RGBA) < 0.2 * green_ok
    # Contacts draw yellow markers and blue arrows.
    yellow = lambda im: float(np.mean((im[..., 0] > 180) & (im[..., 1] > 150) & (im[..., 2] < 90)))  # noqa: E731
    assert yellow(ok) > yellow(unknown)
    assert _colour_fraction(ok, R.NORMAL_RGBA) > _colour_fraction(unknown, R.NORMAL_RGBA)
    # The renderer works on its own MjData.
    np.testing.assert_array_equal(scene.data.qpos, qpos_before)


def test_render_grasp_matches_renderer_and_pose(box_scene):
    scene, g, pts, nrm = box_scene
    img = R.render_grasp(scene, g, success=True, width=W, height=H)
    with R.GraspRenderer(scene, R.ViewCfg(width=W, height=H)) as r:
        np.testing.assert_array_equal(img, r.render(g, success=True))
    # The grasp is placed as a trial places it: the object at the inverse hand pose.
    set_grasp_pose(scene, g)
    assert scene.data.qpos[scene.object_qpos[:3]] == pytest.approx(-g.translation)


def _border_is_background(img: np.ndarray, width: int = 2) -> bool:
    border = np.concatenate([img[:width].reshape(-1, 3), img[-width:].reshape(-1, 3),
                             img[:, :width].reshape(-1, 3), img[:, -width:].reshape(-1, 3)])
    return bool((np.abs(border.astype(int) - np.array(R.BACKGROUND_RGB)).max(axis=1) < 8).all())


def test_fitted_camera_shows_the_whole_hand(box_scene):
    """With ``fit`` (the default) no hand or object pixel touches the image border, from
    several directions, and the scene spans most of the image's height or width (perspective leaves some room); the old
    object-centred camera crops the gripper."""
    scene, g, pts, nrm = box_scene
    for az, el in ((-60.0, 30.0), (30.0, 10.0), (150.0, 60.0)):
        with R.GraspRenderer(scene, R.ViewCfg(width=W, height=H, azimuth=az, elevation=el)) as r:
            img = r.render(g, success=True)
        assert _border_is_background(img), (az, el)
        fg = (np.abs(img.astype(int) - np.array(R.BACKGROUND_RGB)).max(axis=2) >= 8)
        rows, cols = np.flatnonzero(fg.any(axis=1)), np.flatnonzero(fg.any(axis=0))
        assert max((rows[-1] - rows[0]) / H, (cols[-1] - cols[0]) / W) > 0.6, (az, el)
    with R.GraspRenderer(scene, R.ViewCfg(width=W, height=H, fit=False)) as r:
        assert not _border_is_background(r.render(g, success=True))


def test_render_state_follows_the_simulation(box_scene):
    """``render_state`` draws a given qpos through a fixed camera: moving the object moves
    its pixels; the push arrow adds magenta; a wrong qpos shape is refused."""
    scene, g, pts, nrm = box_scene
    set_grasp_pose(scene, g)
    q0 = scene.data.qpos.copy()
    with R.GraspRenderer(scene, R.ViewCfg(width=W, height=H)) as r:
        frame = r.camera_frame(q0)
        a = r.render_state(q0, frame, success=True)
        q1 = q0.copy()
        q1[scene.object_qpos[2]] += 0.03
        b = r.render_state(q1, frame, success=True)
        c = r.render_state(q0, frame, success=True, push=np.array([0.0, 0.0, 1.0]))
        with pytest.raises(ShapeError, match="qpos"):
            r.render_state(q0[:-1], frame)
    np.testing.assert_array_equal(a, r_again(scene, g))
    assert np.mean(np.any(a != b, axis=2)) > 0.005
    magenta = lambda im: float(np.mean((im[..., 0] > 130) & (im[..., 2] > 130) & (im[..., 1] < 110)))  # noqa: E731
    assert magenta(c) > magenta(a) + 0.001, (magenta(c), magenta(a))


def r_again(scene, g) -> np.ndarray:
    """The grasp rendered by ``render`` (the same framing as a state at the grasp pose)."""
    with R.GraspRenderer(scene, R.ViewCfg(width=W, height=H)) as r:
        return r.render(g, success=True)


def test_render_rejects_bad_contacts(box_scene):
    scene, g, pts, nrm = box_scene
    with R.GraspRenderer(scene, R.ViewCfg(width=32, height=24)) as r:
        with pytest.raises(ShapeError, match=r"\(C, 3\)"):
            r.render(g, success=None, contact_points=pts[:, :2])
        with pytest.raises(ShapeError, match="contact_normals"):
            r.render(g, success=None, contact_normals=nrm)


def test_view_cfg_validation():
    with pytest.raises(ConfigError, match="elevation"):
        R.ViewCfg(elevation=95.0)
    with pytest.raises(ConfigError, match="width"):
        R.ViewCfg(width=0)


def test_gl_backend_respects_user(monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    assert R.gl_backend() == "egl"
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    assert R.gl_backend() == "osmesa"
    monkeypatch.setenv("MUJOCO_GL", "off")
    with pytest.raises(ConfigError, match="disables"):
        R.gl_backend()


def test_grid_layout_and_png(box_scene, tmp_path):
    scene, g, pts, nrm = box_scene
    imgs = [np.full((10, 20, 3), v, np.uint8) for v in (0, 100, 200)]
    grid = G.grasp_grid(imgs, ["a", "b", "c"], ncols=2, label_height=12, pad=1)
    assert grid.shape == (2 * (10 + 12 + 2), 2 * (20 + 2), 3)
    assert (grid[1 + 12: 1 + 12 + 10, 1:21] == 0).all()  # first tile, below its label
    assert (grid[24 + 13: 24 + 23, 23:43] == G.GRID_RGB).all()  # the empty fourth cell
    with pytest.raises(ShapeError, match="image 1"):
        G.grasp_grid([imgs[0], np.zeros((5, 5, 3), np.uint8)], None, 2)
    out = G.write_grasp_grid(tmp_path / "grid.png", scene, [g, g, g], success=[True, False, None],
                             contact_points=np.stack([pts] * 3), contact_normals=np.stack([nrm] * 3),
                             ncols=3, view=R.ViewCfg(width=W, height=H))
    from PIL import Image

    with Image.open(out) as im:
        assert im.size == (3 * (W + 4), H + 18 + 4)


def _write_history(path: Path, n: int = 50) -> None:
    rng = np.random.default_rng(0)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(P.HISTORY_COLUMNS)
        for s in range(n):
            e = 10.0 * np.exp(-s / 15) + 0.1
            w.writerow([s, e, 0.5 * e, rng.uniform(0.2, 0.8), int(s % 10 == 0), 18 * 0.95 ** s,
                        5e-3 * 0.98 ** s])


def test_plot_energy_history(tmp_path):
    a, b = tmp_path / "batch_0000.csv", tmp_path / "batch_0001.csv"
    _write_history(a)
    _write_history(b, 30)
    cols = P.read_history(a)
    assert set(cols) == set(P.HISTORY_COLUMNS) and len(cols["step"]) == 50
    out = P.plot_energy_history([a, b], tmp_path / "energy.png", title="synthetic")
    assert out.stat().st_size > 10_000
    P.plot_energy_history({c: v[:5] for c, v in cols.items()}, tmp_path / "one.png")
    with open(tmp_path / "bad.csv", "w") as f:
        f.write("step,energy_mean\n0,1\n")
    with pytest.raises(ShapeError, match="energy_min"):
        P.plot_energy_history(tmp_path / "bad.csv", tmp_path / "x.png")
    with pytest.raises(ShapeError, match="length"):
        P.plot_energy_history({**cols, "acceptance": cols["acceptance"][:3]}, tmp_path / "x.png")


def _summary(rates: dict[str, tuple[float | None, float | None]]) -> dict:
    per = {h: {"n_grasps": 32, "success_rate": s, "ugr": u, "penetration_mm": 1.5}
           for h, (s, u) in rates.items()}
    return {"overall": {"n_grasps": 32 * len(rates), "success_rate": 0.5, "ugr": 0.4,
                        "penetration_mm": 1.5}, "per_hand": per}


def test_plot_success_per_hand(tmp_path):
    metrics = {"graspqp": _summary({"allegro": (0.6, 0.5), "robotiq_2f85": (0.3, None)}),
               "dexgraspbench": _summary({"allegro": (0.4, 0.3)})}
    out = P.plot_success_per_hand(metrics, tmp_path / "success.png")
    assert out.stat().st_size > 5_000
    with pytest.raises(ShapeError, match="per_hand"):
        P.plot_success_per_hand({"graspqp": {"overall": {}}}, tmp_path / "x.png")


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def test_index_html(tmp_path):
    rep = tmp_path / "report"
    (rep / "img").mkdir(parents=True)
    rng = np.random.default_rng(1)
    G.write_png(rep / "img" / "tile.png", rng.integers(0, 255, (60, 80, 3), dtype=np.uint8))
    metrics = {"graspqp": _summary({"allegro": (0.6, 0.5)})}
    P.plot_success_per_hand(metrics, rep / "success.png")
    out = HI.write_index_html(rep, [
        HI.ReportSection("Headline metrics", table=HI.headline_table(metrics), text="a <b> & c"),
        HI.ReportSection("Grasps", images=("img/tile.png", str(rep / "success.png"))),
    ])
    text = out.read_text()
    assert 'src="img/tile.png"' in text and 'src="success.png"' in text
    assert "a &lt;b&gt; &amp; c" in text and "0.600" in text and "graspqp / allegro" in text
    with pytest.raises(ConfigError, match="outside"):
        HI.write_index_html(rep, [HI.ReportSection("x", images=(str(tmp_path / "y.png"),))])


def test_index_html_renders_in_chromium(tmp_path):
    exe = _chromium()
    if exe is None:
        pytest.skip("headless Chromium is not installed (Debian: apt-get install chromium)")
    rep = tmp_path / "report"
    rep.mkdir()
    G.write_png(rep / "tile.png", np.full((120, 160, 3), (30, 190, 70), np.uint8))
    out = HI.write_index_html(rep, [HI.ReportSection("Grasps", images=("tile.png",),
                                                   table={"graspqp / allegro": {"UGR": 0.5}})])
    shot = tmp_path / "shot.png"
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run(
            [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--no-first-run",
             f"--user-data-dir={profile}", f"--screenshot={shot}", "--window-size=800,600",
             out.as_uri()], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and shot.is_file(), proc.stderr[-2000:]
    from PIL import Image

    with Image.open(shot) as im:
        a = np.asarray(im.convert("RGB")).astype(int)
    assert a.shape[:2] == (600, 800)
    # The linked image is on the page: its green appears.
    green = (np.abs(a - np.array([30, 190, 70])).max(axis=2) < 12).mean()
    assert green > 0.01, green


def test_import_leaves_mujoco_gl_alone():
    import os
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    code = ("import os, graspsmith.rigid.evaluate.render; "
            "print(os.environ.get('MUJOCO_GL'), os.environ.get('PYOPENGL_PLATFORM'))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["None", "None"]
