"""Fixtures of the scale tests: the tiny dataset (its arguments and its reference build),
and waiting for processes a test does not own to end."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import psutil
import pytest


class TinyDataset:
    """The scale tests' dataset: 2 objects x 2 hands x 1 grasp type, 4 grasps each, 20 steps
    (4 units, each seconds long once its worker is warm)."""

    hands = ("robotiq_2f85", "allegro")
    objects = ("primitive:box", "primitive:sphere")

    def args(self, tmp: Path, out: Path, steps: int = 20,
             objects: tuple[str, ...] | None = None) -> list[str]:
        """``rigid dataset`` arguments (``objects``: a subset; a unit's grasps do not depend
        on the other objects)."""
        objs = tmp / "objects.txt"
        objs.write_text("# primitives\n" + "\n".join(objects or self.objects) + "\n")
        return ["rigid", "dataset", "--objects", str(objs), "--hands", ",".join(self.hands),
                "--grasp-types", "precision", "--grasps-per-object", "4", "--batch-size", "4",
                "--steps", str(steps), "--refine-steps", "2", "--out", str(out), "--workers", "2",
                "--no-progress"]

    @staticmethod
    def grasps(table) -> tuple[np.ndarray, np.ndarray]:
        """A loaded dataset's records and joint values (NaN-padded) in (unit, grasp) order."""
        order = np.lexsort((table.records["grasp_id"], table.records["unit"]))
        return (table.records[order], np.stack([np.concatenate([q, [np.nan] * (32 - len(q))])
                                                for q in table.joint_values[order]]))


@pytest.fixture(scope="session")
def tiny() -> TinyDataset:
    return TinyDataset()


@pytest.fixture(scope="session")
def dataset(tiny, tmp_path_factory):
    """The tiny dataset built once on a local Ray instance (2 CPUs): ``(tmp, DATASET)``, the
    uninterrupted reference of the tests that kill, resume or move the run.

    Built once per test run, not once per pytest-xdist worker: under a file lock in the
    directory the workers' temporary roots share, the first worker that needs it builds it
    and the other waits for it (two builds at once, each with two Ray workers, on the same
    two cores took twice as long as one). The tests only read it (or rerun it, which
    computes nothing)."""
    pytest.importorskip("ray", reason="Ray is the optional extra graspsmith[cluster]; not installed")
    from filelock import FileLock

    from graspsmith.cli.main import main

    base = tmp_path_factory.getbasetemp()
    # under xdist each worker's root is RUN/popen-gwN: RUN is this run's, shared by its workers
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    tmp = shared / "scale_dataset"
    out = tmp / "DATASET"
    with FileLock(str(shared / "scale_dataset.lock")):
        if not (tmp / "built").exists():
            tmp.mkdir(exist_ok=True)
            assert main(tiny.args(tmp, out)) == 0
            (tmp / "built").write_text("ok\n")
    return tmp, out


def _still_running(procs: list[psutil.Process], timeout: float) -> list[psutil.Process]:
    """The processes of ``procs`` that are neither gone nor zombies after ``timeout`` seconds.

    A killed process whose parent is dead stays a zombie until the pid-1 process reaps it;
    some container inits never do, and ``psutil.wait_procs`` counts a zombie as alive.
    """
    deadline = time.monotonic() + timeout
    while True:
        alive = []
        for p in procs:
            try:
                if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                    alive.append(p)
            except psutil.NoSuchProcess:
                pass
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.05)


@pytest.fixture
def still_running():
    """:func:`_still_running`, for tests that kill a driver and check what it leaves."""
    return _still_running
