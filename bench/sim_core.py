"""Batched simulation with and without the C core (fbdsl/sim/physics_core.c), as a ratio.

    python bench/sim_core.py [--robots 32] [--rounds 3] [--workers N]

Runs ``fbdsl bench``'s batched-simulation figure (``batch_sim_rate``: ``robots`` worlds of
``static``, seeds 0..robots-1, C controller, worker processes) alternately with the C core
and with its Python fallback (``FBDSL_SIM_CORE=python``, same results), each in a fresh
process, and prints robot-seconds per wall second, the ratio per round and the load
average: on a shared machine read the ratio, not the absolute rates.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CHILD = """
import json, sys
from fbdsl.lang.frontend import compile_file
from fbdsl.tools.bench import batch_sim_rate
robots, workers = int(sys.argv[1]), (int(sys.argv[2]) or None)
rate, why = batch_sim_rate(compile_file(sys.argv[3]), robots, workers=workers)
print(json.dumps(rate))
"""


def rate(core: bool, robots: int, workers: int) -> float:
    """One measurement in a fresh process; ``core`` False runs the Python fallback."""
    env = dict(os.environ)
    env.pop("FBDSL_SIM_CORE", None)
    if not core:
        env["FBDSL_SIM_CORE"] = "python"
    out = subprocess.run([sys.executable, "-c", CHILD, str(robots), str(workers),
                          str(ROOT / "rules" / "koala_fb.rules")], env=env, check=True,
                         capture_output=True, text=True).stdout
    return float(json.loads(out.strip().splitlines()[-1]))


def main() -> None:
    """Print the alternating measurements and their ratios."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robots", type=int, default=32)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--workers", type=int, default=0, help="0: one per core")
    args = p.parse_args()
    for k in range(args.rounds):
        py = rate(False, args.robots, args.workers)
        c = rate(True, args.robots, args.workers)
        print(f"round {k + 1}: Python substeps {py:.0f}, C core {c:.0f} robot-s per wall s "
              f"(×{c / py:.2f}); load average {os.getloadavg()[0]:.1f}", flush=True)


if __name__ == "__main__":
    main()
