"""FLL import: hand-written engines evaluated against a second, independent implementation
written here (plain NumPy, fuzzylite's definitions), located errors for what fbdsl cannot
express or malformed text (exit 2, no traceback), and hand-computed memberships of the new
shapes."""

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
from fbdsl.lang.frontend import check_file, compile_file, compile_text
from fbdsl.lang.interchange import import_text
from fbdsl.semantics.reference import ReferenceEvaluator, membership

DATA = Path(__file__).resolve().parent / "data" / "interchange"
BACKENDS = ["ref", "numpy"]


def _eval(ctl: ir.Controller, backend: str, batch: dict[str, np.ndarray]) -> np.ndarray:
    ev = ReferenceEvaluator(ctl) if backend == "ref" else evaluator(ctl, backend)
    return ev.evaluate(batch)


# ----------------------------------------------------------------------------- oracles


def _gauss(x, m, s):
    return np.exp(-((x - m) ** 2) / (2 * s * s))


def _tri(x, a, b, c):
    return np.clip(np.minimum((x - a) / (b - a), (c - x) / (c - b)), 0, 1)


def mamdani_oracle(service: float, food: float) -> float:
    """tip_mamdani.fll by hand: max-min inference, centroid over 100 midpoints of [0, 30]."""
    food = min(max(food, 0.0), 10.0)                       # 'in' is lock-range: true
    rancid = np.clip((3 - food) / 2, 0, 1)                 # Trapezoid -inf 0 1 3
    delicious = np.clip((food - 7) / 2, 0, 1)              # Ramp 7 9
    w1 = max(_gauss(service, 0, 1.5), rancid)
    w2 = _gauss(service, 5, 1.5)
    w3 = 0.5 * max(_gauss(service, 10, 1.5), delicious ** 2)
    x = 0 + (np.arange(100) + 0.5) * 0.3
    bell = 1 / (1 + np.abs((x - 15) / 5) ** 4)
    y = np.maximum.reduce([np.minimum(w1, _tri(x, 0, 5, 10)), np.minimum(w2, bell),
                           np.minimum(w3, _tri(x, 20, 25, 30))])
    return float((x * y).sum() / y.sum()) if y.sum() else math.nan


def sugeno_oracle(food: float, service: float) -> float:
    """tip_sugeno.fll by hand: weighted average of 5 and 1.5*food + 0.5*service + 10."""
    food = min(max(food, 0.0), 10.0)
    t = (food - 2) / 4
    bad = 1.0 if food <= 2 else (1 - 2 * t * t if food <= 4 else (2 * (food - 6) ** 2 / 16
                                                                   if food < 6 else 0.0))
    u = (food - 4) / 4
    good = 0.0 if food <= 4 else (2 * u * u if food <= 6 else (1 - 2 * (food - 8) ** 2 / 16
                                                                if food < 8 else 1.0))
    poor = 1 / (1 + math.exp(1.5 * (service - 5)))
    fine = max(0.0, min((service - 3) / 4, (11 - service) / 4))
    w1, w2 = max(bad, poor), 0.8 * good * fine
    z2 = 1.5 * food + 0.5 * service + 10
    return (w1 * 5 + w2 * z2) / (w1 + w2) if w1 + w2 else math.nan


# ----------------------------------------------------------------------------- engines


@pytest.mark.parametrize("backend", BACKENDS)
def test_mamdani_fll_matches_a_hand_implementation(backend):
    ctl = compile_file(DATA / "tip_mamdani.fll")
    rng = np.random.default_rng(7)
    service, food = rng.uniform(-2, 12, 200), rng.uniform(-2, 12, 200)
    got = _eval(ctl, backend, {"service": service, "in": food})["tip"]   # source names
    want = [mamdani_oracle(s, f) for s, f in zip(service, food)]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * 30)


@pytest.mark.parametrize("backend", BACKENDS)
def test_sugeno_fll_matches_a_hand_implementation(backend):
    ctl = compile_file(DATA / "tip_sugeno.fll")
    assert ctl.operators.defuzz is ir.Defuzz.WEIGHTED_AVERAGE
    rng = np.random.default_rng(8)
    food, service = rng.uniform(-1, 11, 200), rng.uniform(-5, 15, 200)
    got = _eval(ctl, backend, {"food": food, "service": service})["tip"]
    want = [sugeno_oracle(f, s) for f, s in zip(food, service)]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * 30)


@pytest.mark.parametrize("backend", BACKENDS)
def test_nan_input_fires_no_rule_and_default_nan_shows(backend):
    ctl = compile_file(DATA / "tip_sugeno.fll")
    got = _eval(ctl, backend, {"food": np.array([math.nan, math.nan, 9.0]),
                               "service": np.array([0.0, math.nan, math.nan])})["tip"]
    # food NaN: rule 2 cannot fire, rule 1 ('bad or poor') neither (it tests food): NaN.
    # service NaN with food 9: both rules test service -> nothing fires -> default NaN.
    assert np.isnan(got).all()
    got = _eval(ctl, backend, {"food": np.array([1.0]), "service": np.array([math.nan])})
    assert np.isnan(got["tip"]).all()


def test_imported_text_is_readable_rules():
    text = import_text((DATA / "tip_mamdani.fll").read_text(), "tip_mamdani.fll")
    assert text.startswith("# Imported by `fbdsl import` from tip_mamdani.fll (fuzzylite FLL)")
    assert "#   variable 'in' -> in_" in text
    assert "defuzzify centroid sampled 100" in text
    assert "input service in [0, 10] unclamped nan skip {" in text
    assert "    rancid = left_shoulder(1, 3)" in text
    assert ("if service is excellent or in_ is very delicious then tip is generous with 0.5"
            in text)
    assert compile_text(text).rules   # and it compiles as it is


# ----------------------------------------------------------------------------- errors


BROKEN = [
    ("InputVariable: x\n  range: 0 1\n  term: a Function x*x\n",
     "3:9: error: Function term 'a': the engine has a variable named 'x'"),
    ("InputVariable: v\n  range: 0 1\n  term: a Blob 1 2\n",
     "3:9: error: term class 'Blob' is not supported"),
    ("InputVariable: x\n  range: 0 one\n", "2:12: error: range: expected a number, got 'one'"),
    (("InputVariable: x\n  range: 0 1\n  term: a Triangle 0 0.5 1\nOutputVariable: y\n"
     "  range: 0 1\n  aggregation: Maximum\n  defuzzifier: Centroid\n"
     "  term: b Triangle 0 0.5 1\nRuleBlock:\n  implication: Minimum\n"
     "  activation: Threshold == 0.5\n  rule: if x is a then y is b\n"),
     "11:15: error: activation 'Threshold == 0.5' is not supported"),
    (("InputVariable: x\n  range: 0 1\n  term: a Triangle 0 0.5 1\nOutputVariable: y\n"
     "  range: 0 1\n  aggregation: Maximum\n  defuzzifier: Centroid\n"
     "  term: b Triangle 0 0.5 1\nRuleBlock:\n  implication: Minimum\n"
     "  rule: if y is b then y is b\n  rule: if x is a then y is b\n"),
     "11:12: error: output 'y' is tested before the last rule concluding it"),
    (("InputVariable: x\n  range: 0 1\n  term: a Triangle 0 0.5 1\nOutputVariable: y\n"
     "  range: 0 1\n  aggregation: Maximum\n  defuzzifier: Centroid\n"
     "  term: b Triangle 0 0.5 1\nRuleBlock:\n  implication: Minimum\n"
     "  rule: if x is then y is b\n"), "11:22: error: unexpected 'y'"),
    ("InputVariable x\n", "1:15: error: unexpected"),
    ("Bogus: 1\n", "1:1: error: 'Bogus' before any Engine"),
]


@pytest.mark.parametrize("text,expected", BROKEN)
def test_malformed_or_inexpressible_fll_is_a_located_error(tmp_path, text, expected):
    path = tmp_path / "bad.fll"
    path.write_text(text)
    with pytest.raises(FbdslError) as err:
        compile_file(path)
    assert f"{path}:{expected}" in err.value.render()


def test_cli_import_check_and_errors(tmp_path):
    fbdsl = [sys.executable, "-m", "fbdsl"]
    out = tmp_path / "tip.rules"
    run = subprocess.run([*fbdsl, "import", str(DATA / "tip_sugeno.fll"), "-o", str(out)],
                         capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr
    assert check_file(out).controller is not None
    run = subprocess.run([*fbdsl, "check", str(DATA / "tip_sugeno.fll")], check=False,
                         capture_output=True,
                         text=True)
    assert run.returncode == 0 and "ok" in run.stdout, run.stderr
    csv = tmp_path / "in.csv"
    csv.write_text("in,service\n8,3\n")          # the source's names, 'in' included
    run = subprocess.run([*fbdsl, "eval", str(DATA / "tip_mamdani.fll"), "--input", str(csv)],
                         capture_output=True, text=True, check=False)
    assert run.returncode == 0 and run.stdout.splitlines()[0] == "tip", run.stderr
    assert float(run.stdout.splitlines()[1]) == pytest.approx(mamdani_oracle(3, 8), abs=1e-9)
    bad = tmp_path / "bad.fll"
    bad.write_bytes(b"InputVariable: x\n  range: 0 \xff\n")
    run = subprocess.run([*fbdsl, "import", str(bad)], capture_output=True, text=True, check=False)
    assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr


# ----------------------------------------------------------------------------- shapes


def _fs(shape: ir.Shape, *params: float) -> ir.FuzzySet:
    return ir.FuzzySet("s", shape, params, None)  # type: ignore[arg-type]


@pytest.mark.parametrize("fs,x,want", [
    (_fs(ir.Shape.BELL, 5, 2, 3), 7.0, 0.5),                  # |z| = 1
    (_fs(ir.Shape.BELL, 5, 2, 1), 9.0, 1 / (1 + 4.0)),
    (_fs(ir.Shape.COSINE, 5, 4), 6.0, 0.5),                   # cos(pi/2)
    (_fs(ir.Shape.COSINE, 5, 4), 7.5, 0.0),
    (_fs(ir.Shape.CONCAVE, 3, 6), 5.0, 3 / 4),                # (6-3)/(12-3-5)
    (_fs(ir.Shape.CONCAVE, 6, 3), 5.0, 3 / 5),                # (6-3)/(6-6+5)
    (_fs(ir.Shape.S_SHAPE, 0, 4), 1.0, 2 / 16),
    (_fs(ir.Shape.S_SHAPE, 0, 4), 3.0, 1 - 2 / 16),
    (_fs(ir.Shape.Z_SHAPE, 0, 4), 1.0, 1 - 2 / 16),
    (_fs(ir.Shape.PI_SHAPE, 0, 4, 6, 10), 5.0, 1.0),
    (_fs(ir.Shape.PI_SHAPE, 0, 4, 6, 10), 9.0, 2 / 16),
    (_fs(ir.Shape.SIGMOID, 5, 2), 5.0, 0.5),
    (_fs(ir.Shape.SIGMOID_PRODUCT, 5, 2, -2, 5), 5.0, 0.25),
    (_fs(ir.Shape.SIGMOID_DIFFERENCE, 5, 2, 2, 5), 3.0, 0.0),
    (_fs(ir.Shape.SPIKE, 5, 10), 6.0, math.exp(-1)),
    (_fs(ir.Shape.ARC, 0, 4), 4.0, 1.0),
    (_fs(ir.Shape.ARC, 0, 4), 0.0, 0.0),
    (_fs(ir.Shape.ARC, 0, 4), 2.0, math.sqrt(12) / 4),
    (_fs(ir.Shape.ARC, 0, 4), 9.0, 1.0),
    (_fs(ir.Shape.SEMI_ELLIPSE, 0, 4), 2.0, 1.0),
    (_fs(ir.Shape.SEMI_ELLIPSE, 0, 4), 1.0, math.sqrt(3) / 2),
    (_fs(ir.Shape.GAUSSIAN_PRODUCT, 2, 1, 4, 2), 3.0, 1.0),
    (_fs(ir.Shape.GAUSSIAN_PRODUCT, 2, 1, 4, 2), 1.0, math.exp(-0.5)),
    (_fs(ir.Shape.GAUSSIAN_PRODUCT, 2, 1, 4, 2), 6.0, math.exp(-0.5)),
])
def test_new_shapes_by_hand(fs, x, want):
    assert membership(fs, x) == pytest.approx(want, abs=1e-15)


def chained_oracle(ambient: float) -> tuple[float, float]:
    """dimmer_chained.fll by hand: the second block reads the first block's activations."""
    dark, medium, bright = (float(_tri(ambient, a, a + 0.25, a + 0.5)) for a in (0, 0.25, 0.5))
    high, low = dark, max(medium, bright)
    x = (np.arange(200) + 0.5) / 200
    lo_set, hi_set = _tri(x, 0, 0.25, 0.5), _tri(x, 0.5, 0.75, 1)

    def centroid(w_low: float, w_high: float) -> float:
        y = np.maximum(np.minimum(w_low, lo_set), np.minimum(w_high, hi_set))
        return float((x * y).sum() / y.sum()) if y.sum() else math.nan
    return centroid(low, high), centroid(high, low)


@pytest.mark.parametrize("backend", BACKENDS)
def test_chained_fll_matches_a_hand_implementation(backend):
    ctl = compile_file(DATA / "dimmer_chained.fll")
    ambient = np.linspace(-0.2, 1.2, 141)
    got = _eval(ctl, backend, {"ambient": ambient})
    want = np.array([chained_oracle(a) for a in ambient])
    np.testing.assert_allclose(got["power"], want[:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got["inverse"], want[:, 1], rtol=0, atol=1e-9)
    assert np.isnan(got["power"][0]) and np.isnan(got["inverse"][-1])   # nothing fires


def fis_oracle(service: float, food: float) -> float:
    """tip_mamdani.fis by hand: MATLAB's operators, centroid over linspace(0, 30, 101)."""
    poor = math.exp(-(service ** 2) / (2 * 4))
    good = 1 / (1 + abs((service - 8) / 3) ** 4)
    if food <= 1:
        rancid = 1.0
    elif food <= 2.5:
        rancid = 1 - 2 * ((food - 1) / 3) ** 2
    elif food < 4:
        rancid = 2 * ((food - 4) / 3) ** 2
    else:
        rancid = 0.0
    tasty = 1 / (1 + math.exp(-1.5 * (food - 6)))
    w1 = poor + rancid - poor * rancid                     # or = probor
    w2 = 0.75 * good * (1 - rancid)                        # and = prod, not rancid
    w3 = tasty
    x = np.linspace(0, 30, 101)
    low = _tri(x, 0, 5, 15)
    high = np.clip(np.minimum((x - 10) / 10, (30 - x) / 5), 0, 1)
    y = w1 * low + w2 * high + w3 * high                   # prod implication, sum aggregation
    return float((x * y).sum() / y.sum()) if y.sum() else 15.0


@pytest.mark.parametrize("backend", BACKENDS)
def test_fis_matches_a_hand_implementation(backend):
    ctl = compile_file(DATA / "tip_mamdani.fis")
    assert ctl.operators.inclusive and ctl.operators.samples == 101
    rng = np.random.default_rng(9)
    service, food = rng.uniform(-1, 11, 200), rng.uniform(-1, 11, 200)
    got = _eval(ctl, backend, {"service": service, "food": food})["tip"]
    want = [fis_oracle(s, f) for s, f in zip(service, food)]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * 30)


def _pts(x, *xy):
    return np.interp(x, xy[0::2], xy[1::2])


def fcl_oracle(service: float, food: float, cells: int) -> float:
    """tip.fcl by hand: max-min, COG over ``cells`` midpoints of [0, 30]; DEFAULT 0."""
    poor, good = _pts(service, 0, 1, 4, 0), _pts(service, 1, 0, 4, 1, 6, 1, 9, 0)
    excellent = _pts(service, 6, 0, 9, 1)
    rancid = float(np.clip(min((food + 1) / 1, (4 - food) / 4), 0, 1))
    w1, w2, w3 = max(poor, rancid), good, 0.8 * min(excellent, 1 - rancid)
    x = (np.arange(cells) + 0.5) * 30 / cells
    y = np.maximum.reduce([np.minimum(w1, _pts(x, 0, 0, 5, 1, 10, 0)),
                           np.minimum(w2, _pts(x, 10, 0, 15, 1, 20, 0)),
                           np.minimum(w3, _pts(x, 20, 0, 25, 1, 30, 0))])
    return float((x * y).sum() / y.sum()) if y.sum() else 0.0


@pytest.mark.parametrize("backend", BACKENDS)
def test_fcl_matches_a_hand_implementation(backend):
    ctl = compile_file(DATA / "tip.fcl")
    rng = np.random.default_rng(10)
    service, food = rng.uniform(-1, 11, 100), rng.uniform(-2, 11, 100)
    got = _eval(ctl, backend, {"service": service, "food": food})["tip"]
    want = [fcl_oracle(s, f, 1000) for s, f in zip(service, food)]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * 30)
    # the stated approximation: IEC's exact COG (a 200,000-cell integral) within 1e-5 x 30
    exact = [fcl_oracle(s, f, 200_000) for s, f in zip(service[:10], food[:10])]
    np.testing.assert_allclose(got[:10], exact, rtol=0, atol=1e-5 * 30)


@pytest.mark.parametrize("name,text,expected", [
    ("bad.fis", "[System]\nName='x'\nType='tsk2'\n", "3:1: error: Type 'tsk2'"),
    ("bad.fis", ("[System]\nName='x'\n[Input1]\nName='a'\nRange=[0 1]\n"
     "MF1='m':'foomf',[1 2]\n"), "6:9: error: membership function 'foomf'"),
    ("bad.fis", "[System]\nName='x'\nDefuzzMethod='bisector'\n",
     "3:1: error: DefuzzMethod 'bisector' is not supported"),
    ("bad.fcl", "FUNCTION_BLOCK f\nVAR_INPUT x : REAL END_VAR\n", "2:20: error: unexpected"),
])
def test_malformed_or_inexpressible_fis_fcl_is_a_located_error(tmp_path, name, text,
                                                                expected):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(FbdslError) as err:
        compile_file(path)
    assert f"{path}:{expected}" in err.value.render()


def test_mutated_files_give_located_errors_never_a_crash(tmp_path):
    """300 seeded random edits of this folder's engines: each imports, or fails with
    diagnostics located in the source file (fbdsl's own checks of the imported text are
    moved to the source constructs), never another exception."""
    import random

    rng = random.Random(15)
    files = sorted(DATA.iterdir())
    pieces = list("()[]{}:;,.=-+*#%'\"\n \t0123456789abcxyz") + [
        "inf", "nan", "term:", "rule:", "[Rules]", "RULE 1 :", "TERM", " is ", " and ",
        " not ", "END_VAR", "Linear", "Discrete", "-1e400", "\x00", "é"]
    located = 0
    for k in range(300):
        source = rng.choice(files)
        text = source.read_text()
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(text) + 1)
            if rng.random() < 0.5:
                text = text[:i] + rng.choice(pieces) + text[i:]
            else:
                text = text[:i] + text[i + rng.randint(1, 8):]
        path = tmp_path / f"{k}{source.suffix}"
        path.write_text(text)
        comp = check_file(path)
        for d in comp.diagnostics.errors:
            assert d.span.file == str(path), (source.name, d.message)
            located += 1
        comp.diagnostics.render()
    assert located > 50


def test_term_heights_import_and_scale_the_membership():
    text = ("InputVariable: x\n  range: 0 10\n  term: a Triangle 0 5 10 0.5\n"
            "  term: b Discrete 0 0 10 1 0.25\nOutputVariable: y\n  range: 0 1\n"
            "  aggregation: Maximum\n  defuzzifier: Centroid 100\n"
            "  term: p Triangle 0 0.5 1 0.8\nRuleBlock:\n  implication: Minimum\n"
            "  disjunction: Maximum\n  rule: if x is a or x is b then y is p\n")
    rules = import_text(text, "h.fll")
    assert "a = triangle(0, 5, 10) height 0.5" in rules
    assert "b = points((0, 0), (10, 1)) height 0.25" in rules
    assert "p = triangle(0, 0.5, 1) height 0.8" in rules
    ctl = compile_text(rules)
    assert membership(ctl.input("x").sets[0], 2.5) == 0.25      # 0.5 * 0.5
    with pytest.raises(FbdslError, match="height 1.5"):
        import_text(text.replace("0 5 10 0.5", "0 5 10 1.5"), "h.fll")
