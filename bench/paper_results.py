"""Run the paper's scenarios with the controllers in rules/ and print a Markdown table.

    .venv/bin/python bench/paper_results.py [--backend c] [--figures docs/figures]

Every number is one seeded run (seed 0) of the harness; the README quotes this output.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fbdsl.lang.frontend import compile_file
from fbdsl.sim.batch import simulate_batch
from fbdsl.sim.plot import plot_run
from fbdsl.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
RUNS = [
    ("static", "koala_fb"), ("static", "typical_fuzzy"),
    ("dynamic", "koala_fb"), ("dynamic", "typical_fuzzy"),
    ("compare", "koala_fb"), ("compare", "typical_fuzzy"),
    ("corridor", "koala_fb"), ("corridor", "koala_fb_wall"), ("corridor", "koala_fb_improved"),
    ("near_goal", "koala_fb"), ("near_goal", "koala_fb_improved"),
]
COLUMNS = ("success", "time_s", "path_length_mm", "collisions", "min_clearance_mm",
           "energy_j", "battery_drop_mv", "winding", "corridor_wiggle_deg_per_m",
           "lateral_oscillation_per_m", "switches")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--backend", default="c")
    ap.add_argument("--figures", type=Path)
    ap.add_argument("--insertions", action="store_true", help="also k = 0..6 (Figure 21)")
    args = ap.parse_args()
    print("| scenario | controller | " + " | ".join(COLUMNS) + " |")
    print("|---" * (len(COLUMNS) + 2) + "|")
    for scenario, name in RUNS:
        ctl = compile_file(ROOT / "rules" / f"{name}.rules")
        [res] = simulate_batch(ctl, [load_scenario(scenario)], seeds=[0],
                               backend=args.backend, workers=1)
        m = res.metrics
        cells = [("—" if m.get(c) is None else f"{m[c]:.4g}" if isinstance(m[c], float)
                  else str(m[c])) for c in COLUMNS]
        print(f"| {scenario} | {name} | " + " | ".join(cells) + " |", flush=True)
        if args.figures:
            args.figures.mkdir(parents=True, exist_ok=True)
            plot_run(res, args.figures / f"{scenario}_{name}.png")
    if args.insertions:
        print("\n| k | F–B time s | F–B battery mV | typical time s | typical battery mV |")
        print("|---|---|---|---|---|")
        fb, ty = (compile_file(ROOT / "rules" / f"{n}.rules") for n in
                  ("koala_fb", "typical_fuzzy"))
        scs = [load_scenario("insertions", {"k": float(k)}) for k in range(7)]
        rf = simulate_batch(fb, scs, seeds=[0] * 7, backend=args.backend)
        rt = simulate_batch(ty, scs, seeds=[0] * 7, backend=args.backend)
        for k, (a, b) in enumerate(zip(rf, rt)):
            print(f"| {k} | {a.metrics['time_s']:.4g} | {a.metrics['battery_drop_mv']:.3g} | "
                  f"{b.metrics['time_s']:.4g} | {b.metrics['battery_drop_mv']:.3g} |")


if __name__ == "__main__":
    main()
