"""The paper's claims, one test each, on the pymunk harness (slow: full scenario runs).

Runs are cached for the module, so every (controller, scenario, parameters, seed, backend)
is simulated once.  The claims run on the C backend (the fastest); the backend test checks
NumPy against it on every scenario.  Claims the model does not reproduce are strict xfails
whose reason gives the measured numbers: if the model changes and they start to hold, the
suite says so.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path
from statistics import mean

import pytest

from fbdsl.backends import evaluator
from fbdsl.lang.frontend import compile_file
from fbdsl.sim.run import RunResult, simulate
from fbdsl.sim.scenario import load_scenario

pytestmark = pytest.mark.slow

RULES = Path(__file__).resolve().parent.parent / "rules"
FB, TYPICAL = "koala_fb", "typical_fuzzy"
BACKEND = "c"
COMPARE_SEEDS = (0, 1, 2)
KS = range(7)


@functools.cache
def _evaluator(name: str, backend: str):
    return evaluator(compile_file(RULES / f"{name}.rules"), backend)


@functools.cache
def run(name: str, scenario: str, seed: int = 0, backend: str = BACKEND,
        k: int | None = None) -> RunResult:
    ev = _evaluator(name, backend)
    sc = load_scenario(scenario, None if k is None else {"k": k})
    return simulate(ev.controller, sc, backend=backend, seed=seed, ev=ev)


def _front(sample: dict, result: RunResult, side: str) -> float:
    names = [s["name"] for s in result.sensors if s["side"] == side and s["area"] == "I"]
    return min(sample["d"][n] for n in names)


# ----------------------------------------------------------------------------- claims


def test_static_fb_reaches_the_goal_without_collision():
    """Fig 15: F-B reaches the goal, no collision, 61.1 s (accepted: 40-90 s)."""
    m = run(FB, "static").metrics
    assert m["success"] and m["collisions"] == 0
    assert 40.0 <= m["time_s"] <= 90.0


def test_dynamic_fb_backs_up_from_the_cylinder_and_reaches_the_goal():
    """Fig 16: slows, draws back (both motors negative) as the cylinder comes close,
    avoids it, reaches the goal (75.6 s) with no collision."""
    res = run(FB, "dynamic")
    assert res.metrics["success"] and res.metrics["collisions"] == 0
    started = res.movers[0]["started_s"]
    assert started is not None
    backing = [s for s in res.trajectory
               if s["t"] >= started and s["v_left"] < 0 and s["v_right"] < 0
               and _front(s, res, "left") < 0.5 and _front(s, res, "right") < 0.5]
    assert backing, "never drew back with the cylinder close in front"


def test_compare_fb_is_faster_and_cheaper_than_the_typical_navigator():
    """Figs 17-18: same start, goal and base speed; F-B 64.2 s vs typical 133.7 s.
    Accepted: F-B time <= 0.7 x typical (mean over seeds) and F-B energy lower."""
    fb = [run(FB, "compare", seed).metrics for seed in COMPARE_SEEDS]
    ty = [run(TYPICAL, "compare", seed).metrics for seed in COMPARE_SEEDS]
    assert all(m["success"] for m in fb + ty)
    assert mean(m["time_s"] for m in fb) <= 0.7 * mean(m["time_s"] for m in ty)
    for f, t in zip(fb, ty):
        assert f["energy_j"] < t["energy_j"]


def test_insertions_fb_battery_drop_below_typical_at_every_k():
    """Fig 21 (bottom): F-B's battery drop stays below the typical navigator's."""
    for k in KS:
        fb, ty = run(FB, "insertions", k=k).metrics, run(TYPICAL, "insertions", k=k).metrics
        assert fb["success"] and ty["success"], k
        assert fb["battery_drop_mv"] < ty["battery_drop_mv"], k


@pytest.mark.xfail(strict=True, reason=(
    "not reproduced: k=0->6 the typical navigator's time grows by about 40 s and F-B's by "
    "about 33 s (ratio ~1.2; the paper's Fig 21 shows ~60 s vs ~0): with a box 150 mm "
    "ahead F-B's front sensors are NEAR on both sides, both motors drop to about zero or "
    "below and it creeps until the box is taken away (~5 s per insertion; a seeded "
    "placement jitter of 60 mm / 15 deg gives the same)"))
def test_insertions_typical_time_grows_twice_as_much_as_fb():
    """Fig 21 (top): the typical navigator's time grows with k, F-B's hardly."""
    def growth(name):
        return run(name, "insertions", k=6).metrics["time_s"] - \
            run(name, "insertions", k=0).metrics["time_s"]

    assert growth(TYPICAL) >= 2.0 * growth(FB)


def test_insertions_fb_average_path_speed_per_k(capsys):
    """Paper: F-B's time 'mainly depends on the travelled distance'.  Report its average
    path speed per k (printed); the model's falls with k — see the xfail above."""
    rows = []
    for k in KS:
        m = run(FB, "insertions", k=k).metrics
        assert m["avg_speed_mm_s"] == pytest.approx(m["path_length_mm"] / m["time_s"],
                                                    rel=1e-3)
        rows.append((k, m["time_s"], m["path_length_mm"], m["avg_speed_mm_s"]))
    with capsys.disabled():
        print("\nF-B insertions: k, time_s, path_mm, avg path speed mm/s")
        for row in rows:
            print(f"  {row[0]}  {row[1]:7.2f}  {row[2]:7.0f}  {row[3]:6.1f}")
    speeds = [r[3] for r in rows]
    assert max(speeds) > min(speeds) > 0


def test_typical_navigator_is_competent():
    """The baseline is a fair one: it reaches the goal without collision in static,
    dynamic, compare and every insertions run."""
    runs = [run(TYPICAL, "static"), run(TYPICAL, "dynamic")]
    runs += [run(TYPICAL, "compare", seed) for seed in COMPARE_SEEDS]
    runs += [run(TYPICAL, "insertions", k=k) for k in KS]
    failed = [(r.scenario.name, dict(r.scenario.params), r.seed) for r in runs
              if not r.metrics["success"]]
    assert not failed


def test_corridor_fb_oscillates_side_to_side():
    """Fig 23: in a corridor F-B oscillates (any perturbation changes a motor's speed);
    the watch-turn-go navigator goes straight through."""
    fb, ty = run(FB, "corridor").metrics, run(TYPICAL, "corridor").metrics
    assert fb["corridor_length_mm"] > 900 and ty["corridor_length_mm"] > 900
    assert fb["lateral_oscillation_per_m"] > 0
    assert fb["corridor_wiggle_deg_per_m"] > 3 * max(ty["corridor_wiggle_deg_per_m"], 10.0)


def test_near_goal_fb_circles_and_never_reaches_the_goal():
    """Fig 26: F-B cannot turn on the spot, so it circles a goal close to its side."""
    assert not run(FB, "near_goal").metrics["reached"]


# ----------------------------------------------------------------------------- harness


@pytest.mark.parametrize("scenario,k", [("static", None), ("dynamic", None),
                                        ("compare", None), ("insertions", 3),
                                        ("corridor", None), ("near_goal", None)])
@pytest.mark.parametrize("name", [FB, TYPICAL])
def test_numpy_and_c_backends_give_the_same_run(name, scenario, k):
    c, np_ = run(name, scenario, backend="c", k=k), run(name, scenario, backend="numpy", k=k)
    assert c.metrics == np_.metrics
    dx = c.final_xy[0] - np_.final_xy[0]
    dy = c.final_xy[1] - np_.final_xy[1]
    assert (dx * dx + dy * dy) ** 0.5 <= 1.0


def test_same_seed_same_json_and_the_seed_matters():
    def fresh(seed):
        ev = evaluator(compile_file(RULES / f"{FB}.rules"), BACKEND)
        res = simulate(ev.controller, load_scenario("dynamic"), BACKEND, seed, ev=ev)
        return json.dumps(res.to_json(), sort_keys=True)

    first = fresh(7)
    assert fresh(7) == first
    assert fresh(8) != first
