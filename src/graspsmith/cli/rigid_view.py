"""``graspsmith rigid view RUN_DIR [--grasp K] [--out FILE.gif|.mp4|.png]``: watch one grasp's
physics test (approach -> grasp -> squeeze -> pushes) as ``rigid evaluate`` simulates it."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path


def register(rsub: argparse._SubParsersAction) -> None:
    v = rsub.add_parser(
        "view",
        help="replay one grasp's physics test in MuJoCo (viewer window, or GIF/MP4/PNG)",
        description="Replay grasp K of a run through the evaluator's own trial (approach, grasp, "
        "squeeze, the six pushes): in mujoco.viewer when there is a display and no --out, else "
        "rendered offscreen (EGL) into --out (.gif, .mp4 with ffmpeg, or a .png sheet of the "
        "stages; default ./view_<run>_<K>_<protocol>.gif).",
    )
    v.add_argument("run", metavar="RUN_DIR", help="a finished `rigid generate` run directory")
    v.add_argument("--grasp", type=int, default=0, metavar="K", help="grasp index in grasps.h5 (default 0)")
    v.add_argument("--protocol", default="graspqp", help="graspqp (default) | dexgraspbench")
    v.add_argument("--out", default=None, help="write FILE.gif | FILE.mp4 | FILE.png instead of opening a window")
    v.add_argument("--fps", type=float, default=20.0,
                   help="frames per simulated second, also the playback rate (default 20)")
    v.add_argument("--size", default="320x240", help="frame size WIDTHxHEIGHT [px] (default 320x240)")
    v.set_defaults(func=_view)


def _size(text: str) -> tuple[int, int]:
    from graspsmith.errors import ConfigError

    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise ConfigError(f"--size must be WIDTHxHEIGHT, e.g. 320x240, got {text!r}") from None
    return w, h


def _view(args: argparse.Namespace) -> int:
    from graspsmith.errors import ConfigError
    from graspsmith.rigid.evaluate.view import (
        FORMATS,
        ReplayCfg,
        record_replay,
        show_replay,
        write_replay,
    )

    w, h = _size(args.size)
    cfg = ReplayCfg(protocol=args.protocol, fps=args.fps, width=w, height=h)
    if args.out is not None and Path(args.out).suffix.lower() not in FORMATS:
        raise ConfigError(f"--out must end in one of {FORMATS}, got {args.out!r}")
    if args.out is None and (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        result = show_replay(args.run, args.grasp, args.protocol)
        if result is not None:
            print(json.dumps({"grasp": args.grasp, "protocol": args.protocol, "success": result.success,
                              "reason": result.reason}))
        return 0
    out = args.out or f"view_{Path(args.run).resolve().name}_{args.grasp}_{args.protocol}.gif"
    replay = record_replay(args.run, args.grasp, cfg)
    write_replay(out, replay, fps=args.fps)
    r = replay.result
    print(json.dumps({"out": str(out), "grasp": args.grasp, "grasp_id": replay.grasp_id,
                      "protocol": args.protocol, "frames": len(replay.frames), "success": r.success,
                      "reason": r.reason, "held": [d for d, ok in zip(("+x", "-x", "+y", "-y", "+z", "-z"),
                                                                    r.held.tolist(), strict=True) if ok]}))
    return 0
