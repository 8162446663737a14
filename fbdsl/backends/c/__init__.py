"""The C backend: freestanding C99 for every controller.

:func:`generate` / :func:`write` choose the generator by ``ctl.machine``: stateless
controllers by :mod:`.controller`, switching ones by :mod:`.machine`; both write their C
through the public :mod:`.writer`.  :mod:`.build` compiles, caches and loads the result.
"""

from __future__ import annotations

from pathlib import Path

from fbdsl import ir
from fbdsl.backends.c import controller, machine
from fbdsl.backends.c.writer import REAL_TYPES
from fbdsl.fsutil import write_atomic

__all__ = ["REAL_TYPES", "generate", "write"]


def generate(ctl: ir.Controller, real: str = "double") -> dict[str, str]:
    """The generated files of ``ctl``, ``{"<name>.h": text, "<name>.c": text}``,
    byte-deterministic."""
    if ctl.machine is not None:
        return machine.generate(ctl, real)
    return controller.generate(ctl, real)


def write(ctl: ir.Controller, out_dir: str | Path, real: str = "double") -> list[Path]:
    """Write ``<name>.h`` and ``<name>.c`` into ``out_dir`` atomically; the paths written
    (unchanged files are left untouched, mtime included)."""
    out = Path(out_dir)
    paths = []
    for name, text in generate(ctl, real).items():
        write_atomic(out / name, text)
        paths.append(out / name)
    return paths
