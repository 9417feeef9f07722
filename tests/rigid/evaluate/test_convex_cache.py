"""The convex-decomposition cache: one decomposition per key across concurrent processes."""

from __future__ import annotations

import fcntl
import os
import threading
import time

import numpy as np
import trimesh

from graspsmith.rigid.evaluate import object_collision as oc


def test_a_waiting_caller_reads_the_holders_result_instead_of_recomputing(tmp_path):
    mesh = trimesh.creation.box((0.05, 0.04, 0.03))
    key = oc._key(mesh, 0.03, 0.01)
    lock = tmp_path / f"{key}.lock"
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
    fcntl.flock(fd, fcntl.LOCK_EX)  # another process is decomposing this key
    got: list = []
    t = threading.Thread(target=lambda: got.append(oc.convex_decomposition(mesh, cache_dir=tmp_path)))
    t.start()
    time.sleep(0.5)
    assert t.is_alive() and not got, "the second caller must wait for the key's lock"
    # The holder stores its result (a marker deviation no real decomposition of a box gives).
    hull = mesh.convex_hull
    marker = oc.ConvexDecomposition(((np.asarray(hull.vertices), np.asarray(hull.faces)),),
                                    "hull", 123.0, 456.0, 1.0)
    oc._store(tmp_path / f"{key}.npz", marker)
    os.close(fd)
    t.join(30)
    assert got and got[0].deviation_mean_mm == 123.0 and got[0].deviation_max_mm == 456.0


def test_an_unlocked_key_is_decomposed_and_cached(tmp_path):
    mesh = trimesh.creation.box((0.05, 0.04, 0.03))
    first = oc.convex_decomposition(mesh, cache_dir=tmp_path)
    assert first.method == "hull" and len(first.pieces) == 1
    assert first.deviation_max_mm < 1.0
    assert len(list(tmp_path.glob("*.npz"))) == 1
    again = oc.convex_decomposition(mesh, cache_dir=tmp_path)
    assert again.summary() == first.summary()
