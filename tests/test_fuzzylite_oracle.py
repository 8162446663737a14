"""pyfuzzylite as a live differential oracle: random controllers of every interchange
construct (``rulegen.random_rules(seed, extended=True)``), exported to FLL, evaluated by
pyfuzzylite 8 in its own venv (``FBDSL_FUZZYLITE_PYTHON``, set up by ``.ci/run``; GPL, so a
separate process, never imported here) equal fbdsl's reference within 1e-6 of each
output's range, on random rows in and 20 % beyond each input's universe (no NaN rows:
fuzzylite propagates a NaN membership where fbdsl's ``nan skip`` fires no rule).

Left out, as fragile at the last bit between two correct implementations (fbdsl's
gaussian is exp(-0.5 z^2), fuzzylite's exp(-d^2 / 2s^2), which differ by an ulp): the
drastic and nilpotent norms (exact comparisons with 1), the hamacher s-norm ((a + b - 2ab) /
(1 - ab) cancels catastrophically next to its a*b == 1 case: 1 or 1 + 1e-16 or 1 gives 1 or
2), and the maxima-based defuzzifiers
(mean/smallest/largest of maxima, fuzzylite's bisector) over an arithmetic aggregation (anything but max), whose plateaus tie or not
depending on rounding.  Those combinations run through every fbdsl backend in
tests/test_interchange_equivalence.py."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fbdsl import ir
from fbdsl.lang.frontend import compile_text
from fbdsl.lang.interchange.export_fll import ExportError, export
from fbdsl.semantics.reference import ReferenceEvaluator

sys.path.insert(0, str(Path(__file__).resolve().parent))
from rulegen import random_rules

ORACLE = os.environ.get("FBDSL_FUZZYLITE_PYTHON")
SCRIPT = Path(__file__).resolve().parent / "oracle" / "fuzzylite_eval.py"

pytestmark = pytest.mark.skipif(not ORACLE, reason="FBDSL_FUZZYLITE_PYTHON not set "
                                "(.ci/run sets up the pyfuzzylite venv)")


def test_fuzzylite_evaluates_exported_controllers_like_fbdsl(tmp_path):
    cases, controllers = [], []
    tie_fragile = {ir.Defuzz.MEAN_OF_MAXIMA, ir.Defuzz.SMALLEST_OF_MAXIMA,
                   ir.Defuzz.LARGEST_OF_MAXIMA, ir.Defuzz.BISECTOR_NEAREST}
    for seed in range(200):
        ctl = compile_text(random_rules(seed, extended=True), f"<r{seed}>")
        ops = ctl.operators
        norms = {ops.and_op.value, ops.or_op.value, ops.implication.value,
                 ops.aggregation.value}
        if (ops.defuzz in tie_fragile and ops.aggregation is not ir.Aggregation.MAX) or \
                norms & {"drastic", "nilpotent"} or "hamacher" in (ops.or_op.value,
                                                                   ops.aggregation.value):
            continue
        try:
            fll = export(ctl)
        except ExportError:
            continue
        rng = np.random.default_rng(seed)
        rows = {i.name: rng.uniform(i.lo - 0.2 * (i.hi - i.lo), i.hi + 0.2 * (i.hi - i.lo),
                                    30).tolist() for i in ctl.crisp_inputs}
        cases.append({"fll": fll, "inputs": rows})
        controllers.append((seed, ctl))
    assert len(cases) > 30
    (tmp_path / "in.json").write_text(json.dumps(cases))
    subprocess.run([ORACLE, str(SCRIPT), str(tmp_path / "in.json"), str(tmp_path / "out.json")],
                   check=True)
    results = json.loads((tmp_path / "out.json").read_text())
    for (seed, ctl), case, got in zip(controllers, cases, results):
        assert "error" not in got, (seed, got)
        want = ReferenceEvaluator(ctl).evaluate(case["inputs"])
        for out in ctl.outputs:
            w, g = np.asarray(want[out.name]), np.asarray(got[out.name])
            close = (np.abs(w - g) <= 1e-6 * (out.hi - out.lo)) | (np.isnan(w) & np.isnan(g))
            assert close.all(), (seed, out.name, w[~close], g[~close], case["fll"])
