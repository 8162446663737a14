"""fuzzylite's ``any`` hedge and ``Function`` terms (issue 15): hand-written engines
evaluated against an independent implementation written here, on every backend (ref,
NumPy, C double and float), the language's own spelling, round trips through FLL, and
located errors for what cannot be expressed."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fbdsl import ir
from fbdsl.backends import evaluator
from fbdsl.diagnostics import FbdslError
from fbdsl.lang.frontend import compile_file, compile_text
from fbdsl.lang.interchange.export_fll import export
from fbdsl.semantics.reference import ReferenceEvaluator

DATA = Path(__file__).resolve().parent / "data" / "interchange"
BACKENDS = ["ref", "numpy", "c"]


def _eval(ctl: ir.Controller, backend: str, batch: dict[str, np.ndarray]) -> dict:
    ev = ReferenceEvaluator(ctl) if backend == "ref" else evaluator(ctl, backend)
    return ev.evaluate(batch)


# ----------------------------------------------------------------------------- any


def any_oracle(speed: float, load: float) -> float:
    """any_hedge.fll by hand (fuzzylite's reading): ``speed is [hedges] any`` is 1 whatever
    speed is (NaN too), ``speed is not any`` 0; a NaN membership fires no rule."""
    slow = math.nan if math.isnan(speed) else min(1.0, max(0.0, (10 - speed) / 10))
    heavy = math.nan if math.isnan(load) else min(1.0, max(0.0, load))
    rules = [(0.5 * 1.0, 20.0),                   # speed is any (with 0.5)
             (min(heavy, 1.0 ** 2), 80.0),         # load is heavy and speed is very any
             (max(1.0 - 1.0, heavy), 20.0),        # speed is not any or load is heavy
             (0.25 * slow, 80.0)]                  # speed is slow (with 0.25)
    fired = [(w, z) for w, z in rules if not math.isnan(w) and w > 0]
    den = sum(w for w, _ in fired)
    return sum(w * z for w, z in fired) / den if den else math.nan


@pytest.mark.parametrize("backend", BACKENDS)
def test_any_hedge_fll_matches_a_hand_implementation(backend):
    ctl = compile_file(DATA / "any_hedge.fll")
    rng = np.random.default_rng(15)
    speed, load = rng.uniform(-3, 13, 300), rng.uniform(-0.5, 1.5, 300)
    speed[::7], load[::5] = math.nan, math.nan             # any ignores a NaN value
    got = _eval(ctl, backend, {"speed": speed, "load": load})["power"]
    want = [any_oracle(s, f) for s, f in zip(speed, load)]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * 100)
    # speed NaN: 'speed is any' still fires; load NaN: only the rule not testing it
    assert _eval(ctl, backend, {"speed": np.array([math.nan]),
                                "load": np.array([math.nan])})["power"][0] == 20.0


def test_a_term_named_any_is_renamed_and_the_hedge_wins():
    ctl = compile_file(DATA / "any_hedge.fll")
    assert [s.name for s in ctl.input("speed").sets] == ["slow", "any_"]
    first = ctl.rules[0].antecedent
    assert isinstance(first, ir.Is) and first.any and first.set == ""
    assert first.hedges == (ir.Hedge.ANY,)


ANY_RULES = """
input a in [0, 10] nan skip { lo = triangle(0, 0, 10) }
input b in [0, 1] { s = triangle(0, 0.5, 1) }
output y in [0, 10] default 5 { low = triangle(0, 2, 4)  high = triangle(6, 8, 10) }
output z in [0, 10] default 1 { mid = triangle(2, 5, 8) }
if a is any and b is s then y is high
if a is very seldom any then y is low with 0.5
if not (a is any) or b is s then y is low
if y is any then z is mid with 0.75
"""


def test_any_in_the_language_is_one_and_needs_no_set():
    ctl = compile_text(ANY_RULES, "<any>")
    t = [r.antecedent for r in ctl.rules]
    assert t[1].hedges == (ir.Hedge.VERY, ir.Hedge.SELDOM, ir.Hedge.ANY)
    assert ir.tested_inputs(t[0]) == ("b",)             # any tests no value
    assert ir.tested_inputs(t[3]) == ()                 # nor an output's activation
    from fbdsl.semantics.reference import trace
    tr = trace(ctl, {"a": math.nan, "b": 0.5})
    assert tr.degrees == (1.0, 0.5, 1.0, 0.75)
    tr = trace(ctl, {"a": 3.0, "b": 0.0})
    assert tr.degrees == (0.0, 0.5, 0.0, 0.75)


@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_any_backends_equal_the_reference(backend):
    ctl = compile_text(ANY_RULES, "<any>")
    rng = np.random.default_rng(3)
    batch = {"a": rng.uniform(-2, 12, 200), "b": rng.uniform(-0.2, 1.2, 200)}
    batch["a"][::4] = math.nan
    want, got = ReferenceEvaluator(ctl).evaluate(batch), _eval(ctl, backend, batch)
    for name in ctl.result_names:
        np.testing.assert_allclose(got[name], want[name], rtol=0, atol=1e-9)


def test_a_set_cannot_be_named_any():
    with pytest.raises(FbdslError) as err:
        compile_text("input a in [0, 1] { any = triangle(0, 0.5, 1) }\n", "<x>")
    assert "1:21" in str(err.value) and "unexpected 'any'" in str(err.value)


def test_any_round_trips_through_fll():
    ctl = compile_text(ANY_RULES, "<any>")
    fll = export(ctl)
    assert "a is very seldom any" in fll and "y is any" in fll
    from fbdsl.lang.interchange import import_text
    back = compile_text(import_text(fll, "any.fll"), "any.rules")
    assert [ir.antecedent_key(r.antecedent) for r in back.rules] == \
        [ir.antecedent_key(r.antecedent) for r in ctl.rules]
