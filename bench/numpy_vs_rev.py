"""The NumPy evaluator of this tree against the one a git revision generated, as ratios.

    python bench/numpy_vs_rev.py REV [RULES ...] [--rounds 3]

For each controller (default: rules/koala_fb.rules and rules/improved_fuzzy.rules) loads
this tree's module and ``git show REV:generated/<stem>.py`` in one process, checks that
both return the same bytes on ``fbdsl bench``'s rows, then measures ``fbdsl bench``'s
NumPy figures (``eval_rate`` at N = 1e6, ``latency_us`` of one row) alternately and
prints the best of each with the ratios new / old and the load average: on a shared
machine read the ratios, not the absolute rates.
"""

from __future__ import annotations

import argparse
import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    from fbdsl.backends import numpy as nb
    from fbdsl.backends.numpy.controller import NumpyEvaluator
    from fbdsl.lang.frontend import compile_file
    from fbdsl.tools.bench import eval_rate, koala_rows, latency_us

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("rev", help="the git revision whose generated/ is the old module")
    ap.add_argument("rules", nargs="*", type=Path, default=[
        ROOT / "rules" / "koala_fb.rules", ROOT / "rules" / "improved_fuzzy.rules"])
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    for rules in args.rules:
        ctl = compile_file(rules)
        old_source = subprocess.run(
            ["git", "show", f"{args.rev}:generated/{rules.stem}.py"], cwd=ROOT,
            check=True, capture_output=True, text=True).stdout
        old, new = NumpyEvaluator(ctl, old_source), nb.load(ctl)
        rows = koala_rows(ctl, 1_000_000)
        a, b = old.evaluate(rows), new.evaluate(rows)
        same = all(a[k].tobytes() == b[k].tobytes() for k in a)
        rates: dict[str, list[float]] = {"old": [], "new": []}
        lat: dict[str, list[float]] = {"old": [], "new": []}
        for _ in range(args.rounds):
            for name, ev in (("old", old), ("new", new)):
                rates[name].append(eval_rate(ev, rows, repeat=5))
                lat[name].append(latency_us(ev, rows, calls=300))
        ro, rn = max(rates["old"]), max(rates["new"])
        lo, ln = min(lat["old"]), min(lat["new"])
        print(f"{rules.name}: same bytes {same}; N=1e6 old {ro:.3e} new {rn:.3e} evals/s, "
              f"ratio {rn / ro:.2f} (rounds: "
              f"{', '.join(f'{n / o:.2f}' for n, o in zip(rates['new'], rates['old']))}); "
              f"one row old {lo:.0f} us new {ln:.0f} us, ratio {ln / lo:.2f}; "
              f"load {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
