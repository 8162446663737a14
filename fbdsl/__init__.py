"""fbdsl: a declarative fuzzy-rule language and compiler for mobile-robot navigation.

Public API::

    ctl = fbdsl.load("rules/koala_fb.rules")           # raises FbdslError
    out = ctl.evaluate({"L0": d0, ..., "phi": phi}, backend="numpy")
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from fbdsl.diagnostics import Diagnostic, FbdslError
from fbdsl.evaluator import Evaluator
from fbdsl.ir import Controller as ControllerIR

__all__ = ["Controller", "Diagnostic", "FbdslError", "load", "loads"]
__version__ = "0.1.0"


class Controller:
    """A checked controller: its IR plus evaluators, built on first use per backend."""

    def __init__(self, ir: ControllerIR):
        self.ir = ir
        self._evaluators: dict[tuple[str, tuple[tuple[str, Any], ...]], Evaluator] = {}

    @property
    def name(self) -> str:
        return self.ir.name

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(i.name for i in self.ir.crisp_inputs)

    @property
    def result_names(self) -> tuple[str, ...]:
        return self.ir.result_names

    def evaluator(self, backend: str = "numpy", **options: Any) -> Evaluator:
        """The (cached) evaluator of this controller on ``backend`` (ref, numpy or c)."""
        from fbdsl.backends import evaluator

        key = (backend, tuple(sorted(options.items())))
        if key not in self._evaluators:
            self._evaluators[key] = evaluator(self.ir, backend, **options)
        return self._evaluators[key]

    def evaluate(self, inputs: Mapping[str, npt.ArrayLike], backend: str = "numpy",
                 **options: Any) -> dict[str, np.ndarray]:
        """Evaluate a batch: one array (or scalar) per input name -> one array per result."""
        return self.evaluator(backend, **options).evaluate(inputs)

    def __repr__(self) -> str:
        return (f"<fbdsl.Controller {self.name}: {len(self.input_names)} inputs, "
                f"{len(self.ir.rules)} rules -> {', '.join(self.result_names)}>")


def load(path: str | os.PathLike[str], overrides: Mapping[str, float | str] | None = None
         ) -> Controller:
    """Compile a ``.rules`` file; raises :class:`FbdslError` carrying every diagnostic."""
    from fbdsl.lang.frontend import compile_file

    return Controller(compile_file(path, overrides))


def loads(text: str, filename: str = "<string>",
          overrides: Mapping[str, float | str] | None = None) -> Controller:
    """Compile ``.rules`` source text (includes resolve relative to the working directory)."""
    from fbdsl.lang.frontend import compile_text

    return Controller(compile_text(text, filename, overrides))
