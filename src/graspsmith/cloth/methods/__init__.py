"""Cloth grasp methods behind one registry.

Public API::

    from graspsmith.cloth.methods import (
        GraspMethod, GraspProposal, Observation, HeldGrip, SecondGrasp,   # base.py
        register_method, MethodOption, make_method, method_names,         # registry.py
        RandomMethod, OracleMethod, PCAMethod, GNNMethod,                 # the built-in ones
    )

Adding a method is one file: a frozen dataclass with a ``name``, ``propose(obs)`` and,
for the hanging setting, ``propose_second(obs, held)``, and one line
``register_method("name", MyMethod, "help", options=(...))``. ``cloth evaluate`` and
``cloth predict`` then offer it as ``--method name`` with its options as flags. Importing
this package registers the built-in methods, in this order: random, oracle, pca, gnn.
"""

from __future__ import annotations

from graspsmith.cloth.methods.base import (
    GraspMethod,
    GraspProposal,
    HeldGrip,
    Observation,
    SecondGrasp,
    has_second_grasp,
    method_settings,
)
from graspsmith.cloth.methods.gnn import GNNMethod
from graspsmith.cloth.methods.oracle import STRETCH_PAIRS, OracleMethod, stretch_pairs
from graspsmith.cloth.methods.pca import PCAMethod
from graspsmith.cloth.methods.random_grasp import RandomMethod, visible_vertices
from graspsmith.cloth.methods.registry import (
    MethodOption,
    MethodSpec,
    add_method_arguments,
    make_method,
    method_from_args,
    method_names,
    method_spec,
    register_method,
    unregister_method,
)

__all__ = [
    "STRETCH_PAIRS",
    "GNNMethod",
    "GraspMethod",
    "GraspProposal",
    "HeldGrip",
    "MethodOption",
    "MethodSpec",
    "Observation",
    "OracleMethod",
    "PCAMethod",
    "RandomMethod",
    "SecondGrasp",
    "add_method_arguments",
    "has_second_grasp",
    "make_method",
    "method_settings",
    "method_from_args",
    "method_names",
    "method_spec",
    "register_method",
    "stretch_pairs",
    "unregister_method",
    "visible_vertices",
]
