"""The load-step driver of the incremental solvers: onset scaling, cut-back and growth of the platen increment.

The damage (:mod:`fem.damage_solve`) and plastic (:mod:`fem.plastic_solve`) solvers apply the platen travel in
steps the same way: the first step is the elastic solution of a small probe scaled to the onset of damage or of
yield (below it the problem is linear); a step that fails is halved (cut back); a step that converges in few
iterations lets the next one grow. Each solver keeps its own physics per step (docs/fem.md, "The incremental
solvers").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


def onset_step(probe_m: float, onset_m: float, limit_m: float) -> tuple[float, float]:
    """The first load step of a linear response scaled from a probe.

    Parameters
    ----------
    probe_m : float
        Platen travel of the probe solution (m).
    onset_m : float
        Travel at which the probe's most loaded point reaches the onset (m; inf where it never does).
    limit_m : float
        The run's largest travel (m).

    Returns
    -------
    travel_m : float
        The onset, or ``limit_m`` where that is nearer (m).
    factor : float
        ``travel_m / probe_m`` (1): the factor that scales the probe's state to it.
    """
    first = onset_m if abs(onset_m) < abs(limit_m) else limit_m
    return first, first / probe_m


@dataclass(frozen=True)
class Attempt:
    """One attempt at a load step: its increment (m), the halvings before it and what the solver made of it."""

    size: float
    cutbacks: int
    result: Any
    accepted: bool


@dataclass
class LoadSteps:
    """The platen increment of one run: the next step's size, cut-backs of a failed step and growth after a good one.

    ``size`` (m) is the next increment. A rejected attempt is halved up to ``max_cutbacks`` times, never below
    ``min_size`` (m). After a step, the next increment is ``growth`` x its size (at most ``max_size``, m) if it
    converged in at most ``fast_iterations`` iterations, ``shrink`` x its size (at least ``min_size``) if it took
    more than ``slow_iterations``, else the same. With ``sliver``, a remaining travel below ``sliver`` x ``size``
    is taken in one step (no sliver of a last step).
    """

    size: float
    max_cutbacks: int
    growth: float
    fast_iterations: int
    max_size: float = math.inf
    min_size: float = 0.0
    slow_iterations: int | None = None
    shrink: float = 1.0
    sliver: float | None = None

    def next_size(self, remaining_m: float) -> float:
        """The next step's increment.

        Parameters
        ----------
        remaining_m : float
            Travel left (m, >= 0).

        Returns
        -------
        float
            ``size``, or all that is left where it is below ``sliver`` x ``size`` (m).
        """
        if self.sliver is not None and remaining_m < self.sliver * self.size:
            return remaining_m
        return self.size

    def attempt(self, size: float, solve: Callable[[float, int], tuple[Any, bool]]) -> list[Attempt]:
        """Attempts at one step, halving the increment after each rejected one.

        Parameters
        ----------
        size : float
            The first attempt's increment (m).
        solve : callable
            ``solve(size, cutbacks) -> (result, accepted)``: the solver's attempt at an increment (m) after
            ``cutbacks`` halvings.

        Returns
        -------
        list of Attempt
            Every attempt in order; the last one is accepted, or the last tried when ``max_cutbacks`` halvings are
            spent or the next increment would fall below ``min_size``.
        """
        attempts = []
        cutbacks = 0
        while True:
            result, accepted = solve(size, cutbacks)
            attempts.append(Attempt(size, cutbacks, result, accepted))
            if accepted or cutbacks >= self.max_cutbacks or size / 2 < self.min_size * (1 - 1e-12):
                return attempts
            cutbacks += 1
            size /= 2

    def grow(self, size: float, iterations: int, converged: bool) -> None:
        """Set the next increment from a step.

        Parameters
        ----------
        size : float
            The step's increment (m).
        iterations : int
            Its iterations.
        converged : bool
            Whether it converged.
        """
        if converged and iterations <= self.fast_iterations:
            self.size = min(self.growth * size, self.max_size)
        elif self.slow_iterations is not None and iterations > self.slow_iterations:
            self.size = max(self.shrink * size, self.min_size)
        else:
            self.size = size

    def hold(self, size: float) -> None:
        """Keep the next increment, as after a step that had to be cut back for a jump.

        Parameters
        ----------
        size : float
            The increment (m).
        """
        self.size = size
