"""Training the GNN estimator on simulated samples (``graspsmith cloth train``).

Data: the ``sample_*.h5`` files of ``cloth simulate`` of one cloth type and one state kind:
crumpled states on the table, or hanging ones (``--state hanging``: the competition's second
grasp, labelled by :func:`~graspsmith.cloth.estimate.graph.hanging_vertex_labels`; the model
records the state kind it was trained on). Each becomes one graph
(:mod:`~graspsmith.cloth.estimate.graph`, the configured input mode) with per-node labels; a sample that gives no graph (e.g. the camera saw none of the cloth) is
skipped and listed in ``train.json``. With no separate validation directory a seeded ``val_fraction`` of
the files is held out; the split is recorded.

Loss per batch of graphs: class-weighted cross-entropy of the group (weights: inverse class
frequency of the training nodes, normalised to mean 1 and capped at ``max_class_weight``)
+ ``w_score`` x MSE of the score + ``w_direction`` x mean over feasible nodes of
``1 - (d_hat . t)^2`` (the closing axis has no sign).

Output directory (resumable; ``run.json`` guards the configuration and input files):
``checkpoint.pt`` (every ``checkpoint_every`` epochs: weights, optimiser, history, RNG
state), ``model.pt`` (the epoch with the lowest validation loss, :func:`~.gnn.save_model`),
``history.json``, ``loss.png``, ``train.json`` (configuration, split, timings).
Training graphs are augmented (``augment``) by a random rotation about the vertical axis
and a random mirror of x; validation graphs never are. Deterministic for a seed (CPU).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from graspsmith.cloth.estimate.graph import GROUPS, INPUT_MODES, N_FEATURES, N_FEATURES_BY_MODE
from graspsmith.errors import (
    ConfigError,
    EstimateInputError,
    NonFiniteError,
    ShapeError,
    StoreError,
)

log = logging.getLogger(__name__)
RUN_KIND = "cloth.train"
#: Epochs when none are given: those of the published models (``docs/results.md``: mesh 80,
#: point cloud 50, where the validation loss had flattened).
DEFAULT_EPOCHS: dict[str, int] = {"mesh": 80, "pointcloud": 50}


@dataclass(frozen=True)
class TrainCfg:
    """Training settings.

    Attributes:
        input_mode: ``"mesh"`` or ``"pointcloud"``.
        epochs: passes over the training graphs [-] (None: :data:`DEFAULT_EPOCHS` of the
            input mode).
        lr: Adam learning rate [-].
        weight_decay: Adam weight decay [-].
        batch_graphs: graphs per optimiser step [-].
        hidden, layers: network shape.
        seed: seed of initialisation, split and shuffling.
        val_fraction: held out from ``--data`` when no ``--val`` is given [-].
        k_graph, max_nodes: point-cloud graph settings.
        w_score, w_direction: loss weights [-].
        max_class_weight: cap of the group class weights [-].
        class_weight_power: exponent ``a`` of the group class weights, ``(1 / frequency)^a``
            before normalising and capping [-]: 1 (the published models) weighs a class
            by its inverse frequency, 0.5 by its square root (the shipped camera and
            T-shirt models), 0 not at all. With ``a = 1`` the key-cluster classes outweigh
            G_none about 30 to 1 on T-shirts, and the network calls the whole border band
            key (``docs/results.md``, "Full-size T-shirt models").
        checkpoint_every: epochs between checkpoints [-].
        augment: rotate each training graph about the vertical by a random yaw and mirror it
            with probability 1/2 (positions, normals and closing axes together): a cloth on
            a table poses the same problem in any orientation.
    """

    input_mode: str = "mesh"
    epochs: int | None = None
    lr: float = 3e-3
    weight_decay: float = 1e-5
    batch_graphs: int = 8
    hidden: int = 64
    layers: int = 4
    seed: int = 0
    val_fraction: float = 0.1
    k_graph: int = 8
    max_nodes: int = 2048
    w_score: float = 5.0
    w_direction: float = 1.0
    max_class_weight: float = 50.0
    class_weight_power: float = 1.0
    checkpoint_every: int = 5
    augment: bool = True

    def __post_init__(self) -> None:
        if self.input_mode not in INPUT_MODES:
            raise ConfigError(f"TrainCfg.input_mode must be one of {INPUT_MODES}, got {self.input_mode!r}")
        if self.epochs is None:
            object.__setattr__(self, "epochs", DEFAULT_EPOCHS[self.input_mode])
        for name in ("epochs", "batch_graphs", "hidden", "layers", "k_graph", "max_nodes",
                     "checkpoint_every"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ConfigError(f"TrainCfg.{name} must be an int >= 1, got {v!r}")
        if not (self.lr > 0 and self.weight_decay >= 0 and 0 <= self.val_fraction < 1):
            raise ConfigError(f"TrainCfg: lr > 0, weight_decay >= 0, 0 <= val_fraction < 1; got {self!r}")
        if not (int(self.seed) == self.seed and self.seed >= 0):
            raise ConfigError(f"TrainCfg.seed must be an int >= 0, got {self.seed!r}")
        p = self.class_weight_power
        if not (isinstance(p, (int, float)) and not isinstance(p, bool) and np.isfinite(p) and 0 <= p <= 2):
            raise ConfigError(f"TrainCfg.class_weight_power must be in [0, 2], got {self.class_weight_power!r}")


@dataclass(frozen=True)
class TrainResult:
    """Outcome of :func:`train`.

    Attributes:
        out: the output directory; model: its ``model.pt``.
        history: per epoch ``{"epoch", "train_loss", "val_loss", "seconds"}``.
        best_epoch: epoch of ``model.pt``.
        resumed_from: epoch the run resumed after (0: fresh).
        data_seconds: time to build graphs and labels [s]; train_seconds: training [s].
    """

    out: Path
    model: Path
    history: list
    best_epoch: int
    resumed_from: int
    data_seconds: float
    train_seconds: float


def sample_state_kind(sample) -> str:
    """``"hanging"`` or ``"crumpled"``: the sample's ``state_kind``, else its state's
    ``info["state"]`` (as the evaluator reads it)."""
    from graspsmith.cloth.evaluate.hanging import SETTING_HANGING, is_hanging

    return SETTING_HANGING if is_hanging(sample.state, getattr(sample, "state_kind", "") or "") else "crumpled"


def sample_to_graph(path: Path, cfg: TrainCfg, sample=None):
    """One sample file -> (torch_geometric ``Data`` with x, edge_index, y_group, y_score,
    y_dir, y_mask; cloth type; state kind, ``"crumpled"`` or ``"hanging"``)."""
    import torch
    from torch_geometric.data import Data

    from graspsmith.cloth.estimate.graph import (
        cloud_graph,
        hanging_vertex_labels,
        mesh_graph,
        vertex_labels,
    )
    from graspsmith.cloth.sample_format import read_sample

    s = sample if sample is not None else read_sample(path)
    st = s.state
    kind = sample_state_kind(s)
    if kind == "hanging":
        lab = hanging_vertex_labels(st, camera_position=s.point_cloud.camera.position)
    else:
        sc = s.scores.get("up", {}).get("score") if s.scores else None
        lab = vertex_labels(st, scores=sc)
    if cfg.input_mode == "mesh":
        g = mesh_graph(st.vertices, st.asset.faces)
    else:
        pc = s.point_cloud
        g = cloud_graph(pc.points, pc.vertex_index, pc.camera.position, k_graph=cfg.k_graph,
                        max_nodes=cfg.max_nodes, seed=cfg.seed)
    vid = g.vertex_ids
    data = Data(x=torch.from_numpy(g.features), edge_index=torch.from_numpy(g.edge_index),
                y_group=torch.from_numpy(lab.group[vid]), y_score=torch.from_numpy(lab.score[vid]),
                y_dir=torch.from_numpy(lab.direction[vid]), y_mask=torch.from_numpy(lab.direction_mask[vid]))
    return data, st.asset.cloth_type, kind


def _files(d: str | Path) -> list[Path]:
    from graspsmith.cloth.evaluate.samples import list_sample_files

    return list_sample_files(d)


def augment_graph(g, rng: np.random.Generator):
    """A copy of graph ``g`` rotated about z by a random yaw and mirrored in x with
    probability 1/2 (features (x, y, z, n_x, n_y, n_z), a point cloud's border offset
    (features 7-9) and closing axes ``y_dir``)."""
    import torch

    t = float(rng.uniform(0.0, 2.0 * np.pi))
    c, s = np.cos(t), np.sin(t)
    m = -1.0 if rng.random() < 0.5 else 1.0
    R = torch.tensor([[c * m, -s, 0.0], [s * m, c, 0.0], [0.0, 0.0, 1.0]], dtype=torch.float32)
    # R = Rz(t) @ diag(m, 1, 1): row-vector form p' = p @ R.T
    h = g.clone()
    parts = [g.x[:, :3] @ R.T, g.x[:, 3:6] @ R.T, g.x[:, 6:7]]
    if g.x.shape[1] > N_FEATURES:  # point cloud: the border offset is a vector too
        parts += [g.x[:, 7:10] @ R.T, g.x[:, 10:]]
    h.x = torch.cat(parts, dim=1)
    h.y_dir = g.y_dir @ R.T
    return h


def _loss(net, batch, class_w, cfg: TrainCfg):
    import torch
    import torch.nn.functional as F

    logits, score, d = net(batch.x, batch.edge_index)
    ce = F.cross_entropy(logits, batch.y_group, weight=class_w)
    mse = F.mse_loss(score, batch.y_score)
    m = batch.y_mask
    if bool(m.any()):
        dn = F.normalize(d[m], dim=-1)
        dirl = (1.0 - (dn * batch.y_dir[m]).sum(-1) ** 2).mean()
    else:
        dirl = torch.zeros(())
    return ce + cfg.w_score * mse + cfg.w_direction * dirl


def plot_history(history: list, path: Path) -> None:
    """Loss curves (train, validation) per epoch as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from graspsmith.data.atomic import atomic_path

    ep = [h["epoch"] for h in history]
    fig, ax = plt.subplots(figsize=(5, 3.2), dpi=110)
    ax.plot(ep, [h["train_loss"] for h in history], label="train")
    if any(h["val_loss"] is not None for h in history):
        ax.plot(ep, [np.nan if h["val_loss"] is None else h["val_loss"] for h in history], label="validation")
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss")
    ax.set_yscale("log")
    ax.legend()
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def _split(data: str | Path, val: str | Path | None, cfg: TrainCfg,
           samples: tuple[list, list] | None) -> tuple[list, list, dict]:
    """Training and validation items ``(path, in-memory sample or None)`` and the ``inputs``
    record of ``run.json`` (file names and sizes, or the in-memory samples' seeds)."""
    if samples is not None:
        tr_items = [(Path(f"memory/{i}"), s) for i, s in enumerate(samples[0])]
        va_items = [(Path(f"memory/val{i}"), s) for i, s in enumerate(samples[1])]
        return tr_items, va_items, {"train": [f"{s.seed}:{s.sample_index}" for s in samples[0]],
                                    "val": [f"{s.seed}:{s.sample_index}" for s in samples[1]]}
    files = _files(data)
    if val is not None:
        tr_files, va_files = files, _files(val)
    else:
        perm = np.random.default_rng(cfg.seed).permutation(len(files))
        n_val = int(round(cfg.val_fraction * len(files))) if len(files) > 1 else 0
        va_files = [files[i] for i in sorted(perm[:n_val])]
        tr_files = [files[i] for i in sorted(perm[n_val:])]
    inputs = {"train": [[str(p), p.stat().st_size] for p in tr_files],
              "val": [[str(p), p.stat().st_size] for p in va_files]}
    return [(p, None) for p in tr_files], [(p, None) for p in va_files], inputs


def _graphs(items: list, cfg: TrainCfg, skipped: list[dict]) -> tuple[list, set]:
    """The labelled graphs of ``items`` and their ``(cloth type, state kind)`` pairs; a
    sample that gives no graph (e.g. the camera saw none of the cloth) is appended to
    ``skipped``."""
    graphs, types = [], set()
    for p, s in items:
        try:
            d, ct, kind = sample_to_graph(p, cfg, s)
        except (EstimateInputError, ShapeError, NonFiniteError) as exc:
            log.warning("sample %s skipped: %s", p, exc)
            skipped.append({"sample": str(p), "reason": f"{type(exc).__name__}: {exc}"})
            continue
        graphs.append(d)
        types.add((ct, kind))
    return graphs, types


def class_weights(graphs: list, n_groups: int, max_weight: float, power: float = 1.0):
    """(G,) float32 tensor: inverse class frequency of the training nodes to the ``power``,
    normalised to mean 1 over the classes present, capped at ``max_weight`` (absent classes 0)."""
    import torch

    counts = np.bincount(torch.cat([g.y_group for g in graphs]).numpy(), minlength=n_groups).astype(float)
    w = np.where(counts > 0, (counts.sum() / np.maximum(counts, 1) / n_groups) ** power, 0.0)
    w = np.minimum(w / w[w > 0].mean(), max_weight)
    return torch.tensor(w, dtype=torch.float32)


@dataclass
class _Progress:
    """What a training run carries from epoch to epoch (and in ``checkpoint.pt``)."""

    history: list
    best_val: float = float("inf")
    best_epoch: int = 0
    best_state: dict | None = None
    epoch: int = 0


def _save_checkpoint(path: Path, net, opt, prog: _Progress) -> None:
    import torch

    from graspsmith.data.atomic import atomic_path

    with atomic_path(path) as tmp:
        torch.save({"epoch": prog.epoch, "state_dict": net.state_dict(),
                    "optimizer": opt.state_dict(), "history": prog.history,
                    "best_val": prog.best_val, "best_epoch": prog.best_epoch,
                    "best_state": prog.best_state, "torch_rng": torch.get_rng_state()}, tmp)


def _load_checkpoint(path: Path, net, opt) -> _Progress:
    import torch

    c = torch.load(path, map_location="cpu", weights_only=True)
    net.load_state_dict(c["state_dict"])
    opt.load_state_dict(c["optimizer"])
    torch.set_rng_state(c["torch_rng"])
    return _Progress(history=list(c["history"]), best_val=float(c["best_val"]),
                     best_epoch=int(c["best_epoch"]), best_state=c["best_state"],
                     epoch=int(c["epoch"]))


def _mean_loss(net, graphs: list, class_w, cfg: TrainCfg) -> float | None:
    """Mean loss per graph, one graph at a time, in eval mode (None without graphs)."""
    import torch
    from torch_geometric.data import Batch

    if not graphs:
        return None
    net.eval()
    with torch.no_grad():
        tot = sum(float(_loss(net, Batch.from_data_list([g]), class_w, cfg)) for g in graphs)
    return tot / len(graphs)


def _train_epoch(net, opt, graphs: list, class_w, cfg: TrainCfg, epoch: int) -> float:
    """One pass over the training graphs in a seeded order, augmented; the mean batch loss."""
    from torch_geometric.data import Batch

    net.train()
    order = np.random.default_rng([cfg.seed, epoch]).permutation(len(graphs))
    tot, nb = 0.0, 0
    aug_rng = np.random.default_rng([cfg.seed, epoch, 1])
    for i in range(0, len(order), cfg.batch_graphs):
        batch_graphs = [graphs[j] for j in order[i:i + cfg.batch_graphs]]
        if cfg.augment:
            batch_graphs = [augment_graph(g, aug_rng) for g in batch_graphs]
        batch = Batch.from_data_list(batch_graphs)
        opt.zero_grad()
        loss = _loss(net, batch, class_w, cfg)
        loss.backward()
        opt.step()
        tot += float(loss.detach())
        nb += 1
    return tot / max(nb, 1)


def train(data: str | Path, out: str | Path, cfg: TrainCfg, val: str | Path | None = None,
          progress: Callable[[Iterator], Iterator] | None = None,
          samples: tuple[list, list] | None = None) -> TrainResult:
    """Train a model (module docstring).

    Args:
        data: directory of training samples.
        out: output directory (resumable).
        cfg: settings.
        val: directory of validation samples (None: split ``data``).
        progress: wrapper of the epoch iterator (e.g. ``tqdm``); it may expose
            ``set_postfix``.
        samples: in-memory ``(train, val)`` lists of :class:`ClothSample` instead of files
            (tests); ``data``/``val`` are then only recorded.
    Raises:
        StoreError: no samples, mixed cloth types or state kinds; ResumeConflictError: ``out`` holds a run
            with another configuration or other input files.
    """
    import torch

    from graspsmith.cloth.estimate.gnn import GNNCfg, build_network, save_model
    from graspsmith.data.atomic import atomic_write_json, prepare_run_dir

    t_data = time.perf_counter()
    tr_items, va_items, inputs = _split(data, val, cfg, samples)
    if not tr_items:
        raise StoreError(f"no training samples in {str(data)!r}")
    # more epochs with the same settings resume the run
    # (class_weight_power at its default is left out, so runs made before it existed resume)
    run_cfg = {"train_cfg": {k: v for k, v in asdict(cfg).items() if k != "epochs" and not (
        k == "class_weight_power" and v == 1.0)}}
    out_path, resumed = prepare_run_dir(out, run_cfg, RUN_KIND, inputs=inputs)
    skipped: list[dict] = []
    tr, t_types = _graphs(tr_items, cfg, skipped)
    va, v_types = _graphs(va_items, cfg, skipped)
    if not tr:
        raise StoreError(f"no usable training sample in {str(data)!r} ({len(skipped)} skipped; "
                         f"first: {skipped[0]['reason'] if skipped else '-'})")
    types = t_types | v_types
    if len({ct for ct, _ in types}) != 1:
        raise StoreError(f"training samples must be of one cloth type, got {sorted({ct for ct, _ in types})}")
    if len(types) != 1:
        raise StoreError(f"training samples must be of one state kind (crumpled or hanging: one "
                         f"model per setting), got {sorted(k for _, k in types)}")
    cloth_type, state_kind = types.pop()
    data_seconds = time.perf_counter() - t_data

    n_groups = len(GROUPS[cloth_type])
    class_w = class_weights(tr, n_groups, cfg.max_class_weight, cfg.class_weight_power)
    torch.manual_seed(cfg.seed)
    gcfg = GNNCfg(hidden=cfg.hidden, layers=cfg.layers, n_groups=n_groups,
                  n_features=N_FEATURES_BY_MODE[cfg.input_mode])
    net = build_network(gcfg)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    ck = out_path / "checkpoint.pt"
    prog = _load_checkpoint(ck, net, opt) if resumed and ck.is_file() else _Progress(history=[])
    resumed_from = prog.epoch

    t_train = time.perf_counter()
    assert cfg.epochs is not None  # set in TrainCfg.__post_init__
    epochs: Iterator[int] = iter(range(prog.epoch, cfg.epochs))
    if progress is not None:
        epochs = progress(epochs)
    for epoch in epochs:
        t0 = time.perf_counter()
        tl = _train_epoch(net, opt, tr, class_w, cfg, epoch)
        vl = _mean_loss(net, va, class_w, cfg)
        crit = vl if vl is not None else tl
        if crit < prog.best_val:
            prog.best_val, prog.best_epoch = crit, epoch + 1
            prog.best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
        prog.history.append({"epoch": epoch + 1, "train_loss": tl, "val_loss": vl,
                             "seconds": time.perf_counter() - t0})
        prog.epoch = epoch + 1
        if hasattr(epochs, "set_postfix"):
            epochs.set_postfix(train=f"{tl:.4f}", val="-" if vl is None else f"{vl:.4f}")
        if (epoch + 1) % cfg.checkpoint_every == 0 or epoch + 1 == cfg.epochs:
            _save_checkpoint(ck, net, opt, prog)
    train_seconds = time.perf_counter() - t_train
    if prog.best_state is not None:
        net.load_state_dict(prog.best_state)
    model = save_model(out_path / "model.pt", net, gcfg, cloth_type=cloth_type,
                       input_mode=cfg.input_mode, state_kind=state_kind,
                       graph_cfg={"k_graph": cfg.k_graph, "max_nodes": cfg.max_nodes},
                       train_cfg=asdict(cfg), history=prog.history)
    atomic_write_json(out_path / "history.json", prog.history)
    atomic_write_json(out_path / "train.json", {
        "config": asdict(cfg), "cloth_type": cloth_type, "state_kind": state_kind, "data": str(data),
        "val": None if val is None else str(val), "split": inputs,
        "n_train": len(tr), "n_val": len(va), "skipped": skipped, "best_epoch": prog.best_epoch,
        "best_val_loss": prog.best_val if va else None,
        "data_seconds": data_seconds, "train_seconds_this_call": train_seconds,
        "resumed_from_epoch": resumed_from,
    })
    try:
        plot_history(prog.history, out_path / "loss.png")
    except ImportError as exc:
        log.warning("no loss plot: %s", exc)
    return TrainResult(out=out_path, model=model, history=prog.history,
                       best_epoch=prog.best_epoch, resumed_from=resumed_from,
                       data_seconds=data_seconds, train_seconds=train_seconds)


__all__ = ["DEFAULT_EPOCHS", "RUN_KIND", "TrainCfg", "TrainResult", "augment_graph", "class_weights",
           "plot_history", "sample_state_kind", "sample_to_graph", "train"]
