"""``fbdsl bench`` subcommand (registered by fbdsl.cli)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def cmd_bench(args: argparse.Namespace) -> int:
    from fbdsl.tools.bench import run, table

    result = run(Path(args.rules), quick=args.quick,
                 log=None if args.json else (lambda s: print(s, file=sys.stderr)))
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(table(result))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="measure evaluation, compile and simulation speed")
    p.add_argument("rules", nargs="?", default="rules/koala_fb.rules", metavar="RULES")
    p.add_argument("--quick", action="store_true", help="small repeats (under a minute)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_bench)
