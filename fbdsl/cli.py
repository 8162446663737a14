"""The ``fbdsl`` command line.  Thin: parse arguments, call the library, print.

Exit status: 0 success, 1 a run that completed but failed its goal (e.g. a scenario),
2 bad input (diagnostics printed as ``file:line:col: error: ...``, never a traceback).
"""

from __future__ import annotations

import argparse
import csv
import importlib
import importlib.util
import io
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from fbdsl.diagnostics import FbdslError

TARGETS = ("numpy", "c", "all")


class UsageError(Exception):
    """A command-line mistake the user can fix; printed as ``fbdsl: error: ...``."""


def _parse_assignments(items: Sequence[str] | None) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise UsageError(f"--set expects NAME=VALUE, got {item!r}")
        out[name.strip()] = value.strip()
    return out


# ----------------------------------------------------------------------------- commands


def cmd_check(args: argparse.Namespace) -> int:
    from fbdsl.lang.frontend import check_file

    status = 0
    for path in args.files:
        comp = check_file(path)
        text = comp.diagnostics.render()
        if text:
            print(text, file=sys.stderr)
        if comp.diagnostics.errors:
            status = 2
        elif not args.quiet:
            ctl = comp.controller
            assert ctl is not None
            print(f"{path}: ok ({len(ctl.crisp_inputs)} inputs, {len(ctl.rules)} rules, "
                  f"{len(comp.diagnostics.warnings)} warnings)")
    return status


def generate(ctl, target: str, real: str = "double") -> dict[str, str]:  # noqa: ANN001
    """File name -> generated text for one controller and target (numpy, c or all)."""
    files: dict[str, str] = {}
    if target in ("numpy", "all"):
        from fbdsl.backends import numpy as numpy_backend

        files[f"{ctl.name}.py"] = numpy_backend.generate(ctl)
    if target in ("c", "all"):
        try:
            from fbdsl.backends import c as c_backend
        except ImportError:
            raise UsageError("the C target is not available in this build") from None
        files.update(c_backend.generate(ctl, real=real))
    return files


def cmd_compile(args: argparse.Namespace) -> int:
    from fbdsl.lang.frontend import compile_file
    from fbdsl.fsutil import write_atomic

    overrides = _parse_assignments(args.set)
    # Compile everything first: one bad file means nothing is written at all.
    outputs: dict[Path, str] = {}
    for path in args.files:
        ctl = compile_file(path, overrides)
        for name, text in generate(ctl, args.target, args.real).items():
            outputs[Path(args.out) / name] = text
    for dest, text in outputs.items():
        changed = write_atomic(dest, text)
        if not args.quiet:
            print(f"{'wrote' if changed else 'unchanged'} {dest}")
    return 0


def _read_rows(stream: io.TextIOBase, names: Sequence[str], source: str) -> dict[str, list]:
    reader = csv.reader(stream)
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise UsageError(f"{source}: empty input, expected a CSV header") from None
    missing = [n for n in names if n not in header]
    if missing:
        raise UsageError(f"{source}: missing input column(s): {', '.join(missing)}")
    index = {n: header.index(n) for n in names}
    columns: dict[str, list[float]] = {n: [] for n in names}
    for lineno, row in enumerate(reader, start=2):
        if not row:
            continue
        for n, i in index.items():
            cell = row[i].strip() if i < len(row) else ""
            try:
                columns[n].append(float(cell) if cell else float("nan"))
            except ValueError:
                raise UsageError(f"{source}:{lineno}: column '{n}': not a number: "
                                 f"{cell!r}") from None
    return columns


def cmd_eval(args: argparse.Namespace) -> int:
    import numpy as np

    from fbdsl.backends import evaluator
    from fbdsl.lang.frontend import compile_file

    ctl = compile_file(args.file, _parse_assignments(args.set))
    names = [i.name for i in ctl.crisp_inputs]
    if args.input in (None, "-"):
        columns = _read_rows(sys.stdin, names, "<stdin>")
    else:
        try:
            with open(args.input, newline="", encoding="utf-8") as f:
                columns = _read_rows(f, names, args.input)
        except OSError as exc:
            raise UsageError(f"cannot read {args.input}: {exc.strerror}") from None
    ev = evaluator(ctl, args.backend)
    n = len(next(iter(columns.values()))) if columns else 0
    arrays = {k: np.asarray(v, dtype=np.float64) for k, v in columns.items()}
    if not n:
        results = {r: np.empty(0) for r in ctl.result_names}
    elif ctl.machine is not None:
        # A switching controller has state: the rows are consecutive steps of one robot.
        state = ev.new_state(1)  # type: ignore[attr-defined]
        steps = [ev.step(state, {k: a[i:i + 1] for k, a in arrays.items()})  # type: ignore
                 for i in range(n)]
        results = {r: np.concatenate([s[r] for s in steps]) for r in ctl.result_names}
    else:
        results = ev.evaluate(arrays)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(ctl.result_names)
    for row in zip(*(results[r] for r in ctl.result_names)):
        w.writerow([repr(float(v)) for v in row])
    if args.output in (None, "-"):
        sys.stdout.write(buf.getvalue())
    else:
        from fbdsl.fsutil import write_atomic

        write_atomic(args.output, buf.getvalue())
    return 0


def cmd_explain(args: argparse.Namespace) -> int:
    from fbdsl.tools.explain import explain
    from fbdsl.lang.frontend import compile_file

    assignments = _parse_assignments(args.set)
    ctl = compile_file(args.file)
    inputs = {n: v for n, v in assignments.items() if n in {i.name for i in ctl.inputs}}
    constants = {n: v for n, v in assignments.items() if n not in inputs}
    if constants:
        ctl = compile_file(args.file, constants)
    try:
        values = {n: float(v) for n, v in inputs.items()}
    except ValueError as exc:
        raise UsageError(f"--set: input values must be numbers ({exc})") from None
    print(explain(ctl, values if assignments else None))
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from fbdsl.lang.frontend import compile_file
    from fbdsl.tools.set_plots import plot_controller

    ctl = compile_file(args.file, _parse_assignments(args.set))
    for path in plot_controller(ctl, Path(args.out)):
        print(f"wrote {path}")
    return 0


# ----------------------------------------------------------------------------- parser


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fbdsl", description="Fuzzy-rule compiler for "
                                "mobile-robot navigation (Fuzzy-Braitenberg).")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    c = sub.add_parser("check", help="report diagnostics for .rules files")
    c.add_argument("files", nargs="+", metavar="FILE")
    c.add_argument("-q", "--quiet", action="store_true")
    c.set_defaults(func=cmd_check)

    c = sub.add_parser("compile", help="generate NumPy and/or C code")
    c.add_argument("files", nargs="+", metavar="FILE")
    c.add_argument("--target", choices=TARGETS, default="numpy")
    c.add_argument("--out", default="generated", metavar="DIR")
    c.add_argument("--real", choices=("double", "float"), default="double",
                   help="C real type (default double)")
    c.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a constant (checked like the file)")
    c.add_argument("-q", "--quiet", action="store_true")
    c.set_defaults(func=cmd_compile)

    c = sub.add_parser("eval", help="evaluate CSV input rows (a switching controller: "
                       "consecutive steps of one robot)")
    c.add_argument("file", metavar="FILE")
    c.add_argument("--backend", choices=("ref", "numpy", "c"), default="numpy")
    c.add_argument("--input", metavar="IN.csv")
    c.add_argument("--output", metavar="OUT.csv")
    c.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a constant")
    c.set_defaults(func=cmd_eval)

    c = sub.add_parser("explain", help="show what the compiler decided")
    c.add_argument("file", metavar="FILE")
    c.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="an input value to trace (or a constant to override)")
    c.set_defaults(func=cmd_explain)

    c = sub.add_parser("plot", help="PNG figures of the fuzzy sets")
    c.add_argument("file", metavar="FILE")
    c.add_argument("--out", default="plots", metavar="DIR")
    c.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a constant")
    c.set_defaults(func=cmd_plot)

    for module in ("fbdsl.sim.cli", "fbdsl.tools.bench_cli", "fbdsl.tools.sweep",
                   "fbdsl.tools.tune_cli", "fbdsl.lsp.cli", "fbdsl.lang.interchange.cli"):
        if importlib.util.find_spec(module) is not None:   # optional parts of a build
            importlib.import_module(module).register(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except FbdslError as err:
        print(err.render(), file=sys.stderr)
        return 2
    except (UsageError, NotImplementedError) as err:  # NotImplementedError: a backend gap
        print(f"fbdsl: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fbdsl: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as err:  # noqa: BLE001 - environment problems get one clear line
        name = type(err).__name__
        if name in ("CompilerNotFound", "CompileError"):
            print(f"fbdsl: error: {err}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    # Run the package's own module, not this file's __main__ copy, so exceptions raised by
    # subcommand modules (fbdsl.cli.UsageError) are the ones main() catches.
    from fbdsl.cli import main as _main

    sys.exit(_main())
