"""The NumPy backend's mode machine equals the reference (fbdsl.semantics.machine) step by step.

Same modes on every row and step (so the same switch steps), the same discrete state
(mode, phase, blocked flag) and timers bit for bit, the results and the continuous state
within 1e-9 (relative to max(1, |value|)), on: long seeded closed-loop runs of
tests/data/modes/switch.rules over a batch of rows, hypothesis input sequences (NaN, ±inf,
out of range, set edges), random switching files from tests/machinegen.py, and the wrap
edge cases of watch-turn-go.  Plus: deterministic source, the StatefulEvaluator protocol,
blocks skipped when no row needs them, slicing of big batches, and `fbdsl compile`.
"""

from __future__ import annotations

import functools
import importlib.util
import math
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fbdsl import ir
from fbdsl.backends import evaluator
from fbdsl.backends.numpy import controller as nb
from fbdsl.backends.numpy import machine as nm
from fbdsl.cli import main
from fbdsl.lang.frontend import compile_file, compile_text
from fbdsl.semantics.machine import COMPARE, ReferenceMachine, wrap_deg

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machinegen import input_sequences, random_machine, seeded_steps

ROOT = Path(__file__).resolve().parent.parent
MODES = ROOT / "tests" / "data" / "modes"
SWITCH = MODES / "switch.rules"
#: State compared bit for bit; the rest (turn target, timers fed by steer) within 1e-9.
EXACT_STATE = ("mode", "time_in_mode", "tg_phase", "tg_blocked")


@functools.cache
def switch() -> ir.Controller:
    return compile_file(SWITCH)


def _close(want: np.ndarray, got: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return (want == got) | (np.abs(want - got) <= 1e-9 * np.maximum(1.0, np.abs(want))) \
            | (np.isnan(want) & np.isnan(got))


def assert_same_step(want: dict[str, np.ndarray], got: dict[str, np.ndarray],
                     ref_state: dict[str, np.ndarray], np_state: dict[str, np.ndarray],
                     label: str) -> None:
    """Fail naming the first differing row and value."""
    assert list(got) == list(ir.Machine.RESULTS), label
    assert np.array_equal(want["mode"], got["mode"]), (label, want["mode"], got["mode"])
    for name in ("v_left", "v_right"):
        close = _close(want[name], got[name])
        k = int(np.argmin(close))
        assert close.all(), f"{label}: {name} row {k}: ref {want[name][k]!r} numpy {got[name][k]!r}"
    assert list(np_state) == list(ref_state), label
    for name, w in ref_state.items():
        g = np_state[name]
        ok = (w == g) | (np.isnan(w) & np.isnan(g))
        if not (name in EXACT_STATE or name.startswith("hold_")):
            ok = _close(w, g)
        k = int(np.argmin(ok))
        assert ok.all(), f"{label}: state {name} row {k}: ref {w[k]!r} numpy {g[k]!r}"


def run_both(ctl: ir.Controller, steps: list[dict[str, object]], rows: int,
             label: str) -> np.ndarray:
    """Step reference and NumPy side by side; return the (steps, rows) mode ids."""
    ref, fast = ReferenceMachine(ctl), evaluator(ctl, "numpy")
    rs, ns = ref.new_state(rows), fast.new_state(rows)
    modes = []
    for t, inputs in enumerate(steps):
        want, got = ref.step(rs, inputs), fast.step(ns, inputs)
        assert_same_step(want, got, rs, ns, f"{label} step {t}")
        modes.append(got["mode"])
    return np.array(modes)


# ----------------------------------------------------------------------------- switch.rules


def closed_loop(ctl: ir.Controller, rows: int, steps: int, seed: int):
    """Seeded runs where the heading integrates the wheel speeds (turns do end), some
    rows are blocked for a while (turns are given up), x and phi persist for a few steps
    (holds build up), dist rarely drops below 1 (halt), with NaN/inf/out-of-range values."""
    rng = np.random.default_rng(seed)
    ref, fast = ReferenceMachine(ctl), evaluator(ctl, "numpy")
    rs, ns = ref.new_state(rows), fast.new_state(rows)
    heading = rng.uniform(-180, 180, rows)
    x = rng.uniform(0, 10, rows)
    phi = rng.uniform(-180, 180, rows)
    modes, phases = [], []
    for t in range(steps):
        x = np.where(rng.random(rows) < 0.15, rng.choice([0.0, 0.5, 3.0, 7.0, 10.0, 12.0,
                                                          np.nan], rows), x)
        phi = np.where(rng.random(rows) < 0.25, rng.choice(
            [0.0, 5.0, -12.0, 90.0, -90.0, 179.0, 180.0, -180.0, 200.0, np.inf, np.nan],
            rows), phi)
        dt = np.where(rng.random(rows) < 0.97, rng.uniform(0.02, 0.15, rows),
                      rng.choice([0.0, np.nan, np.inf, -1.0, 2.0], rows))
        dist = np.where(rng.random(rows) < 0.002, 0.5, np.where(rng.random(rows) < 0.01,
                                                               np.nan, 50.0))
        inputs = {"dt": dt, "dist": dist, "heading": heading, "x": x, "phi": phi}
        want, got = ref.step(rs, inputs), fast.step(ns, inputs)
        assert_same_step(want, got, rs, ns, f"switch seed {seed} step {t}")
        modes.append(got["mode"])
        phases.append(ns["tg_phase"].copy())
        rate = np.degrees((want["v_right"] - want["v_left"]) / 285.0)
        blocked = rng.random(rows) < 0.3
        step_dt = np.clip(np.nan_to_num(dt, nan=0.1), 0, 1)
        heading = np.where(blocked, heading, heading + rate * step_dt + rng.normal(0, 0.5, rows))
        heading = (heading + 180.0) % 360.0 - 180.0
    return np.array(modes), np.array(phases)


def test_switch_long_closed_loop_runs_match_the_reference():
    modes, phases = closed_loop(switch(), rows=40, steps=400, seed=2006)
    switches = np.diff(modes, axis=0) != 0
    # The run exercises what it claims: every mode, switches both ways, turns.
    assert set(np.unique(modes)) == {0.0, 1.0, 2.0}
    assert switches.sum() > 40
    assert ((modes[:-1] == 1.0) & (modes[1:] == 0.0)).any()
    assert (phases == 1.0).any() and (phases == 0.0).any()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_switch_more_seeds(seed):
    closed_loop(switch(), rows=16, steps=200, seed=seed)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.data_too_large])
@given(steps=input_sequences(switch(), max_steps=25, max_rows=4))
def test_switch_hypothesis_sequences(steps):
    run_both(switch(), steps, len(steps[0]["dt"]), "hypothesis")


def test_turn_go_wrap_edges_match_the_reference():
    # err = wrap(tg_target - heading) at +-180 and +-540 (and their neighbours): the
    # direction of the turn (err > 0) and |err| > tolerance decide the wheels.
    ctl = switch()
    pairs = [(360.0, 180.0), (0.0, 180.0), (0.0, -180.0), (360.0, -180.0), (-360.0, 180.0),
             (180.0, 0.0), (-180.0, 0.0), (540.0, 0.0), (-540.0, 0.0), (183.0, -180.0),
             (-175.0, 180.0), (178.0, -180.0), (np.nextafter(180.0, 0), 0.0),
             (np.nextafter(-180.0, 0), 0.0), (1e6, 0.0), (-0.0, 0.0), (3.0, -180.0)]
    rows = len(pairs)
    for want_turn in (True, False):
        ref, fast = ReferenceMachine(ctl), evaluator(ctl, "numpy")
        rs, ns = ref.new_state(rows), fast.new_state(rows)
        for s in (rs, ns):
            s["mode"][:] = 1.0
            s["tg_phase"][:] = 1.0
            s["tg_target"][:] = [p[0] for p in pairs]
            s["tg_turn_left"][:] = 10.0 if want_turn else 0.05
        inputs = {"dt": 0.1, "dist": 50.0, "heading": np.array([p[1] for p in pairs]),
                  "x": 5.0, "phi": 30.0}
        want, got = ref.step(rs, inputs), fast.step(ns, inputs)
        assert_same_step(want, got, rs, ns, f"wrap edges (turn left {want_turn})")
        if want_turn:   # 540 - 0 wraps to 180: a full-speed left turn, as the loops say
            assert got["v_right"][pairs.index((540.0, 0.0))] == 100.0
            assert got["v_right"][pairs.index((-540.0, 0.0))] == 100.0


def test_after_an_avoidance_turn_the_robot_goes_for_go_step():
    # speed 0 (phi = 180) makes the turn an avoidance turn (blocked); once it ends, the
    # robot goes straight for go_step = 1 s even though |steer| = 90 > deadband.
    ctl = switch()
    go = {"dt": 0.1, "dist": 50.0, "heading": 179.0, "x": 10.0, "phi": 90.0}
    steps = [{**go, "heading": 0.0, "phi": 0.0}] * 3 + [{**go, "heading": 0.0, "phi": 180.0}] + [go] * 14
    ref, fast = ReferenceMachine(ctl), evaluator(ctl, "numpy")
    rs, ns = ref.new_state(1), fast.new_state(1)
    wheels = []
    for t, inputs in enumerate(steps):
        want, got = ref.step(rs, inputs), fast.step(ns, inputs)
        assert_same_step(want, got, rs, ns, f"avoidance step {t}")
        wheels.append((got["v_left"][0], got["v_right"][0]))
        if t == 3:
            assert ns["tg_blocked"][0] == 1.0 and ns["tg_phase"][0] == 1.0
    straight = [k for k, w in enumerate(wheels) if k > 3 and w == (50.0, 50.0)]
    assert straight == list(range(4, 4 + len(straight))) and 9 <= len(straight) <= 11
    assert wheels[4 + len(straight)] == (-100.0, 100.0)         # then it turns again


def test_generated_wrap_equals_the_while_loops():
    ns = nb.exec_source(switch(), nb.generate(switch()))
    edges = [180.0, -180.0, 540.0, -540.0, 900.0, -900.0, 360.0, -360.0, 0.0, -0.0,
             720.0, -720.0, 1e6, -1e6, 1e6 + 0.5, 179.99999999999997]
    rng = np.random.default_rng(0)
    values = np.array(edges + [np.nextafter(e, d) for e in edges for d in (-np.inf, np.inf)]
                      + list(rng.uniform(-2000, 2000, 2000)) + list(rng.integers(-5, 6, 50) * 180.0))
    got = ns["_wrap"](values)
    want = np.array([wrap_deg(float(v)) for v in values])
    assert np.array_equal(got, want)
    assert np.array_equal(np.signbit(got), np.signbit(want))     # -0.0 stays -0.0 only
    assert np.isnan(ns["_wrap"](np.array([np.nan]))).all()


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "rules").glob("*.rules")
                                         if "\nmode " in p.read_text()))
def test_switching_files_in_rules_match_the_reference(name):
    # The project's own switching controllers, with the goal distance drifting through
    # the vicinity and the sensors persisting (so corridors last): they do switch.
    ctl = compile_file(ROOT / "rules" / f"{name}.rules")
    rows = 6
    steps = seeded_steps(ctl, steps=100, rows=rows, seed=7)
    rng = np.random.default_rng(7)
    goal = rng.uniform(0, 2000, rows)
    for inputs in steps:
        goal = np.clip(goal + rng.normal(0, 60, rows), 0, 3000)
        inputs["goal_dist"] = goal.copy()
        inputs["dt"] = np.full(rows, 0.1)
    modes = run_both(ctl, steps, rows, name)
    if name in ("koala_fb_improved", "koala_fb_wall"):     # the inputs above make them switch
        assert (np.diff(modes, axis=0) != 0).any()


# ----------------------------------------------------------------------------- random files


@pytest.mark.parametrize("seed", range(24))
def test_random_switching_files(seed, tmp_path):
    ctl = compile_file(random_machine(seed, tmp_path))
    run_both(ctl, seeded_steps(ctl, steps=30, rows=4, seed=seed), 4, f"machinegen {seed}:\n"
             + (tmp_path / "machine.rules").read_text())


# Derandomized: sub-controller results agree with the reference within 1e-9, not always to
# the last bit, so a fresh random file could (very rarely) put one on a decision edge.
@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(seed=st.integers(0, 2**32 - 1), data=st.data())
def test_random_switching_files_hypothesis_sequences(seed, data):
    with tempfile.TemporaryDirectory() as tmp:
        ctl = compile_file(random_machine(seed, tmp))
        steps = data.draw(input_sequences(ctl, max_steps=15, max_rows=3))
        run_both(ctl, steps, len(steps[0]["dt"]), f"machinegen {seed} (hypothesis):\n"
                 + (Path(tmp) / "machine.rules").read_text())


def test_machinegen_covers_what_it_claims(tmp_path):
    seen: set[str] = set()
    for seed in range(40):
        ctl = compile_file(random_machine(seed, tmp_path / str(seed)))
        m = ctl.machine
        assert m is not None
        text = (tmp_path / str(seed) / "machine.rules").read_text()
        seen.update(md.kind.value for md in m.modes)
        seen.update(f"cond:{type(n).__name__}" for t in m.transitions
                    for n in nm._cond_nodes(t.condition))
        seen.update(f"bool:{c.op}" for t in m.transitions for c in _bools(t.condition))
        seen.update(f"call:{n.func}" for t in m.transitions for n in nm._cond_nodes(t.condition)
                    if isinstance(n, ir.Call))
        seen.update(f"scope:{'own' if n.scope is None else 'mode'}" for t in m.transitions
                    for n in nm._cond_nodes(t.condition) if isinstance(n, ir.ScopedVar))
        if "*" in text:
            seen.add("star")
        if any(md.dwell for md in m.modes):
            seen.add("dwell")
        if any(t.after for t in m.transitions):
            seen.add("after")
        if any(len([t for t in m.transitions if t.source == md.id]) > 1 for md in m.modes):
            seen.add("several out")
        if any(i.name in {s.name for md in m.modes if md.controller
                          for s in md.controller.crisp_inputs} for i in m.inputs):
            seen.add("shadowed input")
    wanted = {"direct", "turn_go", "halt", "cond:Degree", "cond:ScopedVar", "cond:BinOp",
              "cond:Neg", "cond:Call", "bool:and", "bool:or", "bool:not", "call:max",
              "call:min", "call:abs", "call:sqrt", "call:cos", "call:clamp", "scope:own",
              "scope:mode", "star", "dwell", "after", "several out", "shadowed input"}
    assert wanted <= seen, wanted - seen


def _bools(c: ir.Condition):
    if isinstance(c, ir.BoolOp):
        yield c
        for p in c.operands:
            yield from _bools(p)


# ----------------------------------------------------------------------------- semantics bits

SHADOW = """
input dt in [0, 1] nan 0.1
input x in [0, 3] nan 0
mode drive uses "drive.rules"
mode turn uses "steer.rules" turn_go on heading
input heading in [-180, 180] nan 0
transition drive -> turn when x > 2.5
"""


def test_own_inputs_are_sanitized_by_the_switching_file():
    # x is clamped to [0, 3] for the condition, but to [0, 10] for drive's controller.
    ctl = compile_text(SHADOW, filename=str(MODES / "shadow.rules"))
    steps = [{"dt": 0.1, "x": v, "heading": 0.0, "phi": 0.0} for v in (10.0, 2.0, 10.0)]
    modes = run_both(ctl, steps, 1, "shadow")
    assert modes[:, 0].tolist() == [1.0, 1.0, 1.0]
    out = evaluator(ctl, "numpy").step(evaluator(ctl, "numpy").new_state(1),
                                       {"dt": 0.1, "x": 1.0, "heading": 0.0, "phi": 0.0})
    assert out["mode"][0] == 0.0 and out["v_left"][0] == pytest.approx(10 + 11 / 3)  # (0.9 * 50/3 + 0.1 * 100/3) / 1


SIGNED_ZERO = """
input b in [0, 10] nan 5 { B = triangle(0, 5, 10) }
input d = 1 / b in [-100, 100] { D = right_shoulder(-100, 100) }
output y in [-100, 100] { Y = triangle(-100, 0, 100) }
if b is B then y is Y
command c = d
"""


@pytest.mark.parametrize("rows", [1, 2, 3, 8, 17, 100])
def test_sanitized_negative_zero_stays_negative_zero(rows, tmp_path):
    # -0.0 clamped to [0, 10] stays -0.0 in the reference, so 1 / b = -inf -> -100 and a
    # condition 1 / x < 0 holds; NumPy's fmax may return either zero (by array length).
    from fbdsl.semantics.reference import ReferenceEvaluator
    ctl = compile_text(SIGNED_ZERO, filename="zero.rules")
    batch = {"b": np.full(rows, -0.0)}
    want = ReferenceEvaluator(ctl).evaluate(batch)["c"]
    assert (want == -100.0).all()
    assert np.array_equal(evaluator(ctl, "numpy").evaluate(batch)["c"], want)
    (tmp_path / "drive.rules").write_text((MODES / "drive.rules").read_text())
    (tmp_path / "steer.rules").write_text((MODES / "steer.rules").read_text())
    text = SHADOW.replace("x > 2.5", "1 / x < 0 and 1 / heading > 0")
    (tmp_path / "zero.rules").write_text(text)
    mctl = compile_file(tmp_path / "zero.rules")
    modes = run_both(mctl, [{"dt": 0.1, "x": -0.0, "heading": 0.0, "phi": 0.0}] * 2, rows,
                     "signed zero")
    assert (modes == 1.0).all()


def test_derived_inputs_of_the_switching_file():
    # The reference reads every own input from the caller (a derived one is never
    # supplied, so it cannot step this file); the backend follows the README's numeric semantics:
    # evaluate over the sanitized inputs, then sanitize.
    text = SHADOW.replace("transition drive -> turn when x > 2.5",
                          "input twice = x * 2 in [0, 5]\n"
                          "transition drive -> turn when twice >= 5")
    ctl = compile_text(text, filename=str(MODES / "derived.rules"))
    fast = evaluator(ctl, "numpy")
    s = fast.new_state(4)
    out = fast.step(s, {"dt": 0.1, "x": np.array([1.0, 2.4, 2.6, np.nan]), "heading": 0.0,
                        "phi": 0.0})
    assert out["mode"].tolist() == [0.0, 0.0, 1.0, 0.0]


def test_blocks_run_only_when_some_row_needs_them():
    fast = nb.load(switch())
    calls: dict[str, int] = {"_block_drive": 0, "_block_turn": 0, "_reads_drive": 0}
    for name in calls:
        inner = fast.namespace[name]

        def counting(*args, _inner=inner, _name=name):
            calls[_name] += 1
            return _inner(*args)
        fast.namespace[name] = counting
    s = fast.new_state(3)
    inputs = {"dt": 0.1, "dist": 50.0, "heading": 0.0, "x": 0.0, "phi": 0.0}
    fast.step(s, inputs)
    # once, shared by its condition and its driving; nothing of the idle turn mode
    assert calls == {"_block_drive": 1, "_block_turn": 0, "_reads_drive": 0}
    s["mode"][:] = 2.0                                           # every row halted
    fast.step(s, inputs)
    assert calls == {"_block_drive": 1, "_block_turn": 0, "_reads_drive": 0}
    s["mode"][:] = 1.0            # turn mode: its condition reads drive's x, cheaply
    fast.step(s, {**inputs, "x": 5.0})
    assert calls == {"_block_drive": 1, "_block_turn": 1, "_reads_drive": 1}


SAMPLED = """
input x in [0, 10] nan 0 { LOW = left_shoulder(0, 10) HIGH = right_shoulder(0, 10) }
output v in [0, 10] { S = gaussian(2, 1) B = triangle(0, 10, 10) }
defuzzify centroid sampled 1000
if x is LOW then v is S
if x is HIGH then v is B
command v_left = 10 + v
command v_right = 0.25
"""


def test_big_batches_run_in_slices(tmp_path):
    (tmp_path / "sampled.rules").write_text(SAMPLED)
    (tmp_path / "big.rules").write_text(
        "input dt in [0, 1] nan 0.1\nmode a uses \"sampled.rules\"\nmode b uses "
        "\"sampled.rules\" dwell 0.2\ntransition a -> b when degree(x is HIGH) > 0.5\n"
        "transition b -> a when degree(x is LOW) > 0.5\n")
    ctl = compile_file(tmp_path / "big.rules")
    fast = evaluator(ctl, "numpy")
    assert "_run(_block_a, 1048, n" in fast.source            # 2**20 cells per slice
    n = 2500
    rng = np.random.default_rng(5)
    whole, parts = fast.new_state(n), [fast.new_state(k) for k in (1000, 1000, 500)]
    for _ in range(6):
        x = rng.uniform(-1, 11, n)
        out = fast.step(whole, {"dt": 0.1, "x": x})
        got = [fast.step(p, {"dt": 0.1, "x": x[k * 1000:k * 1000 + len(p["mode"])]})
               for k, p in enumerate(parts)]
        # (sampled centroids use a matrix product: BLAS may sum in another order per size)
        for name in ir.Machine.RESULTS:
            assert _close(out[name], np.concatenate([g[name] for g in got])).all()
        assert np.array_equal(out["mode"], np.concatenate([g["mode"] for g in got]))
        assert (out["v_right"] == 0.25).all()
    rows = [0, 1047, 1048, 2499]
    sub = [{"dt": 0.1, "x": v} for v in ([1.0, 9.0, 5.0, 7.0], [9.0, 9.0, 2.0, 1.0])]
    run_both(ctl, sub, len(rows), "sampled slices")


# ----------------------------------------------------------------------------- the evaluator


def test_stateful_evaluator_protocol():
    ctl = switch()
    fast = evaluator(ctl, "numpy")
    assert fast.backend == "numpy" and fast.controller is ctl
    s = fast.new_state(3)
    assert list(s) == [v.name for v in ctl.machine.state]
    assert all(a.dtype == np.float64 and a.shape == (3,) for a in s.values())
    with pytest.raises(TypeError, match="new_state"):
        fast.evaluate({"dt": 0.1})
    with pytest.raises(KeyError, match="heading, x"):
        fast.step(s, {"dt": 0.1, "dist": 50.0, "phi": 0.0})
    before = {k: v.copy() for k, v in s.items()}
    arrays = {k: id(v) for k, v in s.items()}
    out = fast.step(s, {"dt": 0.1, "dist": [50.0], "heading": 0.0, "x": 10.0,
                        "phi": np.zeros(3)})
    assert {k: id(v) for k, v in s.items()} == arrays              # mutated in place
    assert (s["time_in_mode"] == before["time_in_mode"] + 0.1).all()
    assert all(v.shape == (3,) and v.dtype == np.float64 for v in out.values())
    out["mode"][:] = 7.0
    assert (s["mode"] == 0.0).all()                                  # results are copies


def test_tables_cover_every_member_and_bad_nodes_fail_loudly():
    assert set(nm.MODE_KINDS) == set(ir.ModeKind)
    assert set(nm.COMPARE_OPS) == set(COMPARE)
    assert set(nm.BOOL_OPS) == {"and", "or", "not"}
    ctl = switch()
    m = ctl.machine
    t0 = m.transitions[0]
    bad = ir.Compare("==", t0.condition.left, t0.condition.right, t0.condition.span)
    broken = ctl.__class__(**{f: getattr(ctl, f) for f in ctl.__dataclass_fields__} | {
        "machine": m.__class__(**{f: getattr(m, f) for f in m.__dataclass_fields__} | {
            "transitions": (t0.__class__(t0.source, t0.target, bad, t0.after, t0.span),
                            *m.transitions[1:])})})
    with pytest.raises(NotImplementedError, match="numpy backend.*Compare"):
        nb.generate(broken)
    import dataclasses
    with pytest.raises(NotImplementedError, match="numpy backend.*mode machine"):
        nb.generate(dataclasses.replace(ctl, machine=object()))


# ----------------------------------------------------------------------------- the source


def test_source_is_deterministic_and_self_describing():
    src = nb.generate(switch())
    assert nb.generate(switch()) == src
    assert nb.generate(compile_file(SWITCH)) == src
    first = src.splitlines()[0]
    assert first == ("# Generated by fbdsl (numpy backend) from switching controller "
                     "'switch' (switch.rules).")
    assert str(ROOT) not in src and not re.search(r"\d{4}-\d\d-\d\d|\d\d:\d\d:\d\d", src)
    for name in ("def _block_drive(", "def _block_turn(", "def new_state(", "def step("):
        assert src.count(name) == 1
    assert "STATE = " + repr(tuple(v.name for v in switch().machine.state)) in src
    code = ("import sys; from fbdsl.lang.frontend import compile_file; "
            "from fbdsl.backends.numpy.controller import generate; "
            f"sys.stdout.write(generate(compile_file({str(SWITCH)!r})))")
    for seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": str(ROOT)}
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True).stdout
        assert out == src


def test_step_has_no_loops_over_rows_or_transitions():
    src = nb.generate(switch())
    body = src[src.index("with np.errstate", src.index("def step(")):]
    assert not re.search(r"\bfor\b|\bwhile\b", body)


def test_fbdsl_compile_writes_a_module_that_runs(tmp_path):
    assert main(["compile", str(SWITCH), "--target", "numpy", "--out", str(tmp_path),
                 "-q"]) == 0
    path = tmp_path / "switch.py"
    assert path.read_text() == nb.generate(switch())
    spec = importlib.util.spec_from_file_location("switch_generated", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.STATE == tuple(v.name for v in switch().machine.state)
    assert mod.RESULTS == ("v_left", "v_right", "mode")
    ref = ReferenceMachine(switch())
    s, rs = mod.new_state(2), ref.new_state(2)
    for x in (10.0, 10.0, 10.0, 10.0):
        inputs = {"dt": 0.1, "dist": np.array([50.0, 0.5]), "heading": 0.0, "x": x,
                  "phi": 90.0}
        assert_same_step(ref.step(rs, inputs), mod.step(s, inputs), rs, s, "compiled")
    assert s["mode"].tolist() == [1.0, 2.0]
    assert math.isfinite(s["tg_target"][0])
    assert nb.write(switch(), tmp_path) == path
