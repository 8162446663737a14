"""The paper's §5 claims about switching controllers, on the pymunk harness (slow).

Controllers: rules/koala_fb.rules (pure F–B), rules/koala_fb_wall.rules (F–B + wall
following, Fig 24) and rules/koala_fb_improved.rules (F–B + the improved fuzzy navigator in
corridors and near the goal, Figs 25 and 27).  Runs are cached for the module.  The
switching controllers run on the reference mode machine (``ref``, the semantics' living
definition); the NumPy and C machine backends are checked against it on every scenario
(same mode sequence, same switch times).  Claims the model does not reproduce are strict
xfails whose reason gives the measured numbers.
"""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

from fbdsl.backends import evaluator
from fbdsl.lang.frontend import compile_file
from fbdsl.sim.run import RunResult, simulate
from fbdsl.sim.scenario import load_scenario

pytestmark = pytest.mark.slow

RULES = Path(__file__).resolve().parent.parent / "rules"
FB, WALL, IMPROVED = "koala_fb", "koala_fb_wall", "koala_fb_improved"
SWITCHING = (WALL, IMPROVED)
#: Every scenario of the harness (insertions at k = 3: a placed box mid-run).
SCENARIOS = (("static", None), ("dynamic", None), ("compare", None), ("insertions", 3),
             ("corridor", None), ("near_goal", None))
REF = "ref"
PURE_FB_BACKEND = "numpy"   # pure F–B is stateless: any backend (test_sim_paper checks them)
MACHINE_BACKENDS = ("numpy", "c")
UNAVAILABLE = "numpy/c machine backend not yet available"


@functools.cache
def _evaluator(name: str, backend: str):
    return evaluator(compile_file(RULES / f"{name}.rules"), backend)


@functools.cache
def run(name: str, scenario: str, backend: str | None = None, k: int | None = None,
        seed: int = 0) -> RunResult:
    backend = backend or (PURE_FB_BACKEND if name == FB else REF)
    ev = _evaluator(name, backend)
    sc = load_scenario(scenario, None if k is None else {"k": k})
    return simulate(ev.controller, sc, backend=backend, seed=seed, ev=ev)


def _metres(res: RunResult) -> float:
    return res.metrics["path_length_mm"] / 1000.0


# ----------------------------------------------------------------------------- corridor


def test_corridor_all_three_pass_without_collision(capsys):
    """Figs 23-25: F–B, F–B + wall following and F–B + improved all get through.  Prints
    the corridor metrics of the three (the lateral oscillation is reported, not a claim)."""
    rows = [(name, run(name, "corridor").metrics) for name in (FB, WALL, IMPROVED)]
    with capsys.disabled():
        print("\ncorridor: controller, wiggle deg/m, lateral osc /m, switches, time s, success")
        for name, m in rows:
            print(f"  {name:<18} {m['corridor_wiggle_deg_per_m']:7.1f} "
                  f"{m['lateral_oscillation_per_m']:6.2f} {m.get('switches', 0):3d} "
                  f"{m['time_s']:7.2f} {m['success']}")
    for name, m in rows:
        assert m["success"] and m["collisions"] == 0, name
        assert m["corridor_length_mm"] > 900, name      # it really went through it


def test_corridor_wall_following_halves_the_wiggle():
    """Fig 24: with wall following in the corridor the oscillation 'has been greatly
    alleviated': F–B's corridor wiggle is at least twice that of F–B + wall following."""
    fb = run(FB, "corridor").metrics["corridor_wiggle_deg_per_m"]
    wall = run(WALL, "corridor").metrics["corridor_wiggle_deg_per_m"]
    assert fb >= 2.0 * wall


def test_corridor_improved_fuzzy_halves_the_wiggle():
    """Fig 25: with the improved fuzzy navigator in the corridor the path is 'smooth as
    desired': F–B's corridor wiggle is at least twice that of F–B + improved fuzzy."""
    fb = run(FB, "corridor").metrics["corridor_wiggle_deg_per_m"]
    improved = run(IMPROVED, "corridor").metrics["corridor_wiggle_deg_per_m"]
    assert fb >= 2.0 * improved


def test_corridor_switches_in_and_out_of_the_corridor():
    """The corridor condition fires inside the marked corridor, not before it."""
    corridor = load_scenario("corridor").corridor
    assert corridor is not None
    for name in SWITCHING:
        res = run(name, "corridor")
        entries = [s for s in res.switches if s["from"] == "fb"]
        assert entries, name
        assert corridor.offset((entries[0]["x"], entries[0]["y"])) is not None, name


# ----------------------------------------------------------------------------- near goal


def test_near_goal_fb_circles_and_fails():
    """Fig 26: F–B cannot turn on the spot, so it circles a goal close to its side and
    never reaches it within the time limit."""
    m = run(FB, "near_goal").metrics
    assert not m["reached"]
    assert abs(m["winding"]) >= 1.0


def test_near_goal_switch_reaches_the_goal():
    """Fig 27: with the near-goal switch (F–B -> improved fuzzy) the robot reaches it."""
    res = run(IMPROVED, "near_goal")
    assert res.metrics["success"] and res.metrics["collisions"] == 0
    assert [(s["from"], s["to"]) for s in res.switches][:1] == [("fb", "nav")]


OPEN_FIELD = """
name = "near_goal_open"
description = "near_goal's start and goal, nothing within sensor range of the loop"
[sim]
time_limit_s = 120
[arena]
size = [6000, 6000]
[start]
x = 3000
y = 3000
heading_deg = 0
[goal]
x = 3000
y = 3300
radius = 100
"""


def test_fb_circles_a_side_goal_in_an_open_field(tmp_path):
    """Model diagnostic, not a paper claim: the F–B rule base itself does circle a goal
    300 mm to its side when nothing perturbs the loop (Fig 26's mechanism), and the
    near-goal switch reaches that goal."""
    path = tmp_path / "near_goal_open.toml"
    path.write_text(OPEN_FIELD)
    sc = load_scenario(str(path))
    ev = _evaluator(FB, PURE_FB_BACKEND)
    fb = simulate(ev.controller, sc, backend=PURE_FB_BACKEND, ev=ev).metrics
    assert not fb["reached"] and abs(fb["winding"]) >= 1.0
    ev = _evaluator(IMPROVED, REF)
    assert simulate(ev.controller, sc, backend=REF, ev=ev).metrics["success"]


# ----------------------------------------------------------------------------- still good


@pytest.mark.parametrize("scenario", ["static", "dynamic"])
@pytest.mark.parametrize("name", SWITCHING)
def test_switching_controllers_still_pass_static_and_dynamic(name, scenario):
    m = run(name, scenario).metrics
    assert m["success"] and m["collisions"] == 0


# No chattering.  Each switch out of a mode needs its dwell (2 s) and each corridor entry
# its 'after' (1 s); a corridor, a gap between obstacles or the goal's vicinity is entered
# once and left once, and in these scenarios such places are more than a metre apart along
# the path.  So at most 2 switches per metre travelled, plus 2 for the goal (its vicinity,
# then halt) - a supervisor that chatters at a wall or a vicinity edge (a switch every
# dwell, i.e. every ~0.1 m at F–B's speeds) exceeds it many times over.
SWITCHES_PER_M = 2.0
GOAL_SWITCHES = 2


@pytest.mark.parametrize("scenario,k", SCENARIOS)
@pytest.mark.parametrize("name", SWITCHING)
def test_no_chattering(name, scenario, k):
    res = run(name, scenario, k=k)
    n = res.metrics["switches"]
    assert n == len(res.switches)
    assert n <= SWITCHES_PER_M * _metres(res) + GOAL_SWITCHES, res.switches


# ----------------------------------------------------------------------------- backends


def _machine_evaluator_or_skip(name: str, backend: str):
    try:
        return _evaluator(name, backend)
    except NotImplementedError:
        pytest.skip(UNAVAILABLE)


@pytest.mark.parametrize("scenario,k", SCENARIOS)
@pytest.mark.parametrize("name", SWITCHING)
@pytest.mark.parametrize("backend", MACHINE_BACKENDS)
def test_backends_give_the_reference_mode_sequence_and_switch_times(backend, name, scenario,
                                                                    k):
    _machine_evaluator_or_skip(name, backend)
    ref = run(name, scenario, k=k)
    other = run(name, scenario, backend=backend, k=k)
    assert [(s["t"], s["from"], s["to"]) for s in other.switches] == \
        [(s["t"], s["from"], s["to"]) for s in ref.switches]
    assert [s["mode"] for s in other.trajectory] == [s["mode"] for s in ref.trajectory]
