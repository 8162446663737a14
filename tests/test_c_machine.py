"""The C backend's mode machine (fbdsl/backends/c_machine.py) equals the reference
(fbdsl.semantics.machine) step by step.

Double: the same mode on every row and step (so the same switch steps), the discrete state
(mode, time_in_mode, holds, phase, blocked flag) bit for bit, results and the continuous
state within 1e-9 (relative to max(1, |value|)) -- in practice bit for bit -- on seeded
closed-loop runs of tests/data/modes/switch.rules, hypothesis input sequences (NaN, ±inf,
out of range, set edges), random switching files from tests/machinegen.py, the shipped
switching controllers in rules/, and the watch-turn-go wrap edges.  Float: the documented
bound.  Plus: the generated wrap equals the reference's loops, every rules/ switching
file compiles with warnings as errors (double and float), the StatefulEvaluator protocol,
`fbdsl compile --target c`, and the same runs under -fsanitize=address,undefined.

The standalone CSV driver (fbdsl/backends/c/driver/fbdsl_driver.c) is stateless-only: it
has no state to carry between rows, so switching controllers are not covered by it.
"""

from __future__ import annotations

import ctypes
import functools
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
from fbdsl.backends import c as c_backend
from fbdsl.backends import evaluator
from fbdsl.backends.c import build as cbuild
from fbdsl.backends.c import machine as c_machine
from fbdsl.backends.c import writer as c_writer
from fbdsl.cli import main
from fbdsl.lang.frontend import compile_file, compile_text
from fbdsl.semantics.machine import COMPARE, ReferenceMachine, wrap_deg

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machinegen import input_sequences, random_machine, seeded_steps

ROOT = Path(__file__).resolve().parent.parent
SWITCH = ROOT / "tests" / "data" / "modes" / "switch.rules"
RULES = sorted((ROOT / "rules").glob("*.rules"))
WARNINGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wshadow",
            "-Wconversion", "-Wdouble-promotion"]
#: State compared bit for bit; the rest (turn target, timers fed by steer) within 1e-9.
EXACT_STATE = ("mode", "time_in_mode", "tg_phase", "tg_blocked")
#: --real float: wheel speeds within this fraction of the wheel speed range (REAL_NOTES).
FLOAT_BOUND = 2e-6

try:
    cbuild.compiler()
    NO_CC = None
except cbuild.CompilerNotFound as err:
    NO_CC = str(err)
pytestmark = pytest.mark.skipif(NO_CC is not None, reason=f"no C compiler: {NO_CC}")


@functools.cache
def switch() -> ir.Controller:
    return compile_file(SWITCH)


@functools.cache
def switching_rules() -> tuple[Path, ...]:
    return tuple(p for p in RULES if compile_file(p).machine is not None)


def _close(want: np.ndarray, got: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return (want == got) | (np.abs(want - got) <= tol * np.maximum(1.0, np.abs(want))) \
            | (np.isnan(want) & np.isnan(got))


def assert_same_step(want, got, ref_state, c_state, label: str) -> None:
    """Fail naming the first differing row and value."""
    assert list(got) == list(ir.Machine.RESULTS), label
    assert np.array_equal(want["mode"], got["mode"]), (label, want["mode"], got["mode"])
    for name in ("v_left", "v_right"):
        close = _close(want[name], got[name])
        k = int(np.argmin(close))
        assert close.all(), f"{label}: {name} row {k}: ref {want[name][k]!r} c {got[name][k]!r}"
    assert list(c_state) == list(ref_state), label
    for name, w in ref_state.items():
        g = c_state[name]
        ok = (w == g) | (np.isnan(w) & np.isnan(g))
        if not (name in EXACT_STATE or name.startswith("hold_")):
            ok = _close(w, g)
        k = int(np.argmin(ok))
        assert ok.all(), f"{label}: state {name} row {k}: ref {w[k]!r} c {g[k]!r}"


def run_both(ctl: ir.Controller, steps, rows: int, label: str) -> np.ndarray:
    """Step reference and C side by side; return the (steps, rows) mode ids."""
    ref, fast = ReferenceMachine(ctl), evaluator(ctl, "c")
    rs, cs = ref.new_state(rows), fast.new_state(rows)
    modes = []
    for t, inputs in enumerate(steps):
        want, got = ref.step(rs, inputs), fast.step(cs, inputs)
        assert_same_step(want, got, rs, cs, f"{label} step {t}")
        modes.append(got["mode"])
    return np.array(modes)


# ----------------------------------------------------------------------------- switch.rules


def closed_loop(ctl: ir.Controller, rows: int, steps: int, seed: int, backend="c",
                check=assert_same_step):
    """Seeded runs where the heading integrates the wheel speeds (turns end), some rows are
    blocked for a while (turns are given up), x and phi persist for a few steps (holds
    build up), dist rarely drops below 1 (halt), with NaN/inf/out-of-range values."""
    rng = np.random.default_rng(seed)
    ref, fast = ReferenceMachine(ctl), evaluator(ctl, backend)
    rs, cs = ref.new_state(rows), fast.new_state(rows)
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
        want, got = ref.step(rs, inputs), fast.step(cs, inputs)
        check(want, got, rs, cs, f"switch seed {seed} step {t}")
        modes.append(want["mode"])
        phases.append(rs["tg_phase"].copy())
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


def test_one_row_steps_equal_batched_steps():
    # A robot steps one row at a time; the batch API runs rows independently.
    ctl = switch()
    fast = evaluator(ctl, "c")
    steps = seeded_steps(ctl, steps=60, rows=5, seed=11)
    whole = fast.new_state(5)
    single = [fast.new_state(1) for _ in range(5)]
    for inputs in steps:
        out = fast.step(whole, inputs)
        for k, s in enumerate(single):
            one = fast.step(s, {n: float(v[k]) for n, v in inputs.items()})
            for name in ir.Machine.RESULTS:
                assert np.array_equal(one[name], out[name][k:k + 1], equal_nan=True)
    for k, s in enumerate(single):
        for name in s:
            assert np.array_equal(s[name], whole[name][k:k + 1], equal_nan=True)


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
             (np.nextafter(-180.0, 0), 0.0), (1e6, 0.0), (-0.0, 0.0), (3.0, -180.0),
             (1e7 + 183.5, 0.0), (-1e7 - 3.0, 0.0)]
    rows = len(pairs)
    for want_turn in (True, False):
        ref, fast = ReferenceMachine(ctl), evaluator(ctl, "c")
        rs, cs = ref.new_state(rows), fast.new_state(rows)
        for s in (rs, cs):
            s["mode"][:] = 1.0
            s["tg_phase"][:] = 1.0
            s["tg_target"][:] = [p[0] for p in pairs]
            s["tg_turn_left"][:] = 10.0 if want_turn else 0.05
        inputs = {"dt": 0.1, "dist": 50.0, "heading": np.array([p[1] for p in pairs]),
                  "x": 5.0, "phi": 30.0}
        want, got = ref.step(rs, inputs), fast.step(cs, inputs)
        assert_same_step(want, got, rs, cs, f"wrap edges (turn left {want_turn})")
        if want_turn:   # 540 - 0 wraps to 180: a full-speed left turn, as the loops say
            assert got["v_right"][pairs.index((540.0, 0.0))] == 100.0
            assert got["v_right"][pairs.index((-540.0, 0.0))] == 100.0


@functools.cache
def _wrap_library(real: str) -> ctypes.CDLL:
    """fb_wrap of the helpers template, made callable from Python."""
    module = c_writer.environment().get_template("helpers.c.j2").make_module(
        {"R": real, **c_writer.helper_literals(real)})
    text = (str(module.fb_wrap()) + f"\n{real} wrap_test({real} a);\n"
            f"{real} wrap_test({real} a) {{ return fb_wrap(a); }}\n")
    tmp = Path(tempfile.mkdtemp(prefix="fbdsl-wrap-"))
    (tmp / "wrap.c").write_text(text)
    subprocess.run([*cbuild.compiler(), *WARNINGS, "-fPIC", "-ffp-contract=off", "-shared",
                    "wrap.c", "-o", "wrap.so"], cwd=tmp, check=True)
    lib = ctypes.CDLL(str(tmp / "wrap.so"))
    creal = ctypes.c_double if real == "double" else ctypes.c_float
    lib.wrap_test.argtypes = [creal]
    lib.wrap_test.restype = creal
    return lib


def test_generated_wrap_equals_the_while_loops():
    lib = _wrap_library("double")
    edges = [180.0, -180.0, 540.0, -540.0, 900.0, -900.0, 360.0, -360.0, 0.0, -0.0,
             720.0, -720.0, 1e6, -1e6, 1e6 + 0.5, 179.99999999999997, 1e7 + 0.1, -3e7 - 0.3,
             123456789.123]
    rng = np.random.default_rng(0)
    values = (edges + [float(np.nextafter(e, d)) for e in edges for d in (-np.inf, np.inf)]
              + list(rng.uniform(-2000, 2000, 2000)) + list(rng.integers(-5, 6, 50) * 180.0)
              + list(rng.uniform(-1e5, 1e5, 200)))
    for v in values:
        want, got = wrap_deg(float(v)), lib.wrap_test(float(v))
        assert got == want and np.signbit(got) == np.signbit(want), (v, want, got)
    assert np.isnan(lib.wrap_test(float("nan")))
    # the loops never end on +-inf; the generated wrap ends (NaN), quickly
    assert np.isnan(lib.wrap_test(float("inf"))) and np.isnan(lib.wrap_test(float("-inf")))
    assert lib.wrap_test(1e300) == lib.wrap_test(1e300)        # ends, finite or not


def test_after_an_avoidance_turn_the_robot_goes_for_go_step():
    # speed 0 (phi = 180) makes the turn an avoidance turn (blocked); once it ends, the
    # robot goes straight for go_step = 1 s even though |steer| = 90 > deadband.
    go = {"dt": 0.1, "dist": 50.0, "heading": 179.0, "x": 10.0, "phi": 90.0}
    steps = ([{**go, "heading": 0.0, "phi": 0.0}] * 3 + [{**go, "heading": 0.0, "phi": 180.0}]
             + [go] * 14)
    ref, fast = ReferenceMachine(switch()), evaluator(switch(), "c")
    rs, cs = ref.new_state(1), fast.new_state(1)
    wheels = []
    for t, inputs in enumerate(steps):
        want, got = ref.step(rs, inputs), fast.step(cs, inputs)
        assert_same_step(want, got, rs, cs, f"avoidance step {t}")
        wheels.append((got["v_left"][0], got["v_right"][0]))
        if t == 3:
            assert cs["tg_blocked"][0] == 1.0 and cs["tg_phase"][0] == 1.0
    straight = [k for k, w in enumerate(wheels) if k > 3 and w == (50.0, 50.0)]
    assert straight == list(range(4, 4 + len(straight))) and 9 <= len(straight) <= 11
    assert wheels[4 + len(straight)] == (-100.0, 100.0)         # then it turns again


# ----------------------------------------------------------------------------- random files


@pytest.mark.parametrize("seed", range(24))
def test_random_switching_files(seed, tmp_path):
    ctl = compile_file(random_machine(seed, tmp_path))
    run_both(ctl, seeded_steps(ctl, steps=30, rows=4, seed=seed), 4, f"machinegen {seed}:\n"
             + (tmp_path / "machine.rules").read_text())


# Derandomized: sub-controller results agree with the reference within 1e-9, not always to
# the last bit (libm), so a fresh random file could (very rarely) put one on a decision edge.
@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(seed=st.integers(0, 2**32 - 1), data=st.data())
def test_random_switching_files_hypothesis_sequences(seed, data):
    with tempfile.TemporaryDirectory() as tmp:
        ctl = compile_file(random_machine(seed, tmp))
        steps = data.draw(input_sequences(ctl, max_steps=15, max_rows=3))
        run_both(ctl, steps, len(steps[0]["dt"]), f"machinegen {seed} (hypothesis):\n"
                 + (Path(tmp) / "machine.rules").read_text())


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
    ctl = compile_text(SHADOW, filename=str(SWITCH.parent / "shadow.rules"))
    steps = [{"dt": 0.1, "x": v, "heading": 0.0, "phi": 0.0} for v in (10.0, 2.0, 10.0)]
    modes = run_both(ctl, steps, 1, "shadow")
    assert modes[:, 0].tolist() == [1.0, 1.0, 1.0]
    fast = evaluator(ctl, "c")
    out = fast.step(fast.new_state(1), {"dt": 0.1, "x": 1.0, "heading": 0.0, "phi": 0.0})
    assert out["mode"][0] == 0.0 and out["v_left"][0] == pytest.approx(10 + 11 / 3)


def test_derived_inputs_of_the_switching_file():
    text = SHADOW.replace("transition drive -> turn when x > 2.5",
                          "input twice = x * 2 in [0, 5]\n"
                          "transition drive -> turn when twice >= 5")
    ctl = compile_text(text, filename=str(SWITCH.parent / "derived.rules"))
    x = np.array([1.0, 2.4, 2.6, np.nan, np.inf, -np.inf])
    steps = [{"dt": 0.1, "x": x, "heading": 0.0, "phi": 0.0}] * 2
    modes = run_both(ctl, steps, len(x), "derived")
    assert modes[0].tolist() == [0.0, 0.0, 1.0, 0.0, 1.0, 0.0]


# ----------------------------------------------------------------------------- rules/


def _rules_steps(ctl: ir.Controller, steps: int, rows: int, seed: int):
    """Sensor readings that move smoothly (so walls are seen for a while and degrees
    cross the thresholds), goal distance shrinking, dt around the 50 ms control period."""
    rng = np.random.default_rng(seed)
    state = {i.name: rng.uniform(i.lo, i.hi, rows) for i in ctl.crisp_inputs}
    goal = rng.uniform(0, 3000, rows)
    out = []
    for _ in range(steps):
        for inp in ctl.crisp_inputs:
            w = inp.hi - inp.lo
            state[inp.name] = np.clip(state[inp.name] + rng.normal(0, 0.08 * w, rows),
                                      inp.lo - 0.05 * w, inp.hi + 0.05 * w)
        goal = np.maximum(goal - rng.uniform(0, 60, rows), 0)
        batch = {k: v.copy() for k, v in state.items()}
        batch["dt"] = rng.uniform(0.03, 0.07, rows)
        batch["goal_dist"] = goal.copy()
        out.append(batch)
    return out


@pytest.mark.parametrize("path", switching_rules(), ids=lambda p: p.name)
def test_rules_switching_files_match_the_reference(path):
    ctl = compile_file(path)
    modes = run_both(ctl, _rules_steps(ctl, steps=120, rows=8, seed=3), 8, path.name)
    assert len(np.unique(modes)) >= 2          # some rows switched


# ----------------------------------------------------------------------------- float


def _float_inputs(ctl: ir.Controller, rows: int, steps: int, seed: int):
    """Inputs that are floats exactly (both builds see the same values), dt at random (no
    timer reaches a threshold within rounding), values in range (no ties on set edges)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 10, rows)
    phi = rng.uniform(-170, 170, rows)
    out = []
    for _ in range(steps):
        x = np.where(rng.random(rows) < 0.15, rng.uniform(0, 10, rows), x)
        phi = np.where(rng.random(rows) < 0.25, rng.uniform(-170, 170, rows), phi)
        batch = {"dt": rng.uniform(0.02, 0.15, rows), "dist": np.where(
            rng.random(rows) < 0.003, 0.5, 50.0), "heading": rng.uniform(-170, 170, rows),
            "x": x, "phi": phi}
        out.append({k: v.astype(np.float32).astype(np.float64) for k, v in batch.items()})
    return out


def _wheel_range(ctl: ir.Controller) -> float:
    """The width of the wheel speeds a switching controller can command (finite bounds of
    its modes' commands, and the turn speeds of watch-turn-go)."""
    values = [v for md in ctl.machine.modes if md.controller for c in md.controller.commands
              if c.name in ("v_left", "v_right") for v in (c.lo, c.hi) if np.isfinite(v)]
    values += [s * md.turn_go.turn_speed for md in ctl.machine.modes if md.turn_go
               for s in (-1.0, 1.0)]
    return max(values) - min(values)


def _float_case(name: str):
    if name == "switch":
        return switch(), _float_inputs(switch(), 24, 300, seed=7), 24
    ctl = compile_file(ROOT / "rules" / f"{name}.rules")
    steps = [{k: v.astype(np.float32).astype(np.float64) for k, v in batch.items()}
             for batch in _rules_steps(ctl, steps=200, rows=16, seed=5)]
    return ctl, steps, 16


@pytest.mark.parametrize("name", ["switch", "koala_fb_wall", "koala_fb_improved"])
def test_float_build_gives_the_modes_and_the_documented_bound(name):
    ctl, steps, rows = _float_case(name)
    ref, fast = ReferenceMachine(ctl), cbuild.load(ctl, real="float")
    rs, cs = ref.new_state(rows), fast.new_state(rows)
    assert all(a.dtype == np.float64 for a in cs.values())
    width = _wheel_range(ctl)
    assert width >= 200.0
    worst = 0.0
    modes = []
    for t, inputs in enumerate(steps):
        want, got = ref.step(rs, inputs), fast.step(cs, inputs)
        assert np.array_equal(want["mode"], got["mode"]), t
        for key in ("v_left", "v_right"):
            worst = max(worst, float(np.max(np.abs(want[key] - got[key]))) / width)
        if "tg_phase" in rs:
            assert np.array_equal(rs["tg_phase"], cs["tg_phase"]), t
        modes.append(want["mode"])
    assert worst <= FLOAT_BOUND, worst
    assert len(np.unique(modes)) >= 2
    assert "2e-6 of the wheel" in " ".join(c_machine.MACHINE_REAL_NOTES["float"])


# ----------------------------------------------------------------------------- compiling


def _compile(files: dict[str, str], tmp: Path, flags: list[str]) -> subprocess.CompletedProcess:
    for name, text in files.items():
        (tmp / name).write_text(text)
    src = next(n for n in files if n.endswith(".c"))
    return subprocess.run([*cbuild.compiler(), *flags, "-c", src, "-o", "out.o"], cwd=tmp,
                          capture_output=True, text=True, check=False)


@pytest.mark.parametrize("real", ["double", "float"])
def test_every_switching_file_compiles_with_warnings_as_errors(real, tmp_path):
    paths = [*switching_rules(), SWITCH]
    assert {p.stem for p in paths} >= {"koala_fb_wall", "koala_fb_improved", "switch"}
    for k, path in enumerate(paths):
        d = tmp_path / str(k)
        d.mkdir()
        files = c_backend.generate(compile_file(path), real)
        proc = _compile(files, d, WARNINGS)
        assert proc.returncode == 0, f"{path.name} ({real}):\n{proc.stderr}"
        assert proc.stderr == "", proc.stderr
        src = next(t for n, t in files.items() if n.endswith(".c"))
        assert "#include <stdio.h>" not in src and "malloc" not in src
        # no mutable globals: every file-scope object is const
        for line in src.splitlines():
            if re.match(r"^(static )?(double|float|int|long|char|const char \*)\b", line) \
                    and "(" not in line.split("=")[0]:
                assert "const" in line, line
        if "sqrt" not in src and "exp(" not in src and "cos(" not in src:
            assert "#include <math.h>" not in src


def test_random_switching_files_compile_with_warnings_as_errors(tmp_path):
    for seed in range(8):
        ctl = compile_file(random_machine(seed, tmp_path / f"src{seed}"))
        for real in ("double", "float"):
            d = tmp_path / f"{seed}-{real}"
            d.mkdir()
            proc = _compile(c_backend.generate(ctl, real), d, WARNINGS)
            assert proc.returncode == 0, f"seed {seed} ({real}):\n{proc.stderr}"


def test_freestanding_and_cplusplus(tmp_path):
    files = c_backend.generate(compile_file(SWITCH))
    proc = _compile(files, tmp_path, [*WARNINGS, "-ffreestanding", "-fno-pic", "-fno-pie"])
    assert proc.returncode == 0, proc.stderr
    import shutil

    cxx = shutil.which("c++") or shutil.which("g++")
    if cxx is None:
        return
    (tmp_path / "main.cpp").write_text(
        '#include "v_switch.h"\nint main() { v_switch_state s; v_switch_init(&s); '
        "return s.mode == 0.0 ? 0 : 1; }\n")
    subprocess.run([*cbuild.compiler(), *WARNINGS, "-c", "v_switch.c"], cwd=tmp_path,
                   check=True)
    subprocess.run([cxx, "-std=c++11", "-Wall", "-Wextra", "-Werror", "-pedantic", "main.cpp",
                    "v_switch.o", "-o", "main"], cwd=tmp_path, check=True)
    assert subprocess.run([str(tmp_path / "main")], check=False).returncode == 0


def test_koala_switching_files_need_no_libm():
    for path in switching_rules():
        src = "".join(c_backend.generate(compile_file(path)).values())
        assert "#include <math.h>" not in src, path.name


def test_header_documents_the_state_in_machine_order():
    ctl = switch()
    files = c_backend.generate(ctl)
    header = files["v_switch.h"]
    block = header[header.index("typedef struct {", header.index("} v_switch_outputs;")):]
    block = block[:block.index("} v_switch_state;")]
    members = re.findall(r"v_switch_real (\w+);", block)
    assert members == [v.name for v in ctl.machine.state]
    for text in ("v_switch_init(v_switch_state *s)", "v_switch_MODE_drive = 0",
                 "v_switch_MODE_stop = 2", "v_switch_NUM_STATE = 11",
                 "const v_switch_real *const in[], v_switch_real *const out[]"):
        assert text in header, text
    assert c_backend.generate(compile_file(SWITCH)) == files      # deterministic


def test_step_runs_only_the_active_mode():
    # Each mode's controller is called once, inside its own mode's branch of the drive
    # part; reads functions only in their source mode's branch of the transitions.
    src = c_backend.generate(switch())["v_switch.c"]
    step = src[src.index("void v_switch_step(v_switch_state"):src.index("void v_switch_step_batch")]
    assert step.count("fb_run_0_drive(in") == 1 and step.count("fb_run_1_turn(in") == 1
    drive = step[step.index("The (new) mode drives"):]
    assert drive.index("s->mode == 0.0") < drive.index("fb_run_0_drive") \
        < drive.index("s->mode == 1.0") < drive.index("fb_run_1_turn")
    trans = step[:step.index("The (new) mode drives")]
    assert trans.index("s->mode == 0.0") < trans.index("fb_reads_0_0_drive(in") \
        < trans.index("s->mode == 1.0") < trans.index("fb_reads_0_1_drive(in")
    assert "fb_run_" not in trans
    # sources reading the same values share one function
    wall = c_backend.generate(compile_file(ROOT / "rules" / "koala_fb_wall.rules"))
    text = wall["koala_fb_wall.c"]
    assert len(re.findall(r"^static void fb_reads_", text, re.MULTILINE)) == 2
    # while turning in place no controller runs: the call sits under `if (watch)`
    assert drive.index("if (watch)") < drive.index("fb_run_1_turn")


# ----------------------------------------------------------------------------- the evaluator


def test_stateful_evaluator_protocol():
    ctl = switch()
    fast = evaluator(ctl, "c")
    assert isinstance(fast, cbuild.CMachine)
    assert fast.backend == "c" and fast.controller is ctl
    s = fast.new_state(3)
    assert list(s) == [v.name for v in ctl.machine.state]
    assert all(a.dtype == np.float64 and a.shape == (3,) for a in s.values())
    assert fast.initial_c_state() == {k: float(v[0]) for k, v in s.items()}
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
    assert set(c_machine.MODE_KINDS) == set(ir.ModeKind)
    assert set(c_machine.COMPARE_C) == set(COMPARE)
    assert set(c_machine.BOOL_C) == {"and", "or", "not"}
    import dataclasses

    ctl = switch()
    m = ctl.machine
    t0 = m.transitions[0]
    bad = ir.Compare("==", t0.condition.left, t0.condition.right, t0.condition.span)
    broken = dataclasses.replace(ctl, machine=dataclasses.replace(
        m, transitions=(dataclasses.replace(t0, condition=bad), *m.transitions[1:])))
    with pytest.raises(NotImplementedError, match="c backend.*comparison =="):
        c_backend.generate(broken)
    with pytest.raises(NotImplementedError, match="c backend.*mode machine"):
        c_backend.generate(dataclasses.replace(ctl, machine=object()))


def test_fbdsl_compile_target_c_writes_header_and_source(tmp_path):
    for path in [SWITCH, *switching_rules()]:
        ctl = compile_file(path)
        assert main(["compile", str(path), "--target", "c", "--out", str(tmp_path),
                     "-q"]) == 0
        for name, text in c_backend.generate(ctl).items():
            assert (tmp_path / name).read_text() == text
    assert main(["compile", str(SWITCH), "--target", "c", "--real", "float", "--out",
                 str(tmp_path / "f"), "-q"]) == 0
    assert "typedef float v_switch_real;" in (tmp_path / "f" / "v_switch.h").read_text()


def test_generated_file_runs_from_plain_c(tmp_path):
    # The documented API from a C program: init, then step every period.
    c_backend.write(switch(), tmp_path)
    (tmp_path / "main.c").write_text(r"""
#include "v_switch.h"
int main(void)
{
    v_switch_state s;
    v_switch_inputs in;
    v_switch_outputs out;
    int k, turned = 0;
    v_switch_init(&s);
    in.dt = 0.1; in.dist = 50.0; in.heading = 0.0; in.x = 10.0; in.phi = 90.0;
    for (k = 0; k < 10; ++k) {
        v_switch_step(&s, &in, &out);
        if (out.mode == (double)v_switch_MODE_turn) turned = 1;
    }
    in.dist = 0.5;
    v_switch_step(&s, &in, &out);
    return turned && out.mode == (double)v_switch_MODE_stop && out.v_left == 0.0 ? 0 : 1;
}
""")
    subprocess.run([*cbuild.compiler(), *WARNINGS, "main.c", "v_switch.c", "-o", "main"],
                   cwd=tmp_path, check=True)
    assert subprocess.run([str(tmp_path / "main")], check=False).returncode == 0


# ----------------------------------------------------------------------------- sanitizers


def test_machine_suite_under_sanitizers(tmp_path):
    from test_c_sanitizers import SANITIZERS, asan_runtime, sanitizer_problem

    problem = sanitizer_problem()
    if problem is not None:
        pytest.skip(f"no sanitizer runtime: {problem}")
    cache = tmp_path / "cache"
    env = dict(os.environ, FBDSL_SANITIZE=SANITIZERS, FBDSL_CACHE=str(cache),
               LD_PRELOAD=asan_runtime(), ASAN_OPTIONS="detect_leaks=0:abort_on_error=1",
               UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-x", "-k",
         ("closed_loop or wrap_edges or avoidance or (random_switching_files and not "
          "hypothesis and not compile) or rules_switching or float_build"),
         str(Path(__file__).resolve())],
        cwd=ROOT, env=env, capture_output=True, text=True, check=False)
    tail = (proc.stdout + proc.stderr)[-4000:]
    assert proc.returncode == 0, tail
    assert " passed" in proc.stdout and "Sanitizer" not in proc.stderr, tail
    libs = sorted(cache.glob("*.so"))
    assert len(libs) >= 24, tail                    # switch, rules/, random files
    for lib in libs[:3] + libs[-3:]:
        needed = subprocess.run(["readelf", "-d", str(lib)], capture_output=True, text=True,
                                check=True).stdout
        assert "libasan" in needed and "libubsan" in needed, lib
