"""The objective ``fbdsl tune`` minimises, over the runs (scenarios x seeds) of one trial.

    J = B + (P_fail * failed + P_coll * collisions) / runs

* ``B`` (``--objective``): ``time`` the mean ``time_s`` of the successful runs (seconds);
  ``energy`` their mean ``energy_j`` (joules); ``time+energy`` the mean time plus
  ``--energy-weight`` (s/J, default 0.1) times the mean energy.  With no successful run,
  ``B`` is the same mean over all runs (for a failure ``time_s`` is the time simulated).
* ``failed`` counts the runs that did not succeed (not reached, or reached after a
  collision: a run with a collision is never a success); ``collisions`` is the sum of the
  runs' contacts begun.  The penalties (``--fail-penalty``, default 200, and
  ``--collision-penalty``, default 50, in the units of ``B``) are per failed run and per
  collision, averaged over the runs, so J is comparable between run counts.
* ``--no-collisions`` makes collisions a hard constraint: a trial with any collision is
  infeasible (recorded as failed, not told to the sampler as a value).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

KINDS = ("time", "energy", "time+energy")

#: The per-run metrics a tuning report keeps (the rest stay in the simulator's JSON).
RUN_FIELDS = ("success", "reached", "time_s", "collisions", "energy_j", "path_length_mm")


@dataclass(frozen=True)
class Objective:
    """The documented combination of a trial's run metrics (see the module docstring)."""

    kind: str = "time"
    fail_penalty: float = 200.0
    collision_penalty: float = 50.0
    energy_weight: float = 0.1
    hard_collisions: bool = False

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"objective must be one of {', '.join(KINDS)}, got {self.kind!r}")

    def describe(self) -> str:
        """One line saying what J is, for headers and reports."""
        base = {"time": "mean time (s) of successful runs",
                "energy": "mean energy (J) of successful runs",
                "time+energy": f"mean time (s) + {self.energy_weight:g} s/J x mean energy "
                               "of successful runs"}[self.kind]
        hard = "; any collision makes a trial infeasible" if self.hard_collisions else ""
        return (f"{base} + {self.fail_penalty:g} per failed run + "
                f"{self.collision_penalty:g} per collision, averaged over runs{hard}")

    def to_json(self) -> dict[str, Any]:
        """The settings, plus the one-line description."""
        return {**asdict(self), "definition": self.describe()}

    def _base(self, runs: Sequence[Mapping[str, Any]]) -> float:
        def mean(key: str) -> float:
            return sum(float(r[key]) for r in runs) / len(runs)

        if self.kind == "time":
            return mean("time_s")
        if self.kind == "energy":
            return mean("energy_j")
        return mean("time_s") + self.energy_weight * mean("energy_j")

    def summary(self, runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
        """J and its parts for the metrics of a trial's runs (at least one)."""
        if not runs:
            raise ValueError("an objective needs at least one run")
        ok = [r for r in runs if r["success"]]
        failed = len(runs) - len(ok)
        collisions = sum(int(r["collisions"]) for r in runs)
        base = self._base(ok or runs)
        value = base + (self.fail_penalty * failed
                        + self.collision_penalty * collisions) / len(runs)
        times = [float(r["time_s"]) for r in ok]
        return {
            "value": value, "runs": len(runs), "successes": len(ok), "failed": failed,
            "collisions": collisions,
            "mean_time_s": sum(times) / len(times) if times else None,
            "mean_energy_j": (sum(float(r["energy_j"]) for r in ok) / len(ok)) if ok else None,
            "feasible": not (self.hard_collisions and collisions),
        }


def run_record(scenario: str, seed: int, metrics: Mapping[str, Any]) -> dict[str, Any]:
    """What a report keeps of one run."""
    return {"scenario": scenario, "seed": seed, **{k: metrics[k] for k in RUN_FIELDS}}


def per_scenario(runs: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Scenario -> runs, successes, collisions and mean time of its successful runs."""
    out: dict[str, dict[str, Any]] = {}
    for name in dict.fromkeys(r["scenario"] for r in runs):
        mine = [r for r in runs if r["scenario"] == name]
        times = [float(r["time_s"]) for r in mine if r["success"]]
        out[name] = {"runs": len(mine), "successes": len(times),
                     "collisions": sum(int(r["collisions"]) for r in mine),
                     "mean_time_s": sum(times) / len(times) if times else None}
    return out
