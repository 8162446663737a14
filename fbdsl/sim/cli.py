"""``fbdsl simulate`` and ``fbdsl compare``: the harness on the command line (thin).

``simulate RULES --scenario NAME|PATH`` runs one controller, prints the metrics, and writes
the paper-style figure (``--plot``) and the JSON document (``--json``).  Exit status 0 when
the run succeeded, 1 when it completed without success, 2 for bad input.

``compare --scenario insertions --runs 0..6`` runs each controller (default: the paper's
F–B and the typical navigator) once per value of the scenario's parameter, with a progress
line on stderr, prints a table, and draws the analogue of Figure 21 (``--plot``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from fbdsl.backends import BACKENDS

DEFAULT_CONTROLLERS = ("rules/koala_fb.rules", "rules/typical_fuzzy.rules")
METRIC_ORDER = ("success", "time_s", "path_length_mm", "collisions", "min_clearance_mm",
                "heading_change_deg", "oscillation_per_m", "winding", "energy_j",
                "battery_drop_mv", "avg_speed_mm_s")


class SimUsageError(Exception):
    """A command-line or scenario mistake; printed as ``fbdsl: error: ...``, status 2."""


def _usage(msg: str) -> Exception:
    return SimUsageError(msg)


def _reporting(func: Any) -> Any:
    """Print a usage/scenario error as one line with status 2 (no traceback)."""

    def run(args: argparse.Namespace) -> int:
        try:
            return int(func(args))
        except SimUsageError as exc:
            print(f"fbdsl: error: {exc}", file=sys.stderr)
            return 2

    run.__doc__ = func.__doc__
    return run


def _params(items: list[str] | None) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        try:
            if not sep or not name.strip():
                raise ValueError
            out[name.strip()] = float(value)
        except ValueError:
            raise _usage(f"--param expects NAME=NUMBER, got {item!r}") from None
    return out


def _runs(text: str) -> list[float]:
    """``0..6`` (inclusive range), ``0,2,4`` or a single value."""
    try:
        if ".." in text:
            lo, hi = text.split("..", 1)
            return [float(v) for v in range(int(lo), int(hi) + 1)]
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise _usage(f"--runs expects LO..HI or a comma list, got {text!r}") from None


def _scenario(name: str, params: dict[str, float], args: argparse.Namespace) -> Any:
    from dataclasses import replace

    from fbdsl.sim.scenario import ScenarioError, load_scenario

    try:
        sc = load_scenario(name, params)
    except ScenarioError as exc:
        raise _usage(str(exc)) from None
    changes = {}
    if args.control_period is not None:
        changes["control_period_s"] = args.control_period
    if args.physics_dt is not None:
        changes["physics_dt_s"] = args.physics_dt
    if args.time_limit is not None:
        changes["time_limit_s"] = args.time_limit
    return replace(sc, **changes) if changes else sc


def format_metrics(metrics: dict[str, Any]) -> str:
    """The metrics as aligned ``name: value`` lines (known ones first)."""
    keys = [k for k in METRIC_ORDER if k in metrics]
    keys += [k for k in metrics if k not in keys]
    width = max(len(k) for k in keys)
    return "\n".join(f"{k:<{width}}  {metrics[k]}" for k in keys)


def cmd_simulate(args: argparse.Namespace) -> int:
    from fbdsl.lang.frontend import compile_file
    from fbdsl.sim.run import simulate

    sc = _scenario(args.scenario, _params(args.param), args)
    ctl = compile_file(args.rules)
    result = simulate(ctl, sc, backend=args.backend, seed=args.seed)
    print(f"{sc.name}: {ctl.name} on {args.backend}, seed {args.seed}, "
          f"control {sc.control_period_s} s, physics {sc.physics_dt_s} s")
    print(format_metrics(result.metrics))
    if args.json:
        from fbdsl.fsutil import write_atomic

        write_atomic(Path(args.json), json.dumps(result.to_json(), indent=1) + "\n")
    if args.plot:
        from fbdsl.sim.plot import plot_run

        plot_run(result, args.plot)
    return 0 if result.metrics["success"] else 1


def cmd_compare(args: argparse.Namespace) -> int:
    from fbdsl.backends import evaluator
    from fbdsl.lang.frontend import compile_file
    from fbdsl.sim.run import simulate

    base = _scenario(args.scenario, {}, args)
    declared = [name for name, _ in base.params]
    param = args.param_name or (declared[0] if len(declared) == 1 else None)
    if param is None:
        raise _usage(f"scenario '{base.name}' declares parameters {declared or 'none'}; "
                     "name the one to vary with --param-name")
    values = _runs(args.runs)
    controllers = [compile_file(path) for path in (args.controllers or DEFAULT_CONTROLLERS)]
    evaluators = [evaluator(ctl, args.backend) for ctl in controllers]
    rows: list[dict[str, Any]] = []
    total = len(values) * len(controllers)
    done = 0
    for value in values:
        sc = _scenario(args.scenario, {param: value}, args)
        for ctl, ev in zip(controllers, evaluators):
            result = simulate(ctl, sc, backend=args.backend, seed=args.seed, ev=ev)
            done += 1
            m = result.metrics
            print(f"\r[{done}/{total}] {ctl.name} {param}={value:g}: {m['time_s']} s, "
                  f"{'ok' if m['success'] else 'FAILED'}".ljust(60), end="", file=sys.stderr,
                  flush=True)
            rows.append({"controller": ctl.name, "k": value, **m})
    print(file=sys.stderr)
    print(f"{'controller':<16}{param:>4}{'success':>9}{'time_s':>9}{'path_mm':>9}"
          f"{'mV':>8}{'mm/s':>8}")
    for r in rows:
        print(f"{r['controller']:<16}{r['k']:>4g}{r['success']!s:>9}{r['time_s']:>9.2f}"
              f"{r['path_length_mm']:>9.0f}{r['battery_drop_mv']:>8.1f}"
              f"{r['avg_speed_mm_s']:>8.1f}")
    if args.json:
        from fbdsl.fsutil import write_atomic

        doc = {"scenario": base.name, "param": param, "backend": args.backend,
               "seed": args.seed, "rows": rows}
        write_atomic(Path(args.json), json.dumps(doc, indent=1) + "\n")
    if args.plot:
        from fbdsl.sim.plot import plot_compare

        plot_compare(rows, args.plot, x_label=f"Number of obstacles ({param})"
                     if base.insertions.count or param == "k" else param)
    return 0 if all(r["success"] for r in rows) else 1


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", choices=BACKENDS, default="numpy")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--plot", metavar="OUT.png", help="write the figure")
    p.add_argument("--json", metavar="OUT.json", help="write the results as JSON")
    p.add_argument("--control-period", type=float, metavar="S",
                   help="control period in seconds (default: the scenario's, 0.05)")
    p.add_argument("--physics-dt", type=float, metavar="S",
                   help="physics step in seconds (default: the scenario's, 0.005)")
    p.add_argument("--time-limit", type=float, metavar="S", help="override the time limit")


def register(subparsers: Any) -> None:
    """Add ``simulate`` and ``compare`` to the ``fbdsl`` command line."""
    p = subparsers.add_parser("simulate", help="run a controller through a scenario")
    p.add_argument("rules", metavar="RULES")
    p.add_argument("--scenario", required=True, metavar="NAME|PATH",
                   help="a shipped scenario (static, dynamic, compare, insertions, corridor, "
                        "near_goal) or a .toml file")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="set a scenario parameter, e.g. k=3")
    _common(p)
    p.set_defaults(func=_reporting(cmd_simulate))

    c = subparsers.add_parser("compare", help="run controllers over a scenario parameter "
                                              "(Figure 21)")
    c.add_argument("--scenario", default="insertions", metavar="NAME|PATH")
    c.add_argument("--runs", default="0..6", help="parameter values: LO..HI or a,b,c")
    c.add_argument("--param-name", metavar="NAME",
                   help="the parameter to vary (default: the scenario's only one)")
    c.add_argument("--controllers", nargs="+", metavar="RULES",
                   help=f"controllers to compare (default: {' '.join(DEFAULT_CONTROLLERS)})")
    _common(c)
    c.set_defaults(func=_reporting(cmd_compare))
