"""Evaluations per second of the NumPy backend on the Koala controller (and the reference).

Usage: ``python bench/bench_numpy.py [RULES] [--repeat R]``.  Prints evaluations/s at
N = 1, 1e3 and 1e6 rows per call, and the reference interpreter's single-row rate, with
their ratios — ratios within one run mean something on a shared, noisy machine; absolute
figures less so.  ``measure`` is the reusable timing function (for ``fbdsl bench``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fbdsl import ir
from fbdsl.backends import evaluator
from fbdsl.frontend import compile_file


def sample_inputs(ctl: ir.Controller, n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """n rows drawn uniformly from each crisp input's universe (seeded)."""
    rng = np.random.default_rng(seed)
    return {i.name: rng.uniform(i.lo, i.hi, n) for i in ctl.crisp_inputs}


def measure(ctl: ir.Controller, backend: str, n: int, repeat: int = 5,
            min_time: float = 0.2) -> float:
    """Evaluations per second of ``backend`` at ``n`` rows per call: the best of ``repeat``
    timings, each looping calls for at least ``min_time`` seconds (warm-up excluded)."""
    ev = evaluator(ctl, backend)
    inputs = sample_inputs(ctl, n)
    ev.evaluate(inputs)                           # warm-up: caches, lazy imports
    best = float("inf")
    for _ in range(repeat):
        calls = 0
        start = time.perf_counter()
        while True:
            ev.evaluate(inputs)
            calls += 1
            elapsed = time.perf_counter() - start
            if elapsed >= min_time:
                break
        best = min(best, elapsed / calls)
    return n / best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rules", nargs="?", default=str(ROOT / "rules" / "koala_fb.rules"))
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    ctl = compile_file(args.rules)
    ops = ctl.operators
    print(f"controller {ctl.name}: {len(ctl.crisp_inputs)} inputs, {len(ctl.rules)} rules, "
          f"{ops.defuzz.value} ({ops.method.value}), implication {ops.implication.value}")
    ref = measure(ctl, "ref", 1, args.repeat)
    print(f"{'backend':8} {'N':>9} {'evals/s':>14} {'x reference':>12}")
    print(f"{'ref':8} {1:>9} {ref:>14,.0f} {1.0:>12.1f}")
    for n in (1, 1_000, 1_000_000):
        rate = measure(ctl, "numpy", n, args.repeat)
        print(f"{'numpy':8} {n:>9} {rate:>14,.0f} {rate / ref:>12.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
