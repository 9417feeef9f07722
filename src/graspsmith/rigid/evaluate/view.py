"""Watch one grasp's physics test: approach -> grasp -> squeeze -> pushes, as evaluated.

Nothing here simulates on its own: :func:`record_replay` and :func:`show_replay` build the
test scene exactly as ``rigid evaluate`` does (the run's ``hand_model.xml``, the object's
cached convex decomposition, the hand's servos, the protocol's settings) and run the
evaluator's own :func:`~graspsmith.rigid.evaluate.trial.run_trial`, watching it through its
per-step observer. So what you see is what the report scored, outcome included.

* :func:`record_replay` renders frames offscreen (:class:`~graspsmith.rigid.evaluate.render.
  GraspRenderer`, EGL by default) at ``fps`` frames per simulated second, with the camera
  fixed where it framed the start of the trial, so the object's slip shows; each frame is
  captioned with its stage and, for pushes, whether the object held.
* :func:`write_replay` writes them as an animated GIF (Pillow), an MP4 (when an ``ffmpeg``
  executable is on ``PATH``) or a PNG sheet (the last frame of every stage).
* :func:`show_replay` plays the trial in ``mujoco.viewer``'s passive window at real time
  (needs a display).
"""

from __future__ import annotations

import io
import math
import shutil
import subprocess
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from graspsmith.data.atomic import atomic_path, atomic_write_bytes
from graspsmith.errors import ConfigError, DependencyMissingError
from graspsmith.rigid.evaluate import trial
from graspsmith.rigid.evaluate.evaluate_cfg import PROTOCOLS, EvaluateCfg, ProtocolCfg, servo_for
from graspsmith.rigid.evaluate.render import GraspRenderer, ViewCfg
from graspsmith.rigid.evaluate.scene import GraspScene
from graspsmith.rigid.evaluate.trial import DIRECTIONS, GraspInput, TrialResult, run_trial

#: Output file types of :func:`write_replay`.
FORMATS = (".gif", ".mp4", ".png")

#: Push directions in the object frame: the trial's own.
_UNIT = dict(zip(DIRECTIONS, trial._UNIT, strict=True))


@dataclass(frozen=True)
class ReplayCfg:
    """What to record of one grasp's trial.

    Attributes:
        protocol: ``graspqp`` or ``dexgraspbench`` (docs/metrics.md).
        fps: frames per **simulated** second (a stage of 0.5 s gives 0.5 fps frames, at least
            one).
        max_frames: frames kept at most (the sampling thins evenly beyond it).
        width, height: frame size [px].
    """

    protocol: str = "graspqp"
    fps: float = 20.0
    max_frames: int = 600
    width: int = 320
    height: int = 240

    def __post_init__(self) -> None:
        if self.protocol not in PROTOCOLS:
            raise ConfigError(f"ReplayCfg.protocol must be one of {PROTOCOLS}, got {self.protocol!r}")
        if not (self.fps > 0 and math.isfinite(self.fps)):
            raise ConfigError(f"ReplayCfg.fps must be a finite number > 0, got {self.fps}")
        if not (isinstance(self.max_frames, int) and self.max_frames >= 2):
            raise ConfigError(f"ReplayCfg.max_frames must be an integer >= 2, got {self.max_frames!r}")
        ViewCfg(width=self.width, height=self.height)  # validates the size


@dataclass
class Replay:
    """Frames of one grasp's trial.

    Attributes:
        grasp_index: position of the grasp in ``grasps.h5``; grasp_id: its stored id.
        protocol: the protocol's name.
        result: the trial's outcome (the one ``rigid evaluate`` reports).
        frames: (H, W, 3) uint8 images, in time order.
        stages: the stage of each frame: ``start``, ``approach``, ``close``, ``squeeze``,
            ``push +x`` ... ``push -z``, ``end``.
        captions: the text drawn on each frame.
    """

    grasp_index: int
    grasp_id: int
    protocol: str
    result: TrialResult
    frames: list[np.ndarray] = field(default_factory=list)
    stages: list[str] = field(default_factory=list)
    captions: list[str] = field(default_factory=list)


def load_trial(run_dir: str | Path, grasp_index: int, protocol: str = "graspqp",
               evaluate: EvaluateCfg | None = None) -> tuple[GraspScene, GraspInput, ProtocolCfg]:
    """The test scene, grasp and protocol of grasp ``grasp_index`` of a run, built as
    ``rigid evaluate`` builds them.

    Raises:
        StoreError: not a finished run directory.
        ConfigError: an unknown protocol or a grasp index out of range.
    """
    from graspsmith.rigid.evaluate.runner import _object_spec, _scene_for, grasp_inputs, load_run

    cfg = evaluate or EvaluateCfg()
    if protocol not in PROTOCOLS:
        raise ConfigError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    run = load_run(run_dir, Path(run_dir).name)
    gs = run.grasps
    if not (isinstance(grasp_index, int) and 0 <= grasp_index < gs.n_grasps):
        raise ConfigError(f"--grasp must be an index in [0, {gs.n_grasps - 1}] ({run.path} holds "
                          f"{gs.n_grasps} grasps), got {grasp_index!r}")
    proto = ProtocolCfg.named(protocol)
    servo = cfg.servo_override or servo_for(gs.hand_name)
    scene = _scene_for(run.path, gs.joint_names, _object_spec(gs), gs.object_scale, proto, servo, cfg)
    return scene, grasp_inputs(gs)[grasp_index], proto


def _start_qpos(scene: GraspScene, g: GraspInput, proto: ProtocolCfg) -> np.ndarray:
    """(nq,) the state a trial starts from (the pregrasp where the protocol approaches)."""
    from graspsmith.rigid.evaluate.trial import set_grasp_pose

    start = g.pregrasp_qpos if proto.use_pregrasp and g.pregrasp_qpos is not None else g.qpos
    set_grasp_pose(scene, g, start)
    return scene.data.qpos.copy()


def _caption(replay_id: int, proto: str, stage: str, result: TrialResult) -> str:
    if stage.startswith("push "):
        k = DIRECTIONS.index(stage[5:])
        tested = not math.isnan(float(result.displacement[k]))
        word = ("held" if result.held[k] else "slipped") if tested else "not run"
        return f"#{replay_id} {proto}: {stage} ({word})"
    if stage == "end":
        return f"#{replay_id} {proto}: {'success' if result.success else 'failure'} ({result.reason})"
    return f"#{replay_id} {proto}: {stage}"


def record_replay(run_dir: str | Path, grasp_index: int = 0, cfg: ReplayCfg | None = None,
                  evaluate: EvaluateCfg | None = None) -> Replay:
    """Run grasp ``grasp_index`` of ``run_dir`` through its trial and render it offscreen.

    Args:
        run_dir: a finished ``rigid generate`` run directory.
        grasp_index: position of the grasp in ``grasps.h5`` (0-based).
        cfg: protocol, frame rate and size.
        evaluate: the evaluation settings whose decomposition and servos to use (default
            ``rigid evaluate``'s).
    Returns:
        The frames, one ``start`` frame, the sampled steps of every stage the trial ran, and
        one ``end`` frame captioned with the outcome.
    Raises:
        DependencyMissingError: no offscreen OpenGL context.
    """
    import mujoco

    cfg = cfg or ReplayCfg()
    scene, g, proto = load_trial(run_dir, grasp_index, cfg.protocol, evaluate)
    m, d = scene.model, scene.data
    every = max(1, round(1.0 / (cfg.fps * m.opt.timestep)))
    states: list[tuple[str, np.ndarray]] = [("start", _start_qpos(scene, g, proto))]
    n_in_stage, current = 0, ""

    def observe(stage: str) -> None:
        nonlocal n_in_stage, current
        new = stage != current
        n_in_stage = 0 if new else n_in_stage + 1
        current = stage
        if new or n_in_stage % every == every - 1:
            states.append((stage, d.qpos.copy()))

    old = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda msg: None)  # as the evaluator: no MUJOCO_LOG.TXT
    try:
        result = run_trial(scene, g, proto, observe)
    finally:
        mujoco.set_mju_user_warning(old)
    states.append(("end", d.qpos.copy()))
    if len(states) > cfg.max_frames:  # thin evenly, keeping the first and the last
        keep = np.unique(np.round(np.linspace(0, len(states) - 1, cfg.max_frames)).astype(int))
        states = [states[i] for i in keep]
    out = Replay(grasp_index, g.grasp_id, proto.name, result)
    R_oh = np.zeros(9)
    mujoco.mju_quat2Mat(R_oh, states[0][1][scene.object_qpos[3:]])
    with GraspRenderer(scene, ViewCfg(width=cfg.width, height=cfg.height)) as r:
        frame = r.camera_frame(states[0][1])
        for stage, q in states:
            push = None
            tint = None
            if stage.startswith("push "):
                k = DIRECTIONS.index(stage[5:])
                push = R_oh.reshape(3, 3) @ _UNIT[stage[5:]]
                tint = bool(result.held[k]) if not math.isnan(float(result.displacement[k])) else None
            elif stage == "end":
                tint = result.success
            img = r.render_state(q, frame, success=tint, push=push)
            text = _caption(g.grasp_id, proto.name, stage, result)
            out.frames.append(_draw_caption(img, text))
            out.stages.append(stage)
            out.captions.append(text)
    return out


def _draw_caption(img: np.ndarray, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw

    from graspsmith.rigid.evaluate.grid import _font

    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im)
    size = max(9, img.shape[0] // 18)
    font = _font(size)
    draw.rectangle((0, 0, img.shape[1], size + 6), fill=(255, 255, 255))
    draw.text((4, 2), text, fill=(0, 0, 0), font=font)
    return np.asarray(im, dtype=np.uint8)


def write_replay(path: str | Path, replay: Replay, fps: float = 20.0) -> Path:
    """Write a replay as ``.gif`` (animated, looping), ``.mp4`` (H.264 via ``ffmpeg``) or
    ``.png`` (a sheet of the last frame of every stage, in time order), atomically.

    Args:
        fps: playback frames per second (GIF and MP4).
    Raises:
        ConfigError: another suffix, or no frames.
        DependencyMissingError: ``.mp4`` without an ``ffmpeg`` executable.
    """
    from PIL import Image

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in FORMATS:
        raise ConfigError(f"--out must end in one of {FORMATS}, got {str(path)!r}")
    if not replay.frames:
        raise ConfigError("the replay has no frames")
    if not (fps > 0 and math.isfinite(fps)):
        raise ConfigError(f"fps must be a finite number > 0, got {fps}")
    if suffix == ".png":
        from graspsmith.rigid.evaluate.grid import grasp_grid, write_png

        # the last frame of every stretch of one stage, in time order (a protocol that
        # grasps anew per push repeats approach and squeeze before each)
        idx = [i for i, st in enumerate(replay.stages)
               if i + 1 == len(replay.stages) or replay.stages[i + 1] != st]
        return write_png(p, grasp_grid([replay.frames[i] for i in idx], None, ncols=min(4, len(idx))))
    if suffix == ".gif":
        ims = [Image.fromarray(f) for f in replay.frames]
        buf = io.BytesIO()
        ims[0].save(buf, format="GIF", save_all=True, append_images=ims[1:],
                    duration=max(20, round(1000 / fps)), loop=0, optimize=False)
        atomic_write_bytes(p, buf.getvalue())
        return p
    exe = shutil.which("ffmpeg")
    if exe is None:
        raise DependencyMissingError("writing .mp4 needs an ffmpeg executable on PATH "
                                     "(Debian: apt-get install ffmpeg); use --out FILE.gif instead")
    h, w = replay.frames[0].shape[:2]
    with atomic_path(p) as tmp:
        proc = subprocess.run(
            [exe, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
             "-r", f"{fps:g}", "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p",
             "-f", "mp4", str(tmp)],
            input=b"".join(np.ascontiguousarray(f).tobytes() for f in replay.frames),
            capture_output=True, timeout=600)
        if proc.returncode != 0:
            raise DependencyMissingError(f"ffmpeg failed: {proc.stderr.decode(errors='replace').strip()[-300:]}")
    return p


class _ViewerClosed(Exception):
    pass


def show_replay(run_dir: str | Path, grasp_index: int = 0, protocol: str = "graspqp",
                evaluate: EvaluateCfg | None = None, *, speed: float = 1.0) -> TrialResult | None:
    """Play grasp ``grasp_index``'s trial in ``mujoco.viewer``'s passive window, at
    ``speed`` x real time; the window stays open at the end until closed.

    Returns:
        The trial's outcome, or None when the window was closed before the trial ended.
    Raises:
        DependencyMissingError: no display or no GLFW window could be opened.
    """
    import mujoco

    scene, g, proto = load_trial(run_dir, grasp_index, protocol, evaluate)
    m, d = scene.model, scene.data
    try:
        import mujoco.viewer

        viewer = mujoco.viewer.launch_passive(m, d)
    except Exception as exc:
        raise DependencyMissingError(f"mujoco.viewer cannot open a window ({type(exc).__name__}: {exc}); "
                                     "use --out FILE.gif to render offscreen") from exc
    t0 = time.perf_counter()
    steps = {"n": 0}

    def observe(stage: str) -> None:
        steps["n"] += 1
        if steps["n"] % max(1, round(1 / (60 * m.opt.timestep))) == 0:  # ~60 Hz in sim time
            if not viewer.is_running():
                raise _ViewerClosed
            viewer.sync()
            ahead = steps["n"] * m.opt.timestep / speed - (time.perf_counter() - t0)
            if ahead > 0:
                time.sleep(ahead)

    result: TrialResult | None = None
    with viewer:
        try:
            _start_qpos(scene, g, proto)
            result = run_trial(scene, g, proto, observe)
        except _ViewerClosed:
            return None
        while viewer.is_running():
            viewer.sync()
            time.sleep(1 / 30)
    return result


def stage_counts(stages: Sequence[str]) -> dict[str, int]:
    """Frames per stage, in first-seen order."""
    out: dict[str, int] = {}
    for s in stages:
        out[s] = out.get(s, 0) + 1
    return out


__all__ = ["FORMATS", "Replay", "ReplayCfg", "load_trial", "record_replay", "show_replay",
           "stage_counts", "write_replay"]
