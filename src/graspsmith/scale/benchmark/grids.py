"""The benchmark grids of the paper tables, as frozen data: each a set of ``rigid dataset`` runs.

A grid is one or more datasets; each dataset is one ``graspsmith rigid dataset ... --evaluate``
invocation (resumable, on Ray), written to ``ROOT/<dataset name>``. The object lists are files
under ``benchmarks/grids/`` (paths relative to the repository root, the runner's working
directory), derived from ``docs/objects.md``'s rule:

* ``paper_objects.txt``: the 62 selected objects;
* ``small_objects.txt``: every third of them (21), the small grid's objects;
* ``small7_objects.txt``: every third of the small list (7), the types and ablation grids;
* ``small_rest_objects.txt``: the other 14 of the small list (with small7: all 21);
* ``seeds_objects.txt``: every seventh of the small list (3), the seed-efficiency grid.

Grids: ``power`` (Table 1), ``types`` (Table 2: precision and pinch), ``ablation`` (Table 3:
plain MALA, DexGraspNet energy, TDG energy; the GraspQP + MALA* row is the power grid's units
on the same objects), ``budget`` (Table 1b: the hands below the paper at 7000 steps against
the power grid's 1500 on the same 7 objects, and Allegro, whose gap closed there, on the
other 14 as well), ``ablation7000`` (Table 3b: Allegro's plain-MALA and DexGraspNet rows at
7000 steps; the GraspQP + MALA* row is the budget grid's units), ``seeds`` (Table 4: 512 seeds per set, GraspQP against DexGraspNet
energy, read as nested prefixes) and ``paper`` (the paper-scale grid, never run here: only its
projected cost is reported).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from graspsmith.errors import ConfigError

#: The hands of the GraspQP paper's Table 1, in its order.
PAPER_HANDS = ("allegro", "shadow", "robotiq_3f", "robotiq_2f140", "ability")
#: The power grid's hands: the paper's five plus LEAP and the 2F-85 (the coordinator's order).
POWER_HANDS = ("allegro", "shadow", "ability", "robotiq_2f140", "robotiq_3f", "leap", "robotiq_2f85")
#: Hands of the precision / pinch grid: every bundled hand whose spec lists both types
#: (tests/benchmarks checks this against the specs).
TYPES_HANDS = ("allegro", "shadow", "leap", "ability", "robotiq_3f", "robotiq_2f85", "robotiq_2f140")
#: Hands of the ablation and seed grids (the paper's two dexterous hands).
ABLATION_HANDS = ("allegro", "shadow")
#: Hands of the budget grid: those whose strict UGR on the power grid (1500 steps) fell below
#: the paper's, run again at the CLI's default 7000 steps on the same 7 objects, to separate
#: the optimisation budget from the rest of the shortfall.
BUDGET_HANDS = ("allegro", "robotiq_3f", "robotiq_2f140")
#: The budget grid's hand run on all 21 of the small grid's objects at 7000 steps: the one
#: whose UGR reached the paper's interval on the 7 (Table 1b), measured over the breadth.
BUDGET21_HANDS = ("allegro",)
#: Nested seed prefixes of the seed-efficiency curve.
SEED_PREFIXES = (32, 64, 128, 256, 512)

PROTOCOLS = "graspqp,dexgraspbench"
#: Grasps per (object, hand, grasp type) of the small grids (power, types, ablation), each one
#: batch, one unit: the budget the power grid is computed with on the 2 cores here.
SMALL_GRASPS = 8
SMALL_OBJECTS = "benchmarks/grids/small_objects.txt"
SMALL7_OBJECTS = "benchmarks/grids/small7_objects.txt"
SMALL_REST_OBJECTS = "benchmarks/grids/small_rest_objects.txt"
SEEDS_OBJECTS = "benchmarks/grids/seeds_objects.txt"
PAPER_OBJECTS = "benchmarks/grids/paper_objects.txt"


@dataclass(frozen=True)
class DatasetRun:
    """One ``rigid dataset`` invocation of a grid.

    Attributes:
        name: the dataset's directory name under the benchmark root (``ROOT/<name>``).
        label: the row label in the tables (e.g. ``GraspQP + MALA``).
        args: the ``rigid dataset`` arguments except ``--out`` (and ``--ray-address``).
    """

    name: str
    label: str
    args: tuple[str, ...]

    def __post_init__(self) -> None:
        if not self.name or "/" in self.name:
            raise ConfigError(f"a dataset name must be a plain directory name, got {self.name!r}")
        if "--out" in self.args:
            raise ConfigError(f"dataset {self.name!r}: --out is set by the runner, got args {self.args}")

    def command(self, root: str, ray_address: str | None = None) -> list[str]:
        """The full command line (argv) writing the dataset to ``root/<name>``."""
        cmd = ["python3", "-m", "graspsmith", "rigid", "dataset", *self.args, "--out", f"{root}/{self.name}"]
        if ray_address is not None:
            cmd += ["--ray-address", ray_address]
        return cmd

    def arg(self, flag: str) -> str | None:
        """The value after ``flag`` in :attr:`args` (None when absent)."""
        return self.args[self.args.index(flag) + 1] if flag in self.args else None


@dataclass(frozen=True)
class Grid:
    """A named grid: its datasets, what it is for, and whether it runs here at all.

    Attributes:
        name: ``power``, ``types``, ``ablation``, ``seeds`` or ``paper``.
        purpose: one line for the tables and ``--dry-run``.
        datasets: the invocations.
        runnable: False for the paper-scale grid (only its projected cost is reported).
    """

    name: str
    purpose: str
    datasets: tuple[DatasetRun, ...]
    runnable: bool = True


def _common(objects: str, hands: tuple[str, ...], types: str, grasps: int, steps: int,
            per_unit: int | None = None, batch: int | None = None, extra: tuple[str, ...] = ()) -> tuple[str, ...]:
    return ("--objects", objects, "--hands", ",".join(hands), "--grasp-types", types,
            "--grasps-per-object", str(grasps), "--grasps-per-unit", str(per_unit or grasps),
            "--batch-size", str(batch or grasps), "--steps", str(steps), "--seed", "0", *extra,
            "--evaluate", "--protocols", PROTOCOLS)


GRIDS: dict[str, Grid] = {g.name: g for g in (
    Grid("power", "Table 1: power grasps, every hand, the small grid's 21 objects", (
        DatasetRun("power", "GraspQP + MALA*", _common(SMALL_OBJECTS, POWER_HANDS, "power", SMALL_GRASPS, 1500)),)),
    Grid("types", "Table 2: precision and pinch grasps, 7 objects", (
        DatasetRun("types", "GraspQP + MALA*",
                   _common(SMALL7_OBJECTS, TYPES_HANDS, "precision,pinch", SMALL_GRASPS, 1500)),)),
    Grid("ablation", "Table 3: energy and sampler ablations at the same budget, Allegro and Shadow, 7 objects", (
        DatasetRun("ablation_mala", "GraspQP + MALA",
                   _common(SMALL7_OBJECTS, ABLATION_HANDS, "power", SMALL_GRASPS, 1500, extra=("--optimizer", "mala"))),
        DatasetRun("ablation_dexgraspnet", "DexGraspNet + MALA*",
                   _common(SMALL7_OBJECTS, ABLATION_HANDS, "power", SMALL_GRASPS, 1500, extra=("--energy", "dexgraspnet"))),
        DatasetRun("ablation_tdg", "TDG + MALA*",
                   _common(SMALL7_OBJECTS, ABLATION_HANDS, "power", SMALL_GRASPS, 1500, extra=("--energy", "tdg"))))),
    Grid("budget", "Table 1b: the optimisation budget: the hands below the paper at 7000 steps, 7 objects", (
        DatasetRun("budget_7000", "GraspQP + MALA*, 7000 steps",
                   _common(SMALL7_OBJECTS, BUDGET_HANDS, "power", SMALL_GRASPS, 7000)),
        DatasetRun("budget_7000_rest", "GraspQP + MALA*, 7000 steps",
                   _common(SMALL_REST_OBJECTS, BUDGET21_HANDS, "power", SMALL_GRASPS, 7000)))),
    Grid("ablation7000", "Table 3b: the sampler and energy ablations of Allegro at 7000 steps, 7 objects", (
        DatasetRun("ablation7000_mala", "GraspQP + MALA, 7000 steps",
                   _common(SMALL7_OBJECTS, BUDGET21_HANDS, "power", SMALL_GRASPS, 7000, extra=("--optimizer", "mala"))),
        DatasetRun("ablation7000_dexgraspnet", "DexGraspNet + MALA*, 7000 steps",
                   _common(SMALL7_OBJECTS, BUDGET21_HANDS, "power", SMALL_GRASPS, 7000,
                           extra=("--energy", "dexgraspnet"))))),
    Grid("seeds", "Table 4: unique successes against seeds (32..512), Allegro and Shadow, 3 objects", (
        DatasetRun("seeds_graspqp", "GraspQP",
                   _common(SEEDS_OBJECTS, ABLATION_HANDS, "power", 512, 1500, per_unit=64, batch=16)),
        DatasetRun("seeds_dexgraspnet", "DexGraspNet",
                   _common(SEEDS_OBJECTS, ABLATION_HANDS, "power", 512, 1500, per_unit=64, batch=16,
                           extra=("--energy", "dexgraspnet"))))),
    Grid("paper", "the paper-scale grid: 62 objects x every hand x 3 types x 32 grasps x 7000 steps", (
        DatasetRun("paper", "GraspQP + MALA*",
                   _common(PAPER_OBJECTS, POWER_HANDS, "power,precision,pinch", 32, 7000, batch=32)),),
         runnable=False),
)}


def read_object_list(path: str | Path) -> list[str]:
    """The object specs of a list file (``#`` comments and blank lines skipped), as
    ``rigid dataset --objects`` reads them."""
    out = []
    for line in Path(path).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            out.append(line)
    return out


def config_differences(run: DatasetRun, config: dict, repo: str | Path = ".") -> list[str]:
    """What the dataset configuration ``config`` (its ``run.json``) has that ``run``'s command
    would not make: ``["grasps_per_object: 8 (command: 16)", ...]``; empty when they agree.

    Compares the objects, hands, grasp types, grasps per object and unit, batch size, steps,
    seed, force-closure energy, optimizer and protocols (what the grids vary).
    """
    a = run.arg
    objects = Path(repo) / (a("--objects") or "")
    expected = {
        "objects": read_object_list(objects) if objects.is_file() else None,
        "hands": (a("--hands") or "").split(","),
        "grasp_types": (a("--grasp-types") or "power").split(","),
        "grasps_per_object": int(a("--grasps-per-object") or 32),
        "grasps_per_unit": int(a("--grasps-per-unit") or 32),
        "batch_size": int(a("--batch-size") or 32),
        "n_steps": int(a("--steps") or 7000),
        "seed": int(a("--seed") or 0),
        "energy": a("--energy") or "graspqp",
        "adaptive_temperature": (a("--optimizer") or "mala_star") != "mala",
        "protocols": (a("--protocols") or "graspqp").split(","),
    }
    base = config.get("base", {})
    got = {
        "objects": config.get("objects"), "hands": config.get("hands"),
        "grasp_types": config.get("grasp_types"), "grasps_per_object": config.get("grasps_per_object"),
        "grasps_per_unit": config.get("grasps_per_unit"), "batch_size": base.get("batch_size"),
        "n_steps": base.get("mala", {}).get("n_steps"), "seed": base.get("seed"),
        "energy": base.get("energy", {}).get("force_closure", {}).get("variant"),
        "adaptive_temperature": base.get("mala", {}).get("adaptive_temperature"),
        "protocols": [p.get("name") for p in config.get("evaluation", {}).get("protocols", [])],
    }
    return [f"{k}: {got[k]} (command: {v})" for k, v in expected.items() if v is not None and got[k] != v]


def select_grids(names: str) -> list[Grid]:
    """``--grids``: comma-separated grid names (or ``all``) -> the grids, in the given order.

    Raises:
        ConfigError: an unknown or repeated name.
    """
    parts = [n.strip() for n in names.split(",") if n.strip()]
    if parts == ["all"]:
        return list(GRIDS.values())
    bad = [n for n in parts if n not in GRIDS]
    if not parts or bad or len(set(parts)) != len(parts):
        raise ConfigError(f"--grids must name some of {sorted(GRIDS)} (or 'all') once each, got {names!r}")
    return [GRIDS[n] for n in parts]


def steps_of(run: DatasetRun) -> int:
    """MALA steps per batch of a dataset run (the CLI's default 7000 when not given)."""
    return int(run.arg("--steps") or 7000)


__all__ = ["ABLATION_HANDS", "BUDGET21_HANDS", "BUDGET_HANDS", "GRIDS", "PAPER_HANDS", "POWER_HANDS", "SEED_PREFIXES", "TYPES_HANDS",
           "SMALL_GRASPS", "DatasetRun", "Grid", "config_differences", "read_object_list",
           "select_grids", "steps_of"]
