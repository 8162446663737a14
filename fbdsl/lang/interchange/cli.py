"""``fbdsl import`` (registered by fbdsl.cli): FLL -> a readable ``.rules`` file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fbdsl.diagnostics import Diagnostics, FbdslError, Span


def cmd_import(args: argparse.Namespace) -> int:
    from fbdsl.fsutil import write_atomic
    from fbdsl.lang.frontend import compile_source
    from fbdsl.lang.interchange import import_text, is_interchange

    path = args.file
    if not is_interchange(path):
        diags = Diagnostics()
        diags.error("fbdsl import reads .fll files (fuzzylite)", Span(path, 0, 0))
        raise FbdslError(diags.errors)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        diags = Diagnostics()
        diags.error(f"cannot read file: {reason}", Span(path, 0, 0))
        raise FbdslError(diags.errors) from None
    rules = import_text(text, path)
    out = args.output or "-"
    compiled = compile_source(rules, out if out != "-" else "<imported>.rules")
    compiled.raise_for_errors()          # the importer's own mistake if this fails
    if out == "-":
        sys.stdout.write(rules)
    else:
        write_atomic(out, rules)
        print(f"{path} -> {out}", file=sys.stderr)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``fbdsl import`` to the command line."""
    p = sub.add_parser("import", help="translate a fuzzylite .fll engine to .rules")
    p.add_argument("file", metavar="FILE", help="a .fll file")
    p.add_argument("-o", "--output", metavar="FILE.rules", help="where to write (default: "
                   "standard output)")
    p.set_defaults(func=cmd_import)
