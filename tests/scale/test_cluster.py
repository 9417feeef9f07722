"""``rigid dataset --ray-address``: joining a Ray cluster started with ``ray start``.

The cluster is two nodes on this machine (a head and a worker node, 1 CPU each, their own
ports and temp dir), started in their own sessions so that the fixture kills exactly their
processes at the end: ``ray stop`` would kill every Ray process of the machine, another
test's local instance included. The cluster uses token authentication with a token of its
own (``RAY_AUTH_TOKEN``), as a cluster that ``ray start --head`` starts does by default once
``~/.ray/auth_token`` exists.
"""

from __future__ import annotations

import importlib.util
import json
import os
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import psutil
import pytest

pytest.importorskip("ray", reason="Ray is the optional extra graspsmith[cluster]; not installed")

from graspsmith.data import Catalog, open_dataset  # noqa: E402
from graspsmith.errors import ClusterError  # noqa: E402
from graspsmith.scale.cluster import split_address  # noqa: E402

SRC = str(Path(__file__).resolve().parents[2] / "src")
#: Seconds within which a dead --ray-address must end the command (Python start included).
DEAD_ADDRESS_LIMIT_S = 10.0


def _free_ports(n: int) -> list[int]:
    socks = [socket.socket() for _ in range(n)]
    try:
        for s in socks:
            s.bind(("", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def _session(sid: int) -> list[psutil.Process]:
    """The live (non-zombie) processes of session ``sid``."""
    out = []
    for p in psutil.process_iter():
        try:
            if os.getsid(p.pid) == sid and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except (OSError, psutil.Error):
            pass
    return out


def _kill_sessions(sids: list[int]) -> None:
    procs = [p for sid in sids for p in _session(sid)]
    for p in procs:
        try:
            p.kill()
        except psutil.Error:
            pass
    psutil.wait_procs(procs, timeout=5)


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    env["PYTHONPATH"] = SRC + os.pathsep + os.environ.get("PYTHONPATH", "")
    env["RAY_USAGE_STATS_ENABLED"] = "0"
    return {**env, **extra}


@dataclass
class RayCluster:
    address: str      # HOST:PORT of the head's GCS, as the dataset command takes it
    client_port: int  # the head's Ray Client server (ray://; only with ray[client])
    env: dict         # the environment of a driver that may join (the token)
    sessions: list    # session ids of the nodes' processes


def _ray_start(args: list[str], env: dict, sessions: list[int]) -> None:
    ray_cli = shutil.which("ray", path=str(Path(sys.executable).parent)) or "ray"
    proc = subprocess.Popen([ray_cli, "start", *args, "--disable-usage-stats"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    sessions.append(proc.pid)  # every process the node starts stays in this session
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, f"ray start {' '.join(args)} failed:\n{out[-3000:]}"


@pytest.fixture(scope="module")
def cluster():
    """A head and a worker node on this machine, 1 CPU each; every process of both is
    SIGKILLed at the end (however the tests went)."""
    tmp = tempfile.mkdtemp(prefix="gs-ray-", dir="/tmp")  # short: Ray's socket paths
    env = _env(RAY_AUTH_MODE="token", RAY_AUTH_TOKEN=secrets.token_hex(32))
    gcs, dash, agent_head, agent_worker, client, runtime_env = _free_ports(6)
    common = ["--num-cpus", "1", "--temp-dir", tmp, "--object-store-memory", str(100 * 2**20)]
    # Ray Client (ray://) only with ray[client] (grpcio), which refuses the flag otherwise;
    # its server reaches the runtime-env agent only at a port given in advance.
    client_args = (["--ray-client-server-port", str(client), "--runtime-env-agent-port",
                    str(runtime_env)] if importlib.util.find_spec("grpc") else [])
    sessions: list[int] = []
    try:
        _ray_start(["--head", "--port", str(gcs), "--include-dashboard", "false",
                    "--dashboard-port", str(dash), "--dashboard-agent-listen-port", str(agent_head),
                    *client_args, *common], env, sessions)
        _ray_start(["--address", f"127.0.0.1:{gcs}",
                    "--dashboard-agent-listen-port", str(agent_worker), *common], env, sessions)
        yield RayCluster(f"127.0.0.1:{gcs}", client, env, sessions)
    finally:
        _kill_sessions(sessions)
        shutil.rmtree(tmp, ignore_errors=True)


def _cli(args: list[str], env: dict, timeout: float = 300) -> tuple[subprocess.CompletedProcess, int]:
    """The CLI in its own session, as a user runs it: (its result, its session id)."""
    proc = subprocess.Popen([sys.executable, "-m", "graspsmith", *args], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        _kill_sessions([proc.pid])
        raise
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), proc.pid


def _job_workers(cluster: RayCluster) -> list[str]:
    """Names of the cluster's worker processes (not its daemons and agents)."""
    names = []
    for sid in cluster.sessions:
        for p in _session(sid):
            try:
                name = p.name()
            except psutil.Error:
                continue
            if name.startswith("ray::") and "Agent" not in name:
                names.append(name)
    return names


@pytest.mark.slow  # two Ray nodes (~10 s to start) and two units on them (~20 s), 2 busy cores
def test_dataset_on_a_two_node_cluster(cluster, dataset, tiny, tmp_path):
    """The tiny dataset's sphere units on the cluster: one on each node (the catalog says
    which), the exact grasps of the local reference run, and the driver leaves no process
    behind, on this machine or in the cluster."""
    _, ref = dataset
    out = tmp_path / "ON_CLUSTER"
    args = tiny.args(tmp_path, out, objects=("primitive:sphere",))
    res, driver_sid = _cli([*args, "--ray-address", cluster.address], cluster.env)
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads(res.stdout)
    assert (summary["units_computed"], summary["done"], summary["failed"]) == (2, 2, 0)
    with Catalog.open(out) as cat:
        units = cat.units()
    assert {u.status for u in units} == {"done"}
    assert {u.host for u in units} == {socket.gethostname()}
    assert len({u.ray_node for u in units}) == 2, [(u.key, u.ray_node) for u in units]
    with Catalog.open(ref) as cat:  # the reference ran on a local instance: other node ids
        assert not {u.ray_node for u in cat.units()} & {u.ray_node for u in units}
    got = tiny.grasps(open_dataset(out))
    want = tiny.grasps(open_dataset(ref).filter(object="primitive:sphere"))
    for name in ("unit", "grasp_id", "seed", "energy", "translation", "quaternion_wxyz"):
        np.testing.assert_array_equal(got[0][name], want[0][name], err_msg=name)
    np.testing.assert_array_equal(got[1], want[1])
    assert not _session(driver_sid), "the driver left processes on this machine"
    deadline = time.monotonic() + 30  # the job's workers end with their driver
    while _job_workers(cluster) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _job_workers(cluster), f"job workers left on the cluster: {_job_workers(cluster)}"


def _join(address: str, env: dict) -> subprocess.CompletedProcess:
    code = ("import ray; from graspsmith.scale.cluster import join_cluster; "
            f"join_cluster(ray, {address!r}); "
            "print(sum(n['Alive'] for n in ray.nodes()), ray.cluster_resources()['CPU'])")
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120)


@pytest.mark.slow
def test_address_forms(cluster):
    """``localhost:PORT``, and ``auto`` (here found through ``RAY_ADDRESS``), join the same
    two-node cluster."""
    port = cluster.address.rsplit(":", 1)[1]
    for address, env in ((f"localhost:{port}", cluster.env),
                         ("auto", {**cluster.env, "RAY_ADDRESS": cluster.address})):
        r = _join(address, env)
        assert r.returncode == 0, f"{address}: {r.stderr[-2000:]}"
        assert r.stdout.split() == ["2", "2.0"], (address, r.stdout)


@pytest.mark.slow
def test_ray_client_address(cluster):
    """``ray://HOST:PORT`` (the head's Ray Client server) joins where ``ray[client]`` is
    installed (driver and head share this environment), else one line names the extra."""
    r = _join(f"ray://127.0.0.1:{cluster.client_port}", cluster.env)
    if importlib.util.find_spec("grpc") is None:
        assert r.returncode == 1, r.stdout
        assert "pip install 'ray[client]'" in r.stderr.strip().splitlines()[-1]
    else:
        assert r.returncode == 0, r.stderr[-2000:]
        assert r.stdout.split()[-2:] == ["2", "2.0"]


@pytest.mark.slow
def test_a_refused_token_is_one_line(cluster):
    """A driver without the cluster's token: exit 2 and one line that says what to set, in
    seconds (Ray's own retries would take 20 s)."""
    env = {**cluster.env, "RAY_AUTH_MODE": "disabled"}
    t0 = time.monotonic()
    r = _join(cluster.address, env)
    elapsed = time.monotonic() - t0
    assert r.returncode == 1 and "ClusterError" in r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert cluster.address in line and "RAY_AUTH_MODE=token" in line
    assert elapsed < 20, f"{elapsed:.1f} s"


class _SilentListener:
    """A TCP port that accepts connections and never says anything."""

    def __enter__(self) -> int:
        self._sock = socket.create_server(("127.0.0.1", 0))
        self._sock.settimeout(0.1)
        self._conns: list[socket.socket] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._accept, daemon=True)
        self._thread.start()
        return self._sock.getsockname()[1]

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                self._conns.append(self._sock.accept()[0])
            except TimeoutError:
                pass

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        for c in self._conns:
            c.close()
        self._sock.close()


@pytest.mark.parametrize("where", ["closed port", "silent listener", "unknown host"])
def test_a_dead_address_fails_fast(where):
    """Nothing (or nothing Ray) answers: one ClusterError naming the address within the
    probe's few seconds (Ray alone retries for over 5 minutes at a closed port)."""
    import ray

    from graspsmith.scale.cluster import PROBE_TIMEOUT_S, join_cluster

    with _SilentListener() as silent:
        address = {"closed port": f"127.0.0.1:{_free_ports(1)[0]}",
                   "silent listener": f"127.0.0.1:{silent}",
                   "unknown host": "no-such-host.invalid:6379"}[where]
        t0 = time.monotonic()
        with pytest.raises(ClusterError) as err:
            join_cluster(ray, address)
        elapsed = time.monotonic() - t0
    assert str(err.value).startswith(f"--ray-address {address}: no Ray cluster answers there")
    assert elapsed < PROBE_TIMEOUT_S + 1.0, f"{elapsed:.1f} s"
    assert not ray.is_initialized()


def test_a_dead_address_is_one_line_of_the_cli(tiny, tmp_path):
    """The command itself: exit 2 and one line on stderr within 10 s, Python's start-up
    included."""
    address = f"127.0.0.1:{_free_ports(1)[0]}"
    t0 = time.monotonic()
    res, _ = _cli([*tiny.args(tmp_path, tmp_path / "D"), "--ray-address", address], _env(),
                  timeout=60)
    elapsed = time.monotonic() - t0
    assert res.returncode == 2, res.stderr[-2000:]
    (line,) = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert line.startswith(f"graspsmith: error: --ray-address {address}: no Ray cluster answers")
    assert elapsed < DEAD_ADDRESS_LIMIT_S, f"{elapsed:.1f} s"


@pytest.mark.parametrize(("address", "want"), [
    ("10.0.0.5:6379", ("10.0.0.5", 6379)), ("[::1]:6379", ("::1", 6379)),
    ("ray://head:10001", ("head", 10001)), ("ray://head", ("head", 10001)),
])
def test_split_address(address, want):
    assert split_address(address) == want


@pytest.mark.parametrize("address", ["head", "head:", "head:port", "head:70000", ":6379"])
def test_split_address_refuses(address):
    with pytest.raises(ClusterError, match="expected HOST:PORT"):
        split_address(address)


def _fake_success():
    """A unit body that reports success and writes nothing: a worker whose DATASET is its
    own local directory, not the driver's."""

    def body(unit, dataset, evaluation, generated):
        return {"ok": True, "n_grasps": unit.cfg.num_grasps, "seconds": 0.1,
                "eval_success": None, "eval_ugr": None, "host": "elsewhere", "ray_node": "0" * 56}

    return body  # a closure: Ray ships it by value, the tests need not be importable there


def test_no_address_is_a_local_instance_whatever_ray_address_says(tmp_path, monkeypatch):
    """Without --ray-address the runner starts its own instance even where ``RAY_ADDRESS``
    names a cluster (here a dead one, which ``ray.init()`` would try to join); and a unit
    whose grasps the driver cannot see is recorded failed, not done."""
    from graspsmith.scale import dataset as ds
    from graspsmith.scale.dataset_cfg import DatasetCfg

    monkeypatch.setenv("RAY_ADDRESS", f"127.0.0.1:{_free_ports(1)[0]}")
    monkeypatch.setattr(ds, "_ray_unit", _fake_success())
    cfg = DatasetCfg(objects=("primitive:box",), hands=("robotiq_2f85",), grasp_types=("precision",),
                     grasps_per_object=4, grasps_per_unit=4)
    res = ds.run_dataset(cfg, tmp_path / "D", workers=1)
    with Catalog.open(tmp_path / "D") as cat:
        (u,) = cat.units()
    assert (res.units_failed, u.status) == (1, "failed")
    assert "grasps.h5 is not in" in u.error and "shared file system" in u.error


def test_a_worker_that_cannot_see_the_dataset_says_so(tmp_path, monkeypatch):
    """The task body checks for the driver's ``run.json`` before it computes anything."""
    from types import SimpleNamespace

    import ray

    from graspsmith.process import lifetime
    from graspsmith.scale import dataset as ds
    from graspsmith.scale.dataset_cfg import DatasetCfg

    monkeypatch.setattr(lifetime, "die_with_parent", lambda pid: None)
    monkeypatch.setattr(ray, "get_runtime_context",
                        lambda: SimpleNamespace(get_node_id=lambda: "ab" * 28))
    (unit,) = DatasetCfg(objects=("primitive:box",), hands=("robotiq_2f85",),
                         grasps_per_object=4).units()
    res = ds._ray_unit(unit, str(tmp_path / "not-mounted-here"), None, False)
    assert res["ok"] is False and res["host"] == socket.gethostname()
    assert "not visible on node" in res["error"] and "same path" in res["error"]
    assert not (tmp_path / "not-mounted-here").exists()  # nothing written to a local copy


def test_catalog_gains_the_node_columns(tmp_path):
    """A catalog written before ``host``/``ray_node`` existed reads them as NULL, and the
    driver (``create=True``) adds them."""
    import sqlite3

    with sqlite3.connect(tmp_path / "catalog.sqlite") as c:
        c.execute("CREATE TABLE units (key TEXT PRIMARY KEY, object TEXT NOT NULL, hand TEXT NOT "
                  "NULL, grasp_type TEXT NOT NULL, chunk INTEGER NOT NULL, seed INTEGER NOT NULL, "
                  "num_grasps INTEGER NOT NULL, status TEXT NOT NULL DEFAULT 'pending', attempts "
                  "INTEGER NOT NULL DEFAULT 0, error TEXT, run_dir TEXT NOT NULL, n_grasps INTEGER, "
                  "seconds REAL, eval_success REAL, eval_ugr REAL)")
        c.execute("INSERT INTO units (key, object, hand, grasp_type, chunk, seed, num_grasps, "
                  "run_dir) VALUES ('k', 'primitive:box', 'allegro', 'power', 0, 0, 4, 'units/k')")
    with Catalog.open(tmp_path) as cat:
        (u,) = cat.units()
        assert (u.key, u.host, u.ray_node) == ("k", None, None)
    with Catalog.open(tmp_path, create=True) as cat:
        cat.mark_done("k", 4, 1.0, host="node-a", ray_node="ff" * 28)
        cat.mark_done("k", 4, None)  # an evaluation-only pass that does not say: kept
        (u,) = cat.units()
    assert (u.status, u.host, u.ray_node) == ("done", "node-a", "ff" * 28)


def test_a_resolver_that_does_not_answer_costs_only_the_timeout(monkeypatch):
    """Name lookup has no socket timeout: the probe bounds it itself."""
    from graspsmith.scale import cluster

    def slow_lookup(*args, **kwargs):
        time.sleep(3.0)
        raise socket.gaierror("too late")

    monkeypatch.setattr(cluster.socket, "getaddrinfo", slow_lookup)
    t0 = time.monotonic()
    with pytest.raises(TimeoutError):
        cluster.probe_grpc("slow-resolver.invalid", 6379, timeout=0.3)
    assert time.monotonic() - t0 < 1.5
