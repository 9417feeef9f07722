"""Run benchmark grids (each dataset one ``rigid dataset ... --evaluate`` subprocess), then
build the tables from what is on disk.

A dataset runs as ``python3 -m graspsmith rigid dataset ...`` in the repository root (the
object lists are relative to it), so it is resumable (rerunning continues where it stopped)
and runs on Ray (``ray_address`` passes through). Each invocation's wall time and exit
status are recorded in ``ROOT/benchmark_log.json`` (summed over resumed invocations), which
the tables quote. The paper-scale grid is never run: only its projected cost is printed.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from graspsmith.data.atomic import atomic_write_json
from graspsmith.scale.benchmark.collect import read_dataset
from graspsmith.scale.benchmark.document import LOG_FILE, projection_table, read_log
from graspsmith.scale.benchmark.grids import Grid

PrintFn = Callable[[str], None]


@dataclass(frozen=True)
class RunOutcome:
    """One dataset invocation: its name, exit status and wall time [s]."""

    name: str
    returncode: int
    wall_s: float


def dry_run(grids: Sequence[Grid], root: str, ray_address: str | None, echo: PrintFn = print,
            repo: str | Path = ".") -> None:
    """Print each dataset's command and every grid's projected cost (nothing runs; ``repo``:
    the repository root, which the object lists' paths are relative to)."""
    for g in grids:
        echo(f"# {g.name}: {g.purpose}" + ("" if g.runnable else " (never run here: cost only)"))
        for r in g.datasets:
            echo(" ".join(r.command(root, ray_address)))
    power = Path(root) / "power"
    echo("")
    echo(projection_table(read_dataset(power) if (power / "run.json").is_file() else None, repo))


def _log(root: Path, name: str, cmd: list[str], rc: int, wall: float) -> None:
    log = read_log(root)
    prev = log.get(name, {})
    log[name] = {"command": " ".join(cmd), "returncode": rc,
                 "wall_s": float(prev.get("wall_s", 0.0)) + wall,
                 "invocations": int(prev.get("invocations", 0)) + 1,
                 "last_finished_utc": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")}
    atomic_write_json(root / LOG_FILE, log)


def run_grids(grids: Sequence[Grid], root: str, *, cwd: str | os.PathLike, ray_address: str | None = None,
              echo: PrintFn = print) -> list[RunOutcome]:
    """Run every runnable grid's datasets in turn (a subprocess each, output passed through).

    A dataset whose command fails (e.g. some units failed: exit 1) does not stop the others;
    its failed units are counted and listed in the tables.
    """
    out = []
    Path(root).mkdir(parents=True, exist_ok=True)
    for g in grids:
        if not g.runnable:
            echo(f"# {g.name}: not run (paper scale); its projected cost is in the tables")
            continue
        for r in g.datasets:
            cmd = r.command(root, ray_address)
            echo("+ " + " ".join(cmd))
            argv = [sys.executable, *cmd[1:]]  # this interpreter for "python3"
            t0 = time.perf_counter()
            rc = subprocess.call(argv, cwd=cwd)
            wall = time.perf_counter() - t0
            _log(Path(root), r.name, cmd, rc, wall)
            out.append(RunOutcome(r.name, rc, wall))
            echo(f"# {r.name}: exit {rc}, {wall:.0f} s")
    return out


def ran_json(outcomes: Sequence[RunOutcome]) -> str:
    return json.dumps([o.__dict__ for o in outcomes], indent=2)


__all__ = ["RunOutcome", "dry_run", "ran_json", "run_grids"]
