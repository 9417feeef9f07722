"""The progress bar of ``rigid generate``: sampler steps, then the refinement's phases, per batch."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

#: Steps shown before the bar starts estimating the time left (the first steps include
#: one-off set-up: kernel compilation, first allocations).
WARMUP_STEPS = 20
_NO_ETA = "{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} [{elapsed}{postfix}]"


class SynthesisBar:
    """A tqdm bar over every step of every batch, labelled by phase.

    It appears with the first step (not while the hand and object load), says ``MALA*``
    (or ``MALA``) during sampling and then each refinement phase's label (``refine``,
    ``dense``, ``self-contact``), and shows a time estimate only after :data:`WARMUP_STEPS`
    steps. A refinement phase that a batch does not need is passed over at once.

    Args:
        n_batches: batches of the run; n_sampler: sampler steps per batch.
        refine_phases: ``(label, steps)`` per refinement phase and batch
            (:meth:`graspsmith.rigid.optimize.refine_cfg.RefineCfg.progress_phases`).
        disable: no bar at all; sampler: the sampler's label.
    """

    def __init__(self, n_batches: int, n_sampler: int, refine_phases: Sequence[tuple[str, int]] = (),
                 disable: bool = False, sampler: str = "MALA*") -> None:
        self.total = n_batches * (n_sampler + sum(n for _, n in refine_phases))
        self.n_sampler, self.sampler, self.disable = n_sampler, sampler, disable
        self._ends: list[tuple[int, str]] = []
        end = n_sampler
        for label, n in refine_phases:
            end += n
            self._ends.append((end, label))
        self._bar: Any = None
        self._phase = ""
        self._resets: dict[int, int] = {}

    def update(self, k: int, st: Any) -> None:
        """The progress callback of :func:`graspsmith.rigid.synthesize.synthesize`."""
        if self.disable:
            return
        phase = self._label(st.step)
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, desc=phase, unit="step", file=sys.stderr, bar_format=_NO_ETA,
                             dynamic_ncols=True)
            self._phase = phase
        bar = self._bar
        if phase != self._phase:
            self._phase = phase
            bar.set_description(phase, refresh=False)
        bar.update(1)
        if bar.n == WARMUP_STEPS:
            bar.bar_format = None  # tqdm's default, with the time left
        self._resets[k] = self._resets.get(k, 0) + st.resets
        if st.step % 10 == 0 or st.step == self.n_sampler:
            bar.set_postfix(batch=k, E=f"{st.energy_mean:.3g}", Emin=f"{st.energy_min:.3g}",
                            acc=f"{st.acceptance:.2f}", resets=sum(self._resets.values()), refresh=False)

    def _label(self, step: int) -> str:
        if step <= self.n_sampler:
            return self.sampler
        return next((label for end, label in self._ends if step <= end), "refine")

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


__all__ = ["SynthesisBar"]
