"""Turning a controller's results into wheel-speed commands, one control period at a time.

Two kinds of controller, told apart by their result names (one table, below):

* ``v_left, v_right`` — direct drive (the Fuzzy–Braitenberg controller): the results are
  the motor speeds.
* ``steer, speed`` — the typical fuzzy navigator's watch–turn–go (docs/reference-model.md §3,
  paper Fig 1):
  each period the robot *watches* (evaluates the rules: a steering angle, degrees, positive
  = left, and a forward speed); if the angle exceeds the dead band it *turns* in place (zero
  radius, wheels ±turn_speed) until its odometry heading is within the tolerance of the
  new direction, without re-evaluating; then it *goes* straight with both motors equal.
  After a turn decided while blocked (the rules' speed was 0: an avoidance turn) it goes
  for at least ``go_step`` seconds before it may turn again — it commits to moving away
  (still evaluating every period and taking the speed from the rules, so it stops when
  blocked again, and a stopped robot may turn at once); otherwise each period is a new
  watch.  The
  parameters are constants of the .rules file (``turn_speed``, ``turn_tolerance``,
  ``turn_deadband``, ``go_step``; ``track`` from the robot description), not Python values.
  A turn that an obstacle blocks (still unfinished after twice its nominal duration plus
  half a second, as a motor controller's stall detection would tell) is given up and the
  robot goes instead.

Each step reports a mode id ("drive", "watch", "turn", "go") that the trajectory records,
so later mode machines (switching, issue 5) can add their own.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from fbdsl.evaluator import Evaluator
from fbdsl.ir import Controller


class ExecutorError(ValueError):
    """A controller that no executor knows how to drive."""


def _wrap_deg(a: float) -> float:
    """Wrap an angle to (-180, 180]."""
    a = math.fmod(a, 360.0)
    if a > 180.0:
        a -= 360.0
    elif a <= -180.0:
        a += 360.0
    return a


def _scalar(out: Mapping[str, object], name: str) -> float:
    return float(out[name][0])  # type: ignore[index]


@dataclass
class Step:
    """One period's wheel command and what produced it."""

    v_left: float
    v_right: float
    mode: str
    outputs: dict[str, float]


class DirectDrive:
    """Results are the motor speeds (``v_left``, ``v_right``)."""

    kind = "direct"

    def __init__(self, ev: Evaluator) -> None:
        self.ev = ev

    def step(self, reading: Mapping[str, float], odo_heading_deg: float,
             period_s: float) -> Step:
        out = self.ev.evaluate(reading)
        v_left, v_right = _scalar(out, "v_left"), _scalar(out, "v_right")
        return Step(v_left, v_right, "drive", {"v_left": v_left, "v_right": v_right})


class WatchTurnGo:
    """The typical navigator's executor; state (phase, target heading, speed) explicit."""

    kind = "watch_turn_go"
    PARAMS = ("turn_speed", "turn_tolerance", "turn_deadband", "go_step")

    def __init__(self, ev: Evaluator) -> None:
        self.ev = ev
        consts = dict(ev.controller.constants)
        missing = [p for p in self.PARAMS if p not in consts]
        if missing:
            raise ExecutorError(
                f"controller '{ev.controller.name}' has results steer/speed (watch-turn-go) "
                f"but lacks the constant(s) {', '.join(missing)}")
        self.turn_speed = float(consts["turn_speed"])
        self.tolerance = float(consts["turn_tolerance"])
        self.deadband = float(consts["turn_deadband"])
        self.go_step = float(consts["go_step"])
        track = float(consts.get("track", 285.0))
        self.turn_rate = math.degrees(2.0 * self.turn_speed / track)   # deg/s in place
        self.turn_left = 0.0      # seconds before a blocked turn is given up
        self.blocked = False      # the current turn was decided with speed 0 (avoidance)
        self.phase = "watch"
        self.go_left = 0.0        # seconds of going still owed after the last turn
        self.target_deg = 0.0
        self.last = {"steer": 0.0, "speed": 0.0}

    def step(self, reading: Mapping[str, float], odo_heading_deg: float,
             period_s: float) -> Step:
        if self.phase == "turn":
            err = _wrap_deg(self.target_deg - odo_heading_deg)
            self.turn_left -= period_s
            if abs(err) > self.tolerance and self.turn_left > 0.0:
                return self._turn(err)
            self.phase = "go"
            self.go_left = self.go_step if self.blocked else 0.0
        out = self.ev.evaluate(reading)
        steer, speed = _scalar(out, "steer"), _scalar(out, "speed")
        self.last = {"steer": steer, "speed": speed}
        going = self.go_left > 0.0 and speed > 0.0
        self.go_left -= period_s
        if not going and abs(steer) > self.deadband:
            self.phase = "turn"
            self.target_deg = odo_heading_deg + steer
            self.blocked = speed <= 0.0
            self.turn_left = 2.0 * abs(steer) / self.turn_rate + 0.5
            return self._turn(steer)
        self.phase = "go"
        return Step(speed, speed, "go", dict(self.last))

    def _turn(self, err: float) -> Step:
        w = self.turn_speed if err > 0 else -self.turn_speed
        return Step(-w, w, "turn", dict(self.last))


def machine_inputs(reading: Mapping[str, float], odo_heading_deg: float,
                   period_s: float) -> dict[str, float]:
    """What the harness gives a switching controller: the reading plus ``dt`` and
    ``heading`` (odometry, wrapped to (-180, 180] to fit a heading input's universe)."""
    return {**reading, "dt": period_s, "heading": _wrap_deg(odo_heading_deg)}


class MachineDrive:
    """A switching controller (modes, compiled with its state): one ``step`` per period.

    The harness supplies ``dt`` (the control period) and ``heading`` (odometry, degrees)
    besides the sensors, ``phi`` and ``goal_dist``; the step's ``mode`` result names the
    active mode."""

    kind = "machine"

    def __init__(self, ev: Evaluator) -> None:
        machine = ev.controller.machine
        if machine is None or not hasattr(ev, "step"):
            raise ExecutorError(f"controller '{ev.controller.name}' is not a switching "
                                "controller (or its backend cannot step one)")
        self.ev = ev
        self.names = [m.name for m in machine.modes]
        self.state = ev.new_state(1)  # type: ignore[attr-defined]

    def step(self, reading: Mapping[str, float], odo_heading_deg: float,
             period_s: float) -> Step:
        inputs = machine_inputs(reading, odo_heading_deg, period_s)
        out = self.ev.step(self.state, inputs)  # type: ignore[attr-defined]
        v_left, v_right = _scalar(out, "v_left"), _scalar(out, "v_right")
        mode = self.names[int(_scalar(out, "mode"))]
        return Step(v_left, v_right, mode, {"v_left": v_left, "v_right": v_right})


#: result names -> executor; the first whose names a controller has wins.
EXECUTORS: tuple[tuple[frozenset[str], Callable[[Evaluator], DirectDrive | WatchTurnGo]], ...] = (
    (frozenset({"v_left", "v_right"}), DirectDrive),
    (frozenset({"steer", "speed"}), WatchTurnGo),
)


def make_executor(ev: Evaluator) -> DirectDrive | WatchTurnGo | MachineDrive:
    """The executor for the evaluator's controller, chosen by its result names."""
    ctl: Controller = ev.controller
    if ctl.machine is not None:
        return MachineDrive(ev)
    names = set(ctl.result_names)
    for needed, cls in EXECUTORS:
        if needed <= names:
            return cls(ev)
    raise ExecutorError(
        f"controller '{ctl.name}' has results {', '.join(ctl.result_names)}; the harness "
        "drives controllers with results v_left/v_right (direct) or steer/speed "
        "(watch-turn-go)")
