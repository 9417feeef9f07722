"""Does an op's compiled implementation agree with its torch twin? Values and gradients.

:func:`assert_twins_agree` is the one agreement check of every op in the registry
(``tests/ops/test_ops.py`` runs it over all of them); an op added from outside the package
is checked the same way.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import torch

from graspsmith.ops.registry import Op


def flatten_tensors(x: Any) -> list[torch.Tensor]:
    """Every tensor in ``x`` (tensors, tuples, lists, dicts, dataclasses; others skipped), in order."""
    if isinstance(x, torch.Tensor):
        return [x]
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return [t for f in dataclasses.fields(x) for t in flatten_tensors(getattr(x, f.name))]
    if isinstance(x, dict):
        return [t for k in x for t in flatten_tensors(x[k])]
    if isinstance(x, list | tuple):
        return [t for v in x for t in flatten_tensors(v)]
    return []


def assert_twins_agree(
    op: Op[Any],
    make_args: Callable[[], tuple[Sequence[Any], dict[str, Any]]],
    *,
    rtol: float = 1e-7,
    atol: float = 1e-9,
    outputs: Callable[[Any], Any] | None = None,
    grad_seed: int = 0,
) -> None:
    """Run ``op.compiled`` and ``op.reference`` on the same inputs; their outputs (every
    tensor, in order, with dtype and shape) and, where inputs require grad, the gradients of
    a fixed random projection of the outputs must agree.

    Args:
        op: the op.
        make_args: returns fresh ``(args, kwargs)`` on each call (called once per twin, so
            the two autograd graphs are independent); inputs with ``requires_grad`` get
            their gradients compared.
        rtol, atol: the tolerances of :func:`torch.testing.assert_close`.
        outputs: what of an output is compared (e.g. the optimum, not the iteration count,
            of twins that are different algorithms, or a canonical order of index lists);
            None: every tensor.
        grad_seed: seed of the random output weights of the gradient check.

    Raises:
        AssertionError: naming the op and the output (or input gradient) that differs.
    """
    results = []
    for impl in (op.compiled, op.reference):
        args, kwargs = make_args()
        out = impl(*args, **kwargs)
        if outputs is not None:
            out = outputs(out)
        inputs = [t for t in flatten_tensors((list(args), kwargs)) if t.requires_grad]
        results.append((flatten_tensors(out), inputs))
    (out_c, in_c), (out_r, in_r) = results
    if len(out_c) != len(out_r):
        raise AssertionError(f"op {op.name!r}: compiled gives {len(out_c)} tensors, torch {len(out_r)}")
    for i, (a, b) in enumerate(zip(out_c, out_r, strict=True)):
        torch.testing.assert_close(a.detach(), b.detach(), rtol=rtol, atol=atol,
                                   msg=_prefix(f"op {op.name!r}, output {i}"))
    grads: list[tuple[torch.Tensor | None, ...] | None] = []
    for outs, ins in ((out_c, in_c), (out_r, in_r)):
        diff = [t for t in outs if t.requires_grad]
        if not ins or not diff:
            grads.append(None)
            continue
        g = torch.Generator().manual_seed(grad_seed)
        loss = torch.stack([(t * torch.randn(t.shape, generator=g, dtype=t.dtype)).sum().to(torch.float64)
                            for t in diff]).sum()
        grads.append(torch.autograd.grad(loss, ins, allow_unused=True))
    if (grads[0] is None) != (grads[1] is None):
        raise AssertionError(f"op {op.name!r}: only one twin is differentiable")
    if grads[0] is not None and grads[1] is not None:
        for i, (ga, gb) in enumerate(zip(grads[0], grads[1], strict=True)):
            if ga is None or gb is None:
                if (ga is None) != (gb is None):
                    raise AssertionError(f"op {op.name!r}: input {i} has a gradient in one twin only")
                continue
            torch.testing.assert_close(ga, gb, rtol=rtol, atol=atol,
                                       msg=_prefix(f"op {op.name!r}, gradient of input {i}"))


def _prefix(where: str) -> Callable[[str], str]:
    """An ``assert_close`` message that names where the difference is."""
    def msg(m: str) -> str:
        return f"{where}: {m}"
    return msg


__all__ = ["assert_twins_agree", "flatten_tensors"]
