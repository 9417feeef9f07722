"""``rigid dataset`` on a local Ray instance (2 CPUs): build, resume, load, refuse."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("ray", reason="Ray is the optional extra graspsmith[cluster]; not installed")

from graspsmith.cli.main import main  # noqa: E402
from graspsmith.data import Catalog, open_dataset  # noqa: E402

pytestmark = pytest.mark.slow  # a local Ray instance and 4 tiny units: ~80 s on 2 cores

# The tiny dataset (fixture ``tiny``) and its reference build (``dataset``) are in
# conftest.py; the cluster tests reuse them.


def test_builds_every_unit(dataset, tiny, capsys):
    _, out = dataset
    with Catalog.open(out) as cat:
        units = cat.units()
    assert len(units) == len(tiny.hands) * len(tiny.objects)
    assert {u.status for u in units} == {"done"}
    assert all(u.n_grasps == 4 and u.attempts == 1 and u.error is None for u in units)
    assert all((out / u.run_dir / "grasps.h5").is_file() for u in units)
    a, b = (out / u.run_dir for u in units if u.hand == "allegro")  # hand meshes stored once
    meshes = sorted(p.relative_to(a) for p in (a / "hand_assets").rglob("*") if p.is_file())
    assert meshes and all((a / m).samefile(b / m) for m in meshes)
    assert main(["rigid", "dataset-status", str(out)]) == 0
    status = json.loads(capsys.readouterr().out)
    assert (status["done"], status["failed"], status["pending"], status["grasps"]) == (4, 0, 0, 16)
    assert main(["rigid", "dataset", "status", str(out)]) == 0  # the same, as issue 9 spells it
    assert json.loads(capsys.readouterr().out) == status


def test_rerun_computes_nothing(dataset, tiny, capsys):
    tmp, out = dataset
    before = {p: p.stat().st_mtime_ns for p in (out / "units").rglob("grasps.h5")}
    capsys.readouterr()
    assert main(tiny.args(tmp, out)) == 0
    res = json.loads(capsys.readouterr().out)
    assert (res["units_computed"], res["units_skipped"], res["ray_init_seconds"]) == (0, 4, 0.0)
    assert {p: p.stat().st_mtime_ns for p in (out / "units").rglob("grasps.h5")} == before


def test_loader_reads_it_back(dataset, tiny, tmp_path):
    _, out = dataset
    table = open_dataset(out)
    assert len(table) == 16
    assert set(table.records["hand"].tolist()) == set(tiny.hands)
    sub = table.filter(hand="allegro", object="primitive:box", grasp_type="precision")
    assert len(sub) == 4 and set(sub.joint_names) == {"allegro"}
    assert all(q.shape == (len(sub.joint_names["allegro"]),) for q in sub.joint_values)
    np.testing.assert_array_equal(np.sort(sub.records["grasp_id"]), np.arange(4))
    assert np.isfinite(table.records["energy"]).all()
    assert (table.records["success"] == -1).all()  # not evaluated
    cut = float(np.median(table.records["energy"]))
    assert len(table.filter(max_energy=cut)) == int((table.records["energy"] <= cut).sum()) >= 8
    csv = sub.to_csv(tmp_path / "flat.csv").read_text().splitlines()
    assert len(csv) == 5 and csv[0].startswith("unit,object,hand,grasp_type,grasp_id,seed,energy,max_penetration_m,success")
    pq = pytest.importorskip("pyarrow.parquet", reason="Parquet export needs the [cluster] extra (pyarrow)")
    flat = pq.read_table(table.to_parquet(tmp_path / "flat.parquet")).to_pylist()
    assert len(flat) == 16
    row = next(r for r in flat if r["hand"] == "allegro")
    i = int(np.flatnonzero((table.records["unit"] == row["unit"]) & (table.records["grasp_id"] == row["grasp_id"]))[0])
    assert row["joint_names"] == list(table.joint_names["allegro"])
    np.testing.assert_array_equal(row["joint_values"], table.joint_values[i])
    assert (row["tx"], row["qw"]) == (table.records["translation"][i, 0], table.records["quaternion_wxyz"][i, 0])


def test_a_different_config_is_refused(dataset, tiny, capsys):
    tmp, out = dataset
    capsys.readouterr()
    assert main(tiny.args(tmp, out, steps=21)) == 2
    err = capsys.readouterr().err
    assert "different configuration" in err and "base.mala.n_steps: 20 -> 21" in err


def test_a_unit_error_is_returned_not_raised(tmp_path):
    from graspsmith.scale.dataset import run_unit
    from graspsmith.scale.dataset_cfg import DatasetCfg

    cfg = DatasetCfg(objects=("primitive:sphere:r=0.0005",), hands=("allegro",), grasps_per_object=2)
    res = run_unit(cfg.units()[0], str(tmp_path), None)
    assert res["ok"] is False and "too small for hand 'allegro'" in res["error"]


def test_evaluate_end_to_end(tmp_path, capsys):
    """``--evaluate`` on a generated dataset: each unit's report is written, the catalog
    holds its success and UGR, and ``dataset-status`` and the loader show them."""
    objs = tmp_path / "objects.txt"
    objs.write_text("primitive:box\n")
    out = tmp_path / "EVAL"
    args = ["rigid", "dataset", "--objects", str(objs), "--hands", "robotiq_2f85",
            "--grasps-per-object", "4", "--batch-size", "4", "--steps", "20", "--refine-steps", "2",
            "--out", str(out), "--workers", "2", "--no-progress"]
    assert main(args) == 0  # generated, not evaluated
    assert json.loads(capsys.readouterr().out)["evaluated_units"] == 0
    (h5,) = (out / "units").rglob("grasps.h5")
    before = h5.stat().st_mtime_ns
    with Catalog.open(out) as cat:
        gen_seconds = cat.units()[0].seconds
    args.append("--evaluate")
    assert main(args) == 0  # the done unit is evaluated (its grasps are reused)
    assert h5.stat().st_mtime_ns == before
    with Catalog.open(out) as cat:
        assert cat.units()[0].seconds == gen_seconds  # the generation's time is kept
    res = json.loads(capsys.readouterr().out)
    assert (res["units_computed"], res["evaluated_units"]) == (1, 1)
    with Catalog.open(out) as cat:
        (u,) = cat.units()
    assert u.status == "done" and 0.0 <= u.eval_success <= 1.0 and 0.0 <= u.eval_ugr <= 1.0
    assert (out / "evaluations" / u.key / "metrics.json").is_file()
    table = open_dataset(out)  # per-grasp success from the unit's report
    assert set(table.records["success"].tolist()) <= {0, 1}
    assert table.records["success"].mean() == pytest.approx(u.eval_success)
    assert len(table.filter(success=True)) + len(table.filter(success=False)) == 4
    assert main(["rigid", "dataset-status", str(out)]) == 0
    status = json.loads(capsys.readouterr().out)
    assert status["evaluated_units"] == 1
    assert status["success_rate"] == round(u.eval_success, 4) and status["ugr"] == round(u.eval_ugr, 4)
    assert main(args) == 0  # evaluated and done: nothing to do
    assert json.loads(capsys.readouterr().out)["units_computed"] == 0


def _cli(args):
    """The CLI in its own process (and process group), as a user runs it."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    src = str(Path(__file__).resolve().parents[2] / "src")
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.Popen([sys.executable, "-c", "import sys; from graspsmith.cli.main import main; "
                             "sys.exit(main(sys.argv[1:]))", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)


def _done_keys(out):
    import sqlite3

    if not (out / "catalog.sqlite").is_file():
        return set()
    try:
        with sqlite3.connect(out / "catalog.sqlite", timeout=1.0) as c:
            return {k for (k,) in c.execute("SELECT key FROM units WHERE status = 'done'")}
    except sqlite3.OperationalError:  # created, table not yet
        return set()


def test_driver_killed_then_rerun_gives_the_same_grasps(dataset, tiny, tmp_path, still_running):
    """SIGKILL of the driver after a unit is done: within 10 s no process of its Ray instance
    is left (no orphan agent or worker); the same command again gives the exact grasps of the
    uninterrupted run (``dataset``), and nothing finished is recomputed."""
    import os
    import signal
    import time

    import psutil

    _, ref = dataset
    out = tmp_path / "KILLED"
    proc = _cli(tiny.args(tmp_path, out))
    deadline = time.monotonic() + 240
    while not _done_keys(out) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    done_at_kill = _done_keys(out)
    ray_procs = psutil.Process(proc.pid).children(recursive=True)
    cmds = [" ".join(p.cmdline()) for p in ray_procs]
    os.kill(proc.pid, signal.SIGKILL)  # the driver alone, not its process group
    proc.wait()
    assert 1 <= len(done_at_kill) < 4, f"killed with {len(done_at_kill)} units done"
    assert any("raylet" in c for c in cmds) and any("reaper" in c for c in cmds)
    alive = still_running(ray_procs, timeout=10)
    names = [(p.name(), p.status()) for p in alive]
    for p in alive:  # clean up before failing
        p.kill()
    assert not names, f"left alive 10 s after the driver's SIGKILL: {names}"
    first = {k: (out / "units" / k / "grasps.h5").stat().st_mtime_ns for k in done_at_kill}
    assert main(tiny.args(tmp_path, out)) == 0
    assert {k: (out / "units" / k / "grasps.h5").stat().st_mtime_ns for k in done_at_kill} == first
    with Catalog.open(out) as cat:
        assert {u.status for u in cat.units()} == {"done"}
    got, want = tiny.grasps(open_dataset(out)), tiny.grasps(open_dataset(ref))
    for name in ("unit", "grasp_id", "seed", "energy", "translation", "quaternion_wxyz"):
        np.testing.assert_array_equal(got[0][name], want[0][name], err_msg=name)
    np.testing.assert_array_equal(got[1], want[1])


def _dies_once(marker):
    """A unit body that SIGKILLs its own worker process on its first attempt (marked by a
    file), as a machine that runs out of memory would; later attempts run the real unit."""
    from graspsmith.scale import dataset as ds

    real = ds._ray_unit

    def body(unit, dataset, evaluation, generated):
        import os
        import signal
        from pathlib import Path

        m = Path(marker) / unit.key
        if not m.exists():
            m.touch()
            os.kill(os.getpid(), signal.SIGKILL)
        return real(unit, dataset, evaluation, generated)

    return body  # a closure: Ray ships it by value, the tests need not be importable there


@pytest.mark.parametrize("max_retries", [1, 0])
def test_a_killed_worker_is_retried_then_recorded(tmp_path, monkeypatch, max_retries):
    from graspsmith.rigid.optimize.mala_cfg import MalaCfg
    from graspsmith.rigid.optimize.refine_cfg import RefineCfg
    from graspsmith.rigid.synthesize_cfg import SynthesisCfg
    from graspsmith.scale import dataset as ds
    from graspsmith.scale.dataset_cfg import DatasetCfg

    (tmp_path / "marks").mkdir()
    monkeypatch.setattr(ds, "_ray_unit", _dies_once(str(tmp_path / "marks")))
    cfg = DatasetCfg(objects=("primitive:box",), hands=("robotiq_2f85",), grasp_types=("precision",),
                     grasps_per_object=4, grasps_per_unit=4, base=SynthesisCfg(batch_size=4, mala=MalaCfg().for_steps(20),
                                                          refine=RefineCfg(n_steps=2)))
    res = ds.run_dataset(cfg, tmp_path / "D", workers=2, max_retries=max_retries)
    with Catalog.open(tmp_path / "D") as cat:
        (u,) = cat.units()
    assert (tmp_path / "marks" / u.key).exists()  # the first attempt did die
    if max_retries:
        assert (res.units_computed, u.status, u.n_grasps, u.error) == (1, "done", 4, None)
    else:
        assert (res.units_failed, u.status) == (1, "failed")
        assert u.error.startswith("after 0 retries:") and "died" in u.error.lower()


def test_torch_dataset_pairs_clouds_with_grasps(dataset):
    import torch
    import trimesh

    _, out = dataset
    table = open_dataset(out).filter(hand="robotiq_2f85")
    ds = table.to_torch(n_points=256, seed=3)
    assert len(ds) == 8
    pts, g = ds[5]
    assert pts.shape == (256, 3) and pts.dtype == torch.float32
    assert g["translation"].shape == (3,) and g["quaternion_wxyz"].shape == (4,)
    assert g["joints"].shape == (len(table.joint_names["robotiq_2f85"]),)
    np.testing.assert_allclose(g["translation"].numpy(), table.records["translation"][5], rtol=1e-6)
    _, dist, _ = trimesh.proximity.closest_point(ds.mesh(g["object"]), pts.numpy().astype(float))
    assert dist.max() < 1e-5  # on the object's surface, in the grasps' frame
    assert torch.equal(ds[5][0], pts) and not torch.equal(ds[4][0], pts)  # fixed per item
    batch_pts, batch = next(iter(torch.utils.data.DataLoader(ds, batch_size=4)))
    assert batch_pts.shape == (4, 256, 3) and batch["joints"].shape[0] == 4
