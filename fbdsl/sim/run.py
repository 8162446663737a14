"""One simulated run: a compiled controller drives the Koala through a scenario.

The loop, per control period (``control_period_s``, default 50 ms):

1. sense — the IR ring (noise from the seeded generator) and the odometry target angle φ;
2. act — the executor turns the reading taken ``latency_periods`` ago into wheel commands;
3. record a trajectory sample; fire scenario events (moving-obstacle triggers, insertions);
4. simulate the period in ``physics_dt_s`` steps (default 5 ms): wheels slew, pymunk steps,
   odometry and battery integrate, contacts are counted.

The run ends when the robot's true centre is within the goal radius, or at the time limit.
Inputs the harness offers a controller: every sensor by name (d in [0, 1]), ``phi``
(degrees, positive = goal to the left) and ``goal_dist`` (mm), both from odometry.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from fbdsl.backends import evaluator as make_evaluator
from fbdsl.evaluator import Evaluator
from fbdsl.ir import Controller
from fbdsl.sim.battery import Battery
from fbdsl.sim.events import Insertions
from fbdsl.sim.executor import _wrap_deg, make_executor
from fbdsl.sim.metrics import compute_metrics, switch_log
from fbdsl.sim.robot import Geometry, Koala
from fbdsl.sim.scenario import Scenario
from fbdsl.sim.sensors import IRRing
from fbdsl.sim.world import World


@dataclass
class RunResult:
    """Everything a run produced; ``to_json`` gives the documented JSON document."""

    scenario: Scenario
    controller: str
    backend: str
    seed: int
    metrics: dict[str, Any]
    trajectory: list[dict[str, Any]]
    sensors: list[dict[str, Any]]
    insertions: list[dict[str, Any]] = field(default_factory=list)
    movers: list[dict[str, Any]] = field(default_factory=list)
    final_xy: tuple[float, float] = (0.0, 0.0)
    body_mm: float = 320.0
    switches: list[dict[str, Any]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The JSON document of ``fbdsl simulate --json`` (issue 4), plus ``config``:
        the sensing, robot and battery models the run used, and its scenario events."""
        sc = self.scenario
        return {
            "scenario": sc.name,
            "controller": self.controller,
            "backend": self.backend,
            "seed": self.seed,
            "control_period_s": sc.control_period_s,
            "physics_dt_s": sc.physics_dt_s,
            "metrics": self.metrics,
            "trajectory": self.trajectory,
            "switches": self.switches,
            "config": {
                "params": dict(sc.params),
                "sensing": asdict(sc.sensing),
                "robot": asdict(sc.robot),
                "battery": asdict(sc.battery),
                "insertions": self.insertions,
                "movers": self.movers,
            },
        }


def _round(v: float) -> float:
    return round(v, 4)


def simulate(ctl: Controller, scenario: Scenario, backend: str = "numpy", seed: int = 0,
             ev: Evaluator | None = None) -> RunResult:
    """Run ``ctl`` (compiled on ``backend`` unless an evaluator is given) in ``scenario``."""
    ev = ev if ev is not None else make_evaluator(ctl, backend)
    sc = scenario
    rng = np.random.default_rng(seed)
    world = World(sc)
    geometry = Geometry.from_controller(ctl, sc.robot)
    robot = Koala(world, geometry, sc.robot, sc.start, sc.start_heading_deg)
    ring = IRRing(ctl, sc.sensing, rng)
    executor = make_executor(ev)
    battery = Battery(sc.battery, sc.robot.mass_kg, geometry.track_mm)
    gx, gy = sc.goal
    # A separate stream for the person placing obstacles, so sensor noise does not
    # depend on whether a scenario has insertions.
    insertions = Insertions(sc.insertions, sc.goal,
                            math.hypot(gx - sc.start[0], gy - sc.start[1]),
                            np.random.default_rng([seed, 1]))
    substeps = max(1, round(sc.control_period_s / sc.physics_dt_s))
    dt = sc.control_period_s / substeps
    pending: deque[dict[str, float]] = deque()
    command = (0.0, 0.0)
    trajectory: list[dict[str, Any]] = []
    reached = False
    t = 0.0
    tick = 0
    max_ticks = round(sc.time_limit_s / sc.control_period_s)
    while True:
        x, y = robot.xy
        goal_mm = math.hypot(gx - x, gy - y)
        if goal_mm <= sc.goal_radius_mm:
            reached = True
        odo = robot.odometry
        odo_heading = math.degrees(odo.theta)
        phi = _wrap_deg(math.degrees(math.atan2(gy - odo.y, gx - odo.x)) - odo_heading)
        reading = ring.read(world, robot)
        reading["phi"] = phi
        reading["goal_dist"] = math.hypot(gx - odo.x, gy - odo.y)
        pending.append(reading)
        mode = "wait"
        if len(pending) > sc.sensing.latency_periods:
            step = executor.step(pending.popleft(), odo_heading, sc.control_period_s)
            command = (robot.quantize(step.v_left), robot.quantize(step.v_right))
            mode = step.mode
        trajectory.append({
            "t": _round(t), "x": _round(x), "y": _round(y),
            "heading_deg": _round(math.degrees(robot.heading)),
            "phi_deg": _round(phi), "goal_mm": _round(goal_mm),
            "v_left": _round(command[0]), "v_right": _round(command[1]),
            "mode": mode,
            "clearance_mm": _round(world.min_clearance(robot.shape)),
            "collisions": world.collisions,
            "d": {name: _round(reading[name]) for name in ring.names},
        })
        if reached or tick >= max_ticks:
            break
        for mover in world.movers:
            mover.trigger(t, robot.xy)
        insertions.update(t, world, robot)
        for _ in range(substeps):
            for mover in world.movers:
                mover.step(dt, robot.shape)
            robot.drive(command, dt)
            world.space.step(dt)
            robot.after_step(dt)
            battery.step(robot.wheels, robot.accel, dt)
        tick += 1
        t = tick * sc.control_period_s
    metrics = compute_metrics(trajectory, sc, reached, world.collisions, battery)
    switches: list[dict[str, Any]] = []
    if ctl.machine is not None:
        switches = switch_log(trajectory, {m.name for m in ctl.machine.modes})
        metrics["switches"] = len(switches)
    sensors = [{"name": s.name, "side": s.side.value, "area": s.area.value} for s in ctl.sensors]
    movers = [{"path": [list(p) for p in m.spec.path], "labels": list(m.spec.labels),
               "trigger_at": list(m.spec.trigger_at), "trigger_label": m.spec.trigger_label,
               "started_s": m.started_at} for m in world.movers]
    return RunResult(sc, ctl.name, ev.backend, seed, metrics, trajectory, sensors,
                     insertions.log, movers, robot.xy, geometry.body_mm, switches)
