"""The cloth grasp methods by name: one registration line per method, the CLI's choices and
flags come from here.

A method file ends with::

    register_method("pca", PCAMethod, "PCA sharp points on the camera's point cloud",
                    options=(MethodOption("--threshold", "threshold", float, "..."),))

``cloth evaluate`` and ``cloth predict`` offer every registered name as ``--method``, add
each method's options as flags (help grouped per method), refuse an option given for
another method (one line), and build the method by calling its factory with the options
that were given (the rest keep the factory's defaults) plus the context values it asks for
(``context=("cloth_type", "state_kind")``: the cloth type of the data and whether it
hangs, for a method that picks a model per cloth type and setting). A method registered from outside the package appears the same way.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from graspsmith.errors import ConfigError

#: Context values a factory may ask for (``MethodSpec.context``).
CONTEXT_KEYS = ("cloth_type", "state_kind")


@dataclass(frozen=True)
class MethodOption:
    """One command-line option of a method.

    Attributes:
        flag: the flag (``"--threshold"``); unique among all methods unless defined alike.
        dest: the factory's keyword argument.
        type: value type (ignored for ``is_switch``).
        help: help text.
        choices: allowed values (None: any).
        is_switch: a flag without a value (``store_true``).
    """

    flag: str
    dest: str
    type: Callable[[str], Any] = str
    help: str = ""
    choices: tuple | None = None
    is_switch: bool = False

    def __post_init__(self) -> None:
        if not self.flag.startswith("--") or not self.dest.isidentifier():
            raise ConfigError(f"MethodOption needs a '--flag' and an identifier dest, got "
                              f"{self.flag!r} -> {self.dest!r}")


@dataclass(frozen=True)
class MethodSpec:
    """A registered method.

    Attributes:
        name: the ``--method`` value and the method's ``name``.
        factory: builds the method from keyword options (usually the method's dataclass).
        help: one line for ``--help``.
        options: its command-line options.
        context: context values the factory takes (:data:`CONTEXT_KEYS`).
    """

    name: str
    factory: Callable[..., Any]
    help: str = ""
    options: tuple[MethodOption, ...] = ()
    context: tuple[str, ...] = ()

    def build(self, options: Mapping[str, Any] | None = None, **context: Any):
        """The method with ``options`` (dest -> value; None values are left out) and the
        context values it asks for."""
        kw = {k: v for k, v in (options or {}).items() if v is not None}
        kw.update({k: context[k] for k in self.context if context.get(k) is not None})
        return self.factory(**kw)


_METHODS: dict[str, MethodSpec] = {}


def register_method(name: str, factory: Callable[..., Any], help: str = "",
                    options: tuple[MethodOption, ...] = (), context: tuple[str, ...] = (),
                    replace: bool = False) -> MethodSpec:
    """Register a method (module docstring); returns its spec.

    Raises:
        ConfigError: the name is taken (and not ``replace``), a flag is defined otherwise by
            another method, or an unknown context key.
    """
    if not name or not name.replace("_", "").replace("-", "").isalnum():
        raise ConfigError(f"method name must be letters, digits, '_' or '-', got {name!r}")
    if name in _METHODS and not replace:
        raise ConfigError(f"cloth method {name!r} is already registered")
    bad = [c for c in context if c not in CONTEXT_KEYS]
    if bad:
        raise ConfigError(f"method {name!r}: unknown context {bad}; known: {CONTEXT_KEYS}")
    for opt in options:
        for other in _METHODS.values():
            if other.name == name:
                continue
            for o in other.options:
                if o.flag == opt.flag and o != opt:
                    raise ConfigError(f"method {name!r}: flag {opt.flag} is defined otherwise "
                                      f"by method {other.name!r}")
    spec = MethodSpec(name, factory, help, tuple(options), tuple(context))
    _METHODS[name] = spec
    return spec


def unregister_method(name: str) -> None:
    """Remove a registered method (tests of methods registered from outside)."""
    _METHODS.pop(name, None)


def method_names() -> tuple[str, ...]:
    """The registered names, sorted."""
    return tuple(sorted(_METHODS))


def method_spec(name: str) -> MethodSpec:
    """The spec of ``name``.

    Raises:
        ConfigError: not registered (the message lists the known names).
    """
    try:
        return _METHODS[name]
    except KeyError:
        raise ConfigError(f"unknown cloth method {name!r}; known: {method_names()}") from None


def make_method(name: str, **options: Any):
    """The method ``name`` built with keyword ``options`` (its factory's keywords)."""
    return method_spec(name).factory(**options)


def add_method_arguments(parser: argparse.ArgumentParser, default: str | None = None) -> None:
    """``--method`` (the registered names; required unless ``default``) and every method's
    options, grouped per method."""
    parser.add_argument("--method", choices=method_names(), required=default is None,
                        default=default,
                        help="; ".join(f"{n}: {_METHODS[n].help}" for n in method_names() if _METHODS[n].help)
                        + (f" (default: {default})" if default else ""))
    seen: set[str] = set()
    for spec in (_METHODS[n] for n in method_names()):
        opts = [o for o in spec.options if o.flag not in seen]
        if not opts:
            continue
        group = parser.add_argument_group(f"--method {spec.name}")
        for o in opts:
            seen.add(o.flag)
            if o.is_switch:
                group.add_argument(o.flag, dest=f"m_{o.dest}", action="store_const", const=True,
                                   default=None, help=o.help)
            else:
                group.add_argument(o.flag, dest=f"m_{o.dest}", type=o.type, choices=o.choices,
                                   default=None, metavar=None if o.choices else o.dest.upper(),
                                   help=o.help)


def method_from_args(args: argparse.Namespace, **context: Any):
    """The method that ``args`` (parsed by a parser with :func:`add_method_arguments`) name.

    Raises:
        ConfigError: an option of another method was given (one line naming it).
    """
    spec = method_spec(args.method)
    mine = {o.dest for o in spec.options}
    given: dict[str, Any] = {}
    for other in _METHODS.values():
        for o in other.options:
            v = getattr(args, f"m_{o.dest}", None)
            if v is None:
                continue
            if o.dest not in mine:
                owners = [s.name for s in _METHODS.values() if any(x.flag == o.flag for x in s.options)]
                raise ConfigError(f"{o.flag} is an option of --method {'/'.join(owners)}, "
                                  f"not of {spec.name}")
            given[o.dest] = v
    return spec.build(given, **context)


__all__ = [
    "CONTEXT_KEYS",
    "MethodOption",
    "MethodSpec",
    "add_method_arguments",
    "make_method",
    "method_from_args",
    "method_names",
    "method_spec",
    "register_method",
    "unregister_method",
]
