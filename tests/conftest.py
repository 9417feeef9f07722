"""Shared pytest fixtures: seeded randomness, the torch threads; the files holding a
``slow`` test are collected first (pytest-xdist's file-by-file scheduling, pyproject.toml);
the Numba kernels are compiled once before the workers start (:mod:`graspsmith.scale.warm`)."""

from __future__ import annotations

import os
import random
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

#: 2 torch threads as on the 2-core CI machine; 1 per process when pytest-xdist runs the
#: files on two workers (pyproject.toml), so the two never ask for more than the 2 cores.
TORCH_THREADS = 1 if os.environ.get("PYTEST_XDIST_WORKER") else 2
torch.set_num_threads(TORCH_THREADS)


def pytest_configure(config):
    """In the controller (before pytest-xdist starts its workers) or a single-process run:
    compile the Numba kernels once, the rigid and cloth parts in parallel, unless their caches
    are fresh. Otherwise, on a fresh clone, both workers and every CLI subprocess and Ray
    worker they start before a cache is written compile the same kernels on the same 2 cores."""
    if hasattr(config, "workerinput"):
        return
    from graspsmith.scale.warm import PARTS, is_warm

    if is_warm():
        return
    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, "-m", "graspsmith.scale.warm", part],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for part in PARTS]
    for p in procs:
        _, err = p.communicate()
        if p.returncode != 0:  # the tests will show the cause; say it once here too
            sys.stderr.write(err.decode(errors="replace")[-2000:])
    sys.stderr.write(f"conftest: compiled the Numba kernels in {time.perf_counter() - t0:.0f} s\n")


@pytest.fixture(autouse=True)
def _seed_everything():
    random.seed(0)
    np.random.seed(0)  # noqa: NPY002 - seeds legacy global-state users (e.g. trimesh sampling)
    torch.manual_seed(0)
    yield
    torch.set_num_threads(TORCH_THREADS)  # a CLI test's --threads does not outlive it


def pytest_collection_modifyitems(config, items):
    """The files that hold a ``slow``-marked test first, each file's tests kept together and in
    order: ``-n 2 --dist loadfile --no-loadscope-reorder`` (pyproject.toml) hands whole files to
    the two workers in this order, so the long files start at once and the short ones fill in
    behind them instead of leaving one worker with a long file at the end."""
    slow = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in slow)  # stable: the order within each part stays
