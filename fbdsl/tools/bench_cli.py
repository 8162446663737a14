"""``fbdsl bench`` subcommand (registered by fbdsl.cli)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fbdsl.sim.cli import shipped_rules


def default_rules(given: str | None) -> Path:
    """The controller to measure: the one given, else the shipped Koala controller."""
    return Path(given) if given else shipped_rules("koala_fb.rules")


def cmd_bench(args: argparse.Namespace) -> int:
    from fbdsl.tools.bench import run, table

    rules = default_rules(args.rules)
    if not rules.is_file():
        print(f"fbdsl: error: '{rules}': no such file", file=sys.stderr)
        return 2
    result = run(rules, quick=args.quick,
                 log=None if args.json else (lambda s: print(s, file=sys.stderr)))
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(table(result))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``bench`` to the ``fbdsl`` command line."""
    p = sub.add_parser("bench", help="measure evaluation, compile and simulation speed")
    p.add_argument("rules", nargs="?", metavar="RULES",
                   help="the controller to measure (default: the shipped koala_fb.rules)")
    p.add_argument("--quick", action="store_true", help="small repeats (under a minute)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_bench)
