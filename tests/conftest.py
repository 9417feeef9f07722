"""Shared pytest fixtures: seeded randomness, the torch threads; the files holding a
``slow`` test are collected first (pytest-xdist's file-by-file scheduling, pyproject.toml)."""

from __future__ import annotations

import os
import random

import numpy as np
import pytest
import torch

#: 2 torch threads as on the 2-core CI machine; 1 per process when pytest-xdist runs the
#: files on two workers (pyproject.toml), so the two never ask for more than the 2 cores.
TORCH_THREADS = 1 if os.environ.get("PYTEST_XDIST_WORKER") else 2
torch.set_num_threads(TORCH_THREADS)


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
