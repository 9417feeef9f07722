"""The progress bar of ``rigid generate``: sampler steps, then refinement steps, per batch."""

from __future__ import annotations

import sys
from typing import Any

#: Steps shown before the bar starts estimating the time left (the first steps include
#: one-off set-up: kernel compilation, first allocations).
WARMUP_STEPS = 20
_NO_ETA = "{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} [{elapsed}{postfix}]"


class SynthesisBar:
    """A tqdm bar over every step of every batch, labelled by phase.

    It appears with the first step (not while the hand and object load), says ``MALA*``
    (or ``MALA``) during sampling and ``refine`` during the refinement steps, and shows a
    time estimate only after :data:`WARMUP_STEPS` steps.

    Args:
        n_batches: batches of the run; n_sampler, n_refine: steps per batch of each phase.
        disable: no bar at all; sampler: the sampler's label.
    """

    def __init__(self, n_batches: int, n_sampler: int, n_refine: int, disable: bool = False,
                 sampler: str = "MALA*") -> None:
        self.total = n_batches * (n_sampler + n_refine)
        self.n_sampler, self.sampler, self.disable = n_sampler, sampler, disable
        self._bar: Any = None
        self._phase = ""
        self._resets: dict[int, int] = {}

    def update(self, k: int, st: Any) -> None:
        """The progress callback of :func:`graspsmith.rigid.synthesize.synthesize`."""
        if self.disable:
            return
        phase = self.sampler if st.step <= self.n_sampler else "refine"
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

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


__all__ = ["SynthesisBar"]
