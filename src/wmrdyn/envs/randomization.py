"""Domain randomization: the ranges or distributions from which each environment draws its robot's,
ground's and motors' parameters at every reset.

A task names its physical parameters and their nominal values (``Task.parameters``) and the ranges it
draws them from by default (``Task.randomization``); ``randomize=`` of an environment replaces any of
them. Each entry is one of

- a number: the parameter is fixed at it (no draw);
- a pair ``(low, high)``: uniform on [low, high] (equal ends: fixed);
- a callable ``f(rng) -> float``: any distribution, drawn from the environment's own
  ``numpy.random.Generator``.

The draws are made in the parameters' alphabetical order from the environment's generator, before the
task draws its episode (start and goal), so that environment i of a vector seeded s draws what a
single environment seeded s + i draws.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

__all__ = ["Uniform", "parse_randomization", "draw_parameters"]


class Uniform:
    """The uniform distribution on [low, high] (``low == high``: the fixed value).

    Parameters
    ----------
    low, high : float
        The range, finite, ``low <= high``, in the parameter's own unit.
    """

    def __init__(self, low: float, high: float):
        low, high = float(low), float(high)
        if not (math.isfinite(low) and math.isfinite(high)) or low > high:
            raise ValueError(f"Uniform: expected finite low <= high, got ({low}, {high})")
        self.low, self.high = low, high

    def __call__(self, rng) -> float:
        """One draw from ``rng`` (a ``numpy.random.Generator``); a fixed value draws nothing."""
        return self.low if self.low == self.high else float(rng.uniform(self.low, self.high))

    def __repr__(self) -> str:
        return f"Uniform({self.low!r}, {self.high!r})"


def parse_randomization(parameters: Mapping[str, float], defaults: Mapping, randomize: Mapping | None) -> dict[str, Callable]:
    """One draw function per parameter of ``parameters`` (name -> nominal value): the entry of
    ``randomize`` where given, else of ``defaults``, else the nominal value (see the module for the forms).

    Parameters
    ----------
    parameters : mapping of str to float
        The task's physical parameters and their nominal values.
    defaults : mapping
        The task's default ranges, by parameter name.
    randomize : mapping or None
        The user's ranges, by parameter name; a name the task does not have raises a ValueError naming it.
    """
    randomize = dict(randomize or {})
    unknown = sorted(set(randomize) - set(parameters))
    if unknown:
        raise ValueError(f"randomize: unknown parameter {unknown[0]!r}; this task has {sorted(parameters)}")
    out = {}
    for name in sorted(parameters):
        spec = randomize.get(name, defaults.get(name, parameters[name]))
        if callable(spec):
            out[name] = spec
        elif isinstance(spec, (tuple, list)) and len(spec) == 2:
            out[name] = Uniform(*spec)
        elif isinstance(spec, (int, float)) and not isinstance(spec, bool) and math.isfinite(spec):
            out[name] = Uniform(spec, spec)
        else:
            raise ValueError(f"randomize[{name!r}]: expected a number, a pair (low, high) or a callable, got {spec!r}")
    return out


def draw_parameters(draws: Mapping[str, Callable], rng) -> dict[str, float]:
    """One environment's parameters: each draw function called on ``rng``, in alphabetical order.

    Parameters
    ----------
    draws : mapping of str to callable
        From :func:`parse_randomization`.
    rng : numpy.random.Generator
        The environment's generator.
    """
    return {name: float(draws[name](rng)) for name in sorted(draws)}
