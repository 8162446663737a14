"""Statistics of a claim over seeds: mean, standard deviation, 95% intervals, verdicts.

* Continuous quantities (a metric's mean, a ratio of means, a difference of means): the
  percentile bootstrap — ``RESAMPLES`` resamples of the seed indices, drawn from a fixed
  generator (``BOOTSTRAP_SEED``), so a results file is the same on every machine.  The
  resampling is paired: one draw of seed indices serves every group in a quantity, as a
  seed fixes a run's noise and placement streams for every controller alike.
* Rates (the share of seeds where something happened): the Wilson score interval, which
  unlike the bootstrap does not collapse to [1, 1] when every seed succeeds.

A claim's verdict is decided against the interval, not the point estimate (see
:func:`verdict`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

RESAMPLES = 2000
BOOTSTRAP_SEED = 20061
LEVEL = 0.95
Z95 = 1.959963984540054

HOLDS = "holds"
DIRECTION = "holds in direction only"
FAILS = "does not reproduce"

#: A term of a quantity: coefficient, group name, metric name.
Term = tuple[float, str, str]


def resample_indices(n: int, resamples: int = RESAMPLES, seed: int = BOOTSTRAP_SEED
                     ) -> np.ndarray:
    """``resamples`` x ``n`` seed indices drawn with replacement (fixed generator)."""
    return np.random.default_rng(seed).integers(0, n, size=(resamples, n))


def combine(terms: Sequence[Term], values: Mapping[str, Mapping[str, np.ndarray]],
            idx: np.ndarray | None = None) -> np.ndarray | float:
    """Σ coef · mean(values[group][metric]) — over the rows ``idx`` (resamples) if given."""
    total: np.ndarray | float = 0.0
    for coef, group, metric in terms:
        v = np.asarray(values[group][metric], dtype=np.float64)
        total = total + coef * (v[idx].mean(axis=-1) if idx is not None else v.mean())
    return total


def summary(v: Sequence[float], idx: np.ndarray) -> dict[str, float]:
    """Mean, sample standard deviation and the bootstrap 95% interval of the mean."""
    a = np.asarray(v, dtype=np.float64)
    boot = a[idx].mean(axis=1)
    lo, hi = np.percentile(boot, [100 * (1 - LEVEL) / 2, 100 * (1 + LEVEL) / 2])
    return {"mean": float(a.mean()), "std": float(a.std(ddof=1)) if len(a) > 1 else 0.0,
            "lo": float(lo), "hi": float(hi)}


def wilson(successes: int, n: int) -> tuple[float, float]:
    """The 95% Wilson score interval of a proportion."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    z2 = Z95 * Z95
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def quantity(num: Sequence[Term], den: Sequence[Term] | None,
             values: Mapping[str, Mapping[str, np.ndarray]], idx: np.ndarray
             ) -> dict[str, float]:
    """Point estimate and bootstrap 95% interval of num (or num / den), paired."""
    est = combine(num, values)
    boot = combine(num, values, idx)
    if den:
        d = combine(den, values)
        est = est / d if d != 0 else math.inf
        db = combine(den, values, idx)
        with np.errstate(divide="ignore", invalid="ignore"):
            boot = np.where(db != 0, np.asarray(boot) / db, np.inf)
    lo, hi = np.percentile(np.asarray(boot), [100 * (1 - LEVEL) / 2, 100 * (1 + LEVEL) / 2])
    return {"estimate": float(est), "lo": float(lo), "hi": float(hi)}


def rate(flags: Sequence[float]) -> dict[str, float]:
    """Share of seeds with the flag set and its Wilson 95% interval."""
    n = len(flags)
    k = int(np.rint(np.sum(flags)))
    lo, hi = wilson(k, n)
    return {"estimate": k / n if n else 0.0, "lo": lo, "hi": hi}


def verdict(lo: float, hi: float, sense: str, direction: float, magnitude: float) -> str:
    """Holds / holds in direction only / does not reproduce, from the interval [lo, hi].

    ``sense`` "<": the claim is that the quantity is below ``direction`` (the direction,
    e.g. a ratio below 1) and as far as ``magnitude`` (the paper's size of the effect).
    It *holds* when the whole interval is beyond ``magnitude``, *in direction only* when
    it is beyond ``direction`` but not ``magnitude``, else it *does not reproduce*.
    ``sense`` ">" mirrors it."""
    if sense == "<":
        beyond = hi
        if beyond < magnitude:
            return HOLDS
        return DIRECTION if beyond < direction else FAILS
    if sense == ">":
        if lo > magnitude:
            return HOLDS
        return DIRECTION if lo > direction else FAILS
    raise ValueError(f"sense must be '<' or '>', got {sense!r}")
