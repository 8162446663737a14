"""``fbdsl tune``: optimise a controller's constants against scenarios, locally or on Dask.

    fbdsl tune RULES --scenario static,compare [--param a0=0.3:0.9 ...]
        [--constraint 'V0 <= 0.5*Vmax'] [--objective time|energy|time+energy]
        --trials 100 --seeds 3 [--holdout N] [--sampler tpe|cmaes|random] [--seed S]
        [--batch 8] [--workers N | --executor dask --scheduler ADDR]
        --out tuned.rules | --emit overrides   --report tune.json [--plot tune.png]
        [--study tune.db] [--resume]

* Optuna suggests trials in batches (ask and tell).  Every trial's values go through the
  file's checker as overrides (:func:`fbdsl.lang.frontend.check_file`); a trial that makes
  the file invalid, or violates a ``--constraint``, is recorded as failed with its
  diagnostic and never simulated.  The others become one :class:`fbdsl.sim.batch.Task`
  each (all its scenarios x seeds stepped together) and a batch runs through the same
  executors as ``fbdsl sweep`` (:func:`fbdsl.tools.sweep.local_results`,
  :func:`~fbdsl.tools.sweep.dask_results`).  Results are told in trial order once the
  batch is done, so the sampler sees the same history whatever the completion order.
* Reproducible: the sampler of each batch is seeded from ``--seed`` and the batch's first
  trial number (CMA-ES replays the study's history with one seed), so a local run, a Dask
  run with the same ``--batch``, and a run stopped at a batch boundary and resumed all
  suggest the same trials.  Trial 0 is the file's own values (when inside the ranges).
* The objective is :class:`fbdsl.tools.tune_objective.Objective` over tuning seeds
  0..N-1; at the end the original and the best trial are both evaluated on those seeds and
  on ``--holdout`` fresh seeds (N.. N+H-1) never used in tuning.
* The study lives in a SQLite file (Optuna's RDB storage, default: the report's name with
  ``.db``): Ctrl-C marks the unfinished batch interrupted, writes the report, and
  ``--resume`` continues to ``--trials`` in total.
* Outputs never overwrite the input file or one it includes: ``--out`` gets the input with
  only the tuned values changed (:mod:`fbdsl.tools.tune_rewrite`), ``--emit overrides``
  prints a ``--set`` list instead; ``--report`` is the JSON of every trial; ``--plot``
  draws :mod:`fbdsl.tools.tune_plots`.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import shlex
import sys
import time
import warnings
from collections.abc import Iterator, Sequence
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from fbdsl.diagnostics import FbdslError
from fbdsl.tools.tune_objective import Objective, per_scenario, run_record
from fbdsl.tools.tune_space import (
    Constraint,
    Param,
    TuneError,
    override_texts,
    parse_constraint,
    resolve_params,
)

SAMPLERS = ("tpe", "cmaes", "random")
STUDY_NAME = "fbdsl-tune"
RECORD = "fbdsl"            # the trial user attribute holding fbdsl's record of it
INTERRUPTED = "interrupted"  # the study user attribute listing trials cut short


@dataclass
class TuneConfig:
    """Everything one ``fbdsl tune`` invocation was asked to do."""

    rules: str
    scenarios: Sequence[str]
    params: Sequence[str] | None = None
    constraints: Sequence[str] = ()
    objective: Objective = field(default_factory=Objective)
    trials: int = 100
    seeds: int = 3
    holdout: int | None = None
    sampler: str = "tpe"
    seed: int = 0
    batch: int = 8
    backend: str = "numpy"
    workers: int | None = None
    executor: str = "local"
    scheduler: str | None = None
    out: str | None = None
    emit: str = "rules"
    report: str = "tune.json"
    plot: str | None = None
    study: str | None = None
    resume: bool = False
    progress: bool = True

    @property
    def study_path(self) -> Path:
        return Path(self.study) if self.study else Path(self.report).with_suffix(".db")

    @property
    def tuning_seeds(self) -> list[int]:
        return list(range(self.seeds))

    @property
    def holdout_seeds(self) -> list[int]:
        n = self.seeds if self.holdout is None else self.holdout
        return list(range(self.seeds, self.seeds + n))


class Interrupted(Exception):
    """Ctrl-C during tuning: the study is kept; the report says how far it got."""


# ----------------------------------------------------------------------------- samplers


def batch_seed(seed: int, start: int) -> int:
    """The sampler seed of the batch whose first trial is number ``start``."""
    import numpy as np

    return int(np.random.SeedSequence([seed, start]).generate_state(1)[0])


def make_sampler(kind: str, seed: int, start: int, params: Sequence[Param],
                 x0: dict[str, float]) -> Any:
    """The Optuna sampler for one batch (see the module docstring on seeding)."""
    import optuna

    if kind == "tpe":
        return optuna.samplers.TPESampler(seed=batch_seed(seed, start), constant_liar=True)
    if kind == "random":
        return optuna.samplers.RandomSampler(seed=batch_seed(seed, start))
    if kind == "cmaes":
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", FutureWarning)   # deprecated in Optuna 4.9
                from optuna_integration import PyCmaSampler

                # The cma package (pycma) drives the search; ranges are scaled so sigma0
                # is a sixth of each range.  pycma takes seed 0 to mean "from the clock".
                return PyCmaSampler(x0=x0, sigma0=1 / 6, seed=seed + 1,
                                    cma_stds={p.name: p.hi - p.lo for p in params},
                                    n_startup_trials=1, warn_independent_sampling=False)
        except ImportError:
            raise TuneError("--sampler cmaes needs optuna-integration and cma: "
                            "pip install 'fbdsl[tune]'") from None
    raise TuneError(f"--sampler must be one of {', '.join(SAMPLERS)}, got {kind!r}")


# ----------------------------------------------------------------------------- evaluation


@dataclass
class Candidate:
    """A controller to evaluate: the trial (or original) it stands for and its values."""

    values: dict[str, float]
    texts: dict[str, str]
    ctl: Any = None                 # the compiled controller, None when it failed
    error: str | None = None        # the diagnostic when it failed before simulation
    runs: list[dict[str, Any]] = field(default_factory=list)
    results: list[Any] = field(default_factory=list)   # RunResults, world order
    seconds: float = 0.0


class Evaluator:
    """Compiles candidates through the checker and runs their worlds on the executor."""

    def __init__(self, cfg: TuneConfig, scenarios: Sequence[Any],
                 constraints: Sequence[Constraint]) -> None:
        from fbdsl.sim.batch import cpu_count

        self.cfg = cfg
        self.scenarios = list(scenarios)
        self.constraints = list(constraints)
        self.workers = max(1, cfg.workers if cfg.workers is not None else cpu_count())

    def prepare(self, values: dict[str, float]) -> Candidate:
        """Compile one candidate; a checker error or a violated constraint fails it."""
        from fbdsl.lang.frontend import check_file

        texts = override_texts(values)
        cand = Candidate(values, texts)
        comp = check_file(self.cfg.rules, texts)
        if comp.diagnostics.errors or comp.controller is None:
            cand.error = "\n".join(d.render(comp.diagnostics.sources)
                                   for d in comp.diagnostics.sorted() if d.severity == "error")
            return cand
        constants = dict(comp.controller.constants)
        for c in self.constraints:
            problem = c.violation(constants)
            if problem is not None:
                cand.error = problem
                return cand
        cand.ctl = comp.controller
        return cand

    def run(self, cands: Sequence[Candidate], seeds: Sequence[int],
            keep_results: bool = False) -> None:
        """Simulate every compiled candidate on scenarios x ``seeds``, in one batch."""
        from fbdsl.sim.batch import Task

        worlds = [(sc, s) for sc in self.scenarios for s in seeds]
        live = [c for c in cands if c.ctl is not None]
        tasks = [Task(c.ctl, self.cfg.backend, tuple(w[0] for w in worlds),
                      tuple(w[1] for w in worlds)) for c in live]
        got: list[dict[int, Any]] = [{} for _ in live]
        start = time.monotonic()
        with closing(self._results(tasks)) as results:   # type: ignore[type-var]
            for k, i, res in results:
                got[k][i] = res
                if len(got[k]) == len(worlds):
                    live[k].seconds = time.monotonic() - start
        for cand, res in zip(live, got):
            ordered = [res[i] for i in range(len(worlds))]
            cand.runs = [run_record(sc.name, s, r.metrics)
                         for (sc, s), r in zip(worlds, ordered)]
            if keep_results:
                cand.results = ordered

    def _results(self, tasks: Sequence[Any]) -> Iterator[tuple[int, int, Any]]:
        from fbdsl.tools.sweep import SweepError, dask_results, local_results

        if not tasks:
            return iter(())
        if self.cfg.executor == "dask":
            try:
                return dask_results(tasks, self.cfg.scheduler)  # type: ignore[arg-type]
            except SweepError as exc:
                raise TuneError(str(exc)) from None
        return local_results(tasks, min(self.workers, len(tasks)))


# ----------------------------------------------------------------------------- study


def _study_config(cfg: TuneConfig, params: Sequence[Param]) -> dict[str, Any]:
    """What a resumed study must agree on (the sampler's history means nothing otherwise)."""
    return {"rules": os.path.abspath(cfg.rules),
            "params": [[p.name, p.lo, p.hi] for p in params],
            "constraints": list(cfg.constraints), "scenarios": list(cfg.scenarios),
            "tuning_seeds": cfg.tuning_seeds, "objective": cfg.objective.to_json(),
            "sampler": cfg.sampler, "seed": cfg.seed, "batch": cfg.batch,
            "backend": cfg.backend}


def open_study(cfg: TuneConfig, params: Sequence[Param]) -> Any:
    """Create the study's SQLite file, or (``--resume``) reopen it after checking that it
    was made with the same settings."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    path = cfg.study_path
    exists = path.exists()
    if exists and not cfg.resume:
        raise TuneError(f"{path} already holds a study: pass --resume to continue it, or "
                        "remove it (or choose another --study) to start afresh")
    if cfg.resume and not exists:
        raise TuneError(f"--resume: no study at {path}")
    url = "sqlite:///" + os.path.abspath(path)
    study = optuna.create_study(study_name=STUDY_NAME, storage=url, direction="minimize",
                                load_if_exists=cfg.resume)
    want = _study_config(cfg, params)
    if cfg.resume:
        have = study.user_attrs.get("config")
        if have != json.loads(json.dumps(want)):
            diff = sorted(k for k in want if (have or {}).get(k) != json.loads(
                json.dumps(want[k])))
            raise TuneError(f"--resume: the study in {path} was made with other settings "
                            f"({', '.join(diff) or 'not by fbdsl tune'}); they must match")
    else:
        study.set_user_attr("config", want)
    return study


def counted(study: Any) -> list[Any]:
    """The trials that count toward ``--trials``: finished, not interrupted."""
    from optuna.trial import TrialState

    cut = interrupted(study)
    return [t for t in study.trials if t.state in (TrialState.COMPLETE, TrialState.FAIL)
            and t.number not in cut]


# ----------------------------------------------------------------------------- progress


class Progress:
    """Trials done and the best so far, one line per batch on stderr (rewritten in place
    on a terminal)."""

    def __init__(self, total: int, stream: TextIO | None = None) -> None:
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.start = time.monotonic()

    def update(self, done: int, new: int, failed: int, best: Any) -> None:
        elapsed = time.monotonic() - self.start
        width = 30
        full = round(width * min(done, self.total) / max(self.total, 1))
        rate = new / elapsed * 60 if elapsed > 0 else 0.0
        best_text = (f"best {best.value:.4g} (trial {best.number})" if best is not None
                     else "no successful trial yet")
        text = (f"tune [{'#' * full}{'.' * (width - full)}] {done}/{self.total} trials, "
                f"{failed} failed, {best_text}, {elapsed:.0f} s, {rate:.1f} trials/min")
        if self.tty:
            self.stream.write("\r" + text + ("\n" if done >= self.total else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


def _best(study: Any) -> Any:
    try:
        return study.best_trial
    except ValueError:
        return None


# ----------------------------------------------------------------------------- the run


def _tell(study: Any, trial: Any, cand: Candidate, objective: Objective) -> None:
    """Record the candidate on its trial (one user attribute: one storage commit) and
    tell the study its value, or FAIL."""
    from optuna.trial import TrialState

    record: dict[str, Any] = {"overrides": cand.texts, "seconds": round(cand.seconds, 3)}
    value = None
    if cand.error is not None:
        record["diagnostic"] = cand.error
    else:
        summary = objective.summary(cand.runs)
        record.update(summary=summary, runs=cand.runs)
        if summary["feasible"]:
            value = summary["value"]
        else:
            record["diagnostic"] = (f"{summary['collisions']} collision(s): infeasible "
                                    "under --no-collisions")
    trial.set_user_attr(RECORD, record)
    if value is None:
        study.tell(trial, state=TrialState.FAIL)
    else:
        study.tell(trial, value)


def record_of(trial: Any) -> dict[str, Any]:
    """What fbdsl recorded on a trial (empty for one never evaluated)."""
    return trial.user_attrs.get(RECORD) or {}


def _abandon(study: Any, numbers: Sequence[int]) -> None:
    """Fail unfinished trials and list them as interrupted: they neither count toward
    ``--trials`` nor run again."""
    from optuna.trial import TrialState

    for number in numbers:
        try:
            study.tell(number, state=TrialState.FAIL)
        except (RuntimeError, ValueError):      # already finished when the interrupt came
            pass
    study.set_user_attr(INTERRUPTED, sorted({*interrupted(study), *numbers}))


def interrupted(study: Any) -> set[int]:
    """Numbers of the trials an interrupt cut short."""
    return set(study.user_attrs.get(INTERRUPTED, ()))


def optimise(cfg: TuneConfig, study: Any, params: Sequence[Param], ev: Evaluator,
             original: dict[str, float]) -> tuple[int, float]:
    """Run batches until the study holds ``cfg.trials`` counted trials; returns the number
    of trials evaluated by this call and the seconds they took.  Raises Interrupted."""
    from optuna.distributions import FloatDistribution
    from optuna.trial import TrialState

    dists = {p.name: FloatDistribution(p.lo, p.hi) for p in params}
    if not study.trials and all(p.lo <= original[p.name] <= p.hi for p in params):
        study.enqueue_trial(original)
    x0 = {p.name: min(max(original[p.name], p.lo), p.hi) for p in params}
    stale = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
    if stale:                              # left running by a killed run: not counted
        _abandon(study, [t.number for t in stale])
    bar = Progress(cfg.trials) if cfg.progress else None
    new, start = 0, time.monotonic()
    while True:
        done = len(counted(study))
        if done >= cfg.trials:
            break
        study.sampler = make_sampler(cfg.sampler, cfg.seed, done, params, x0)
        asked: list[Any] = []
        told = 0
        try:
            for _ in range(min(cfg.batch, cfg.trials - done)):
                asked.append(study.ask(dists))
            cands = [ev.prepare(dict(t.params)) for t in asked]
            ev.run(cands, cfg.tuning_seeds)
            for trial, cand in zip(asked, cands):
                _tell(study, trial, cand, cfg.objective)
                told += 1
        except KeyboardInterrupt:
            running = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
            _abandon(study, [trial.number for trial in running])   # incl. one being asked
            raise Interrupted(f"interrupted: {done + told} trials kept in {cfg.study_path}; "
                              "continue with --resume") from None
        new += len(asked)
        if bar is not None:
            trials = counted(study)
            failed = sum(t.state == TrialState.FAIL for t in trials)
            bar.update(len(trials), new, failed, _best(study))
    return new, time.monotonic() - start


def _seed_range(seeds: Sequence[int]) -> str:
    if not seeds:
        return "none"
    return f"{seeds[0]}" if len(seeds) == 1 else f"{seeds[0]}-{seeds[-1]}"


def _fmt(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.4g}"


def final_evaluation(ev: Evaluator, cfg: TuneConfig, original: dict[str, float],
                     best: dict[str, float]) -> tuple[dict[str, Any], list[Candidate]]:
    """The original and the tuned values on the tuning and the held-out seeds."""
    seeds = cfg.tuning_seeds + cfg.holdout_seeds
    cands = [ev.prepare(original), ev.prepare(best)]
    for cand, who in zip(cands, ("original", "tuned")):
        if cand.error is not None:
            raise TuneError(f"the {who} values no longer compile: {cand.error}")
    ev.run(cands, seeds, keep_results=True)
    out: dict[str, Any] = {}
    for cand, who in zip(cands, ("original", "tuned")):
        entry: dict[str, Any] = {"values": cand.texts}
        for part, part_seeds in (("tuning", cfg.tuning_seeds), ("holdout", cfg.holdout_seeds)):
            runs = [r for r in cand.runs if r["seed"] in part_seeds]
            if runs:
                entry[part] = {**cfg.objective.summary(runs),
                               "seeds": list(part_seeds), "per_scenario": per_scenario(runs)}
        out[who] = entry
    return out, cands


def header_lines(cfg: TuneConfig, params: Sequence[Param], original: dict[str, float],
                 best: dict[str, str], evaluation: dict[str, Any], trials: int) -> list[str]:
    """The header comment of ``tuned.rules``: what, on what, and the objective's change."""
    changes = ", ".join(f"{p.name} {override_texts(original)[p.name]} -> {best[p.name]} "
                        f"[{p.lo:g}, {p.hi:g}]" for p in params)
    orig, tuned = evaluation["original"], evaluation["tuned"]

    def change(part: str) -> str:
        if part not in orig:
            return ""
        return f"{_fmt(orig[part]['value'])} -> {_fmt(tuned[part]['value'])}"

    seeds = (f"tuning seeds {_seed_range(cfg.tuning_seeds)}, "
             f"held-out seeds {_seed_range(cfg.holdout_seeds)}")
    held = f"; held-out seeds {change('holdout')}" if "holdout" in orig else ""
    lines = [f"fbdsl tune of {Path(cfg.rules).name}: {changes}",
             (f"scenarios {', '.join(cfg.scenarios)}; {seeds}; {trials} trials, "
              f"{cfg.sampler} sampler, seed {cfg.seed}"),
             f"objective: {cfg.objective.describe()}",
             f"objective before -> after: tuning seeds {change('tuning')}{held}"]
    if cfg.constraints:
        lines.append(f"constraints: {'; '.join(cfg.constraints)}")
    return lines


def trial_records(study: Any) -> list[dict[str, Any]]:
    """Every trial of the study as a JSON-ready record."""
    out = []
    cut = interrupted(study)
    for t in study.trials:
        rec = record_of(t)
        duration = (t.datetime_complete - t.datetime_start).total_seconds() \
            if t.datetime_complete and t.datetime_start else None
        out.append({"number": t.number, "state": t.state.name, "params": t.params,
                    "value": t.value, **{k: rec.get(k) for k in (
                        "overrides", "summary", "runs", "diagnostic", "seconds")},
                    "interrupted": t.number in cut, "duration_s": duration})
    return out


def check_outputs(cfg: TuneConfig, ctl: Any, sources: Sequence[str],
                  params: Sequence[Param]) -> None:
    """Refuse, before any trial runs, outputs that would overwrite an input or could not
    be written as asked."""
    inputs = {os.path.realpath(s) for s in sources if not s.startswith("<")}
    named = {"--report": cfg.report, "--study": str(cfg.study_path)}
    if cfg.out:
        named["--out"] = cfg.out
    if cfg.plot:
        named["--plot"] = cfg.plot
    for option, path in named.items():
        if os.path.realpath(path) in inputs:
            raise TuneError(f"{option} {path} is an input of the tuning run; "
                            "tuning never writes over its input files")
    if cfg.emit == "rules":
        if not cfg.out:
            raise TuneError("--out TUNED.rules is required (or --emit overrides)")
        top = os.fspath(cfg.rules)
        sites = {s.name: s for s in ctl.const_sites}
        elsewhere = [p.name for p in params if sites[p.name].span.file != top]
        if elsewhere:
            raise TuneError(f"{', '.join(elsewhere)} defined in an included file; --out "
                            f"rewrites only {top}: use --emit overrides")
        same_dir = os.path.realpath(os.path.dirname(os.path.abspath(cfg.out))) == \
            os.path.realpath(os.path.dirname(os.path.abspath(top)))
        if len(inputs) > 1 and not same_dir:
            raise TuneError(f"--out must be in the directory of {top}: its includes are "
                            "relative to it")


def tune(cfg: TuneConfig) -> dict[str, Any]:
    """Run the tuning described by ``cfg``; writes its outputs and returns the report.
    Raises TuneError (usage), FbdslError (the file or a constraint) or Interrupted."""
    from fbdsl.fsutil import write_atomic
    from fbdsl.lang.frontend import check_file
    from fbdsl.sim.scenario import ScenarioError, load_scenario

    if cfg.trials < 1 or cfg.seeds < 1 or cfg.batch < 1 or (cfg.holdout or 0) < 0:
        raise TuneError("--trials, --seeds and --batch must be at least 1, --holdout >= 0")
    if cfg.seed < 0:
        raise TuneError("--seed must be >= 0")
    if cfg.executor == "dask" and not cfg.scheduler:
        raise TuneError("--executor dask needs --scheduler ADDRESS")
    if importlib.util.find_spec("optuna") is None:
        raise TuneError("fbdsl tune needs Optuna: pip install 'fbdsl[tune]'")
    comp = check_file(cfg.rules)
    ctl = comp.raise_for_errors()
    params = resolve_params(ctl, cfg.params)
    constraints = [parse_constraint(c) for c in cfg.constraints]
    for c in constraints:
        c.values(dict(ctl.constants))            # unknown names: an error now, not per trial
    check_outputs(cfg, ctl, list(comp.diagnostics.sources), params)
    try:
        scenarios = [load_scenario(s) for s in cfg.scenarios]
    except ScenarioError as exc:
        raise TuneError(str(exc)) from None
    constants = dict(ctl.constants)
    original = {p.name: constants[p.name] for p in params}
    ev = Evaluator(cfg, scenarios, constraints)
    study = open_study(cfg, params)
    report_path = Path(cfg.report)
    try:
        new, seconds = optimise(cfg, study, params, ev, original)
    except Interrupted:
        write_atomic(report_path, json.dumps(_report(cfg, study, params, None, None),
                                             indent=1) + "\n")
        raise
    best = _best(study)
    if best is None:
        write_atomic(report_path, json.dumps(_report(cfg, study, params, None, None),
                                             indent=1) + "\n")
        raise TuneError(f"no trial succeeded (see {report_path}); widen or fix the ranges")
    best_values = {p.name: float(best.params[p.name]) for p in params}
    evaluation, cands = final_evaluation(ev, cfg, original, best_values)
    throughput = {"trials": new, "seconds": round(seconds, 3),
                  "trials_per_min": round(new / seconds * 60, 3) if seconds > 0 else None,
                  "executor": cfg.executor, "workers": ev.workers if cfg.executor == "local"
                  else None, "batch": cfg.batch, "backend": cfg.backend}
    report = _report(cfg, study, params, evaluation, throughput)
    best_texts = override_texts(best_values)
    if cfg.emit == "overrides":
        text = " ".join(f"--set {shlex.quote(f'{n}={v}')}" for n, v in best_texts.items())
        if cfg.out:
            write_atomic(cfg.out, text + "\n")
        else:
            print(text)
    else:
        _write_tuned(cfg, ctl, best_texts, header_lines(
            cfg, params, original, best_texts, evaluation, len(counted(study))))
    write_atomic(report_path, json.dumps(report, indent=1) + "\n")
    if cfg.plot:
        from fbdsl.tools.tune_plots import plot_tuning

        report["plots"] = plot_tuning(study, cands, cfg.scenarios, cfg.plot)
        write_atomic(report_path, json.dumps(report, indent=1) + "\n")
    return report


def _write_tuned(cfg: TuneConfig, ctl: Any, values: dict[str, str],
                 lines: Sequence[str]) -> None:
    from fbdsl.fsutil import write_atomic
    from fbdsl.lang.frontend import compile_file, compile_source
    from fbdsl.tools.tune_rewrite import tuned_text

    source = Path(cfg.rules).read_text(encoding="utf-8")
    top = os.fspath(cfg.rules)
    sites = [s for s in ctl.const_sites if s.span.file == top]
    constants = dict(ctl.constants)
    changed = {n: v for n, v in values.items() if float(v) != constants[n]}  # keep "1.0"
    text = tuned_text(source, sites, changed, lines)
    # The written file must be the input with these overrides: compile both and compare.
    out = os.fspath(cfg.out)
    got = compile_source(text, out, real_path=out).raise_for_errors()
    want = compile_file(cfg.rules, values)
    if dict(got.constants) != dict(want.constants):       # pragma: no cover - a bug here
        raise RuntimeError("the rewritten file does not compile to the tuned constants")
    write_atomic(out, text)


def _report(cfg: TuneConfig, study: Any, params: Sequence[Param],
            evaluation: dict[str, Any] | None, throughput: dict[str, Any] | None
            ) -> dict[str, Any]:
    best = _best(study)
    return {
        "rules": os.fspath(cfg.rules), "scenarios": list(cfg.scenarios),
        "params": [{"name": p.name, "lo": p.lo, "hi": p.hi} for p in params],
        "constraints": list(cfg.constraints), "objective": cfg.objective.to_json(),
        "sampler": cfg.sampler, "seed": cfg.seed, "batch": cfg.batch,
        "tuning_seeds": cfg.tuning_seeds, "holdout_seeds": cfg.holdout_seeds,
        "study": str(cfg.study_path),
        "best": None if best is None else {"number": best.number, "value": best.value,
                                           "overrides": record_of(best).get("overrides")},
        "evaluation": evaluation, "throughput": throughput,
        "trials": trial_records(study),
    }


# ----------------------------------------------------------------------------- command


def _summary_text(report: dict[str, Any]) -> str:
    ev = report["evaluation"]
    lines = [f"best trial {report['best']['number']}: "
             + ", ".join(f"{k}={v}" for k, v in report["best"]["overrides"].items())]
    for part in ("tuning", "holdout"):
        if part not in ev["original"]:
            continue
        o, t = ev["original"][part], ev["tuned"][part]
        lines.append(f"{part} seeds {_seed_range(o['seeds'])}: objective {_fmt(o['value'])} "
                     f"-> {_fmt(t['value'])}; mean time {_fmt(o['mean_time_s'])} s -> "
                     f"{_fmt(t['mean_time_s'])} s; failed {o['failed']} -> {t['failed']}; "
                     f"collisions {o['collisions']} -> {t['collisions']}")
    tp = report["throughput"]
    if tp and tp["trials_per_min"] is not None:
        lines.append(f"{tp['trials']} trials in {tp['seconds']:.1f} s: "
                     f"{tp['trials_per_min']:.1f} trials/min ({tp['executor']})")
    return "\n".join(lines)


def cmd_tune(args: argparse.Namespace) -> int:
    try:
        objective = Objective(args.objective, args.fail_penalty, args.collision_penalty,
                              args.energy_weight, args.no_collisions)
        scenarios = [s.strip() for item in args.scenario for s in item.split(",") if s.strip()]
        if not scenarios:
            raise TuneError("--scenario needs at least one name or path")
        cfg = TuneConfig(args.rules, scenarios, args.param, args.constraint or (), objective,
                         args.trials, args.seeds, args.holdout, args.sampler, args.seed,
                         args.batch, args.backend, args.workers, args.executor,
                         args.scheduler, args.out, args.emit, args.report, args.plot,
                         args.study, args.resume, not args.quiet)
        report = tune(cfg)
    except TuneError as exc:
        print(f"fbdsl: error: {exc}", file=sys.stderr)
        return 2
    except Interrupted as exc:
        print(f"\nfbdsl tune: {exc}", file=sys.stderr)
        return 130
    except FbdslError:
        raise                 # fbdsl.cli prints the diagnostics, status 2
    if not args.quiet:
        print(_summary_text(report), file=sys.stderr)
        wrote = [p for p in (cfg.out, cfg.report) if p] + list(report.get("plots", ()))
        print(f"wrote {', '.join(wrote)}", file=sys.stderr)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("tune", help="optimise constants against scenarios (Optuna)")
    p.add_argument("rules", metavar="RULES")
    p.add_argument("--scenario", action="append", required=True, metavar="NAME[,NAME...]",
                   help="scenario names or paths (comma-separated or repeated)")
    p.add_argument("--param", action="append", metavar="NAME=LO:HI|NAME",
                   help="a constant to tune and its range (NAME alone: the file's "
                        "'tune [lo, hi]'); default: every constant declared with tune")
    p.add_argument("--constraint", action="append", metavar="'EXPR OP EXPR'",
                   help="e.g. 'V0 <= 0.5*Vmax' (violating trials fail unsimulated)")
    p.add_argument("--objective", choices=("time", "energy", "time+energy"), default="time")
    p.add_argument("--fail-penalty", type=float, default=200.0, metavar="P",
                   help="added per failed run, averaged over runs (default 200)")
    p.add_argument("--collision-penalty", type=float, default=50.0, metavar="P",
                   help="added per collision, averaged over runs (default 50)")
    p.add_argument("--energy-weight", type=float, default=0.1, metavar="W",
                   help="s per J in time+energy (default 0.1)")
    p.add_argument("--no-collisions", action="store_true",
                   help="a trial with any collision is infeasible (hard constraint)")
    p.add_argument("--trials", type=int, default=100, metavar="N",
                   help="trials in the study in total (default 100)")
    p.add_argument("--seeds", type=int, default=3, metavar="N",
                   help="tuning seeds 0..N-1 per scenario (default 3)")
    p.add_argument("--holdout", type=int, metavar="N",
                   help="fresh seeds N.. for the final report (default: as many as --seeds)")
    p.add_argument("--sampler", choices=SAMPLERS, default="tpe")
    p.add_argument("--seed", type=int, default=0, help="sampler seed (default 0)")
    p.add_argument("--batch", type=int, default=8, metavar="N",
                   help="trials suggested and run together (default 8)")
    p.add_argument("--backend", choices=("numpy", "c", "ref"), default="numpy",
                   help="default numpy: a new controller per trial builds in milliseconds")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes (default: one per core)")
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--out", metavar="TUNED.rules",
                   help="the input with the tuned values (with --emit overrides: the list)")
    p.add_argument("--emit", choices=("rules", "overrides"), default="rules")
    p.add_argument("--report", default="tune.json", metavar="TUNE.json",
                   help="every trial, the evaluation, the throughput (default tune.json)")
    p.add_argument("--plot", metavar="TUNE.png",
                   help="history and trajectories (plus .importance.png, .parallel.png)")
    p.add_argument("--study", metavar="TUNE.db",
                   help="Optuna SQLite storage (default: the report's name with .db)")
    p.add_argument("--resume", action="store_true", help="continue the study in --study")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress line or summary")
    p.set_defaults(func=cmd_tune)
