"""Scenario events during a run: moving obstacles' triggers and obstacle insertions."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pymunk

from fbdsl.sim.robot import Koala
from fbdsl.sim.scenario import InsertionSpec, Point
from fbdsl.sim.world import World

PLACE_MARGIN_MM = 20.0   # an insertion is only placed where it touches nothing


@dataclass
class Insertions:
    """Puts the scenario's insertion obstacle in front of the robot, one at a time.

    Insertion i is due once the robot has covered ``fractions[i]`` of the initial
    straight-line distance to the goal and ``gap_s`` has passed since the previous one was
    taken away.  It is placed ``ahead_mm`` in front of the robot's front face, square to its
    heading, only where it touches nothing (else it waits for the next period), and taken
    away ``hold_s`` later.  ``log`` records every placement for results and figures.
    """

    spec: InsertionSpec
    goal: Point
    initial_distance: float
    rng: np.random.Generator
    fractions: tuple[float, ...] = ()
    done: int = 0
    current: pymunk.Shape | None = None
    placed_at: float = 0.0
    removed_at: float = -math.inf
    log: list[dict[str, Any]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.fractions = self.spec.fractions()

    def update(self, t: float, world: World, robot: Koala) -> None:
        """Remove the current obstacle when its time is up; place the next when due."""
        if self.current is not None:
            if t - self.placed_at >= self.spec.hold_s:
                world.remove_obstacle(self.current)
                self.current = None
                self.removed_at = t
                self.log[-1]["removed_s"] = t
            return
        if self.done >= len(self.fractions) or t - self.removed_at < self.spec.gap_s:
            return
        x, y = robot.xy
        progress = 1.0 - math.hypot(self.goal[0] - x, self.goal[1] - y) / self.initial_distance
        if progress < self.fractions[self.done]:
            return
        ob = self.spec.obstacle
        depth = ob.radius if ob.shape == "circle" else 0.5 * ob.size[0]
        reach = 0.5 * robot.geometry.body_mm + self.spec.ahead_mm + depth
        theta = robot.heading
        side, turn = self.rng.normal(0.0, 1.0, 2)      # drawn even with no jitter
        side = self.spec.lateral_offset_mm + side * self.spec.lateral_jitter_mm
        turn = math.radians(self.spec.angle_deg + turn * self.spec.angle_jitter_deg)
        pos = (x + reach * math.cos(theta) - side * math.sin(theta),
               y + reach * math.sin(theta) + side * math.cos(theta))
        shape = world.add_obstacle(ob, pos, theta + turn)
        if not world.is_free(shape, PLACE_MARGIN_MM):
            world.remove_obstacle(shape)
            return
        self.current = shape
        self.placed_at = t
        self.done += 1
        self.log.append({"placed_s": t, "x": pos[0], "y": pos[1],
                         "heading_deg": math.degrees(theta + turn), "removed_s": None})
