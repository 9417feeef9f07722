"""Shared pytest fixtures: seeded randomness, 2 torch threads as in CI."""

from __future__ import annotations

import random

import numpy as np
import pytest
import torch

torch.set_num_threads(2)


@pytest.fixture(autouse=True)
def _seed_everything():
    random.seed(0)
    np.random.seed(0)  # noqa: NPY002 - seeds legacy global-state users (e.g. trimesh sampling)
    torch.manual_seed(0)
    yield
