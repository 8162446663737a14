"""Throughput of ``fbdsl tune``: trials per minute, local worker processes against a Dask
``LocalCluster`` with as many single-threaded worker processes, in one run.

    .venv/bin/python bench/tune_rate.py [--trials 16] [--workers 2]

Each row tunes a0, b0, c0 and V0 of rules/koala_fb.rules on static + compare with 3 seeds
(6 worlds per trial), TPE seed 0, batches of 8, no held-out seeds; the figure is the
tuning loop's ``throughput.trials_per_min`` from the report (compiling, simulating and
the study's bookkeeping; not the final evaluation).  The rows see the same trials, so the
script also checks that the numpy rows' objectives agree.  The machine is shared: compare the rows
of one run, not runs of different days.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from pathlib import Path

from fbdsl.tools.tune import TuneConfig, tune

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ["a0=0.3:0.9", "b0=0.5:1.0", "c0=0.2:0.8", "V0=30:250"]


def measure(work: Path, name: str, trials: int, **kw: object) -> dict:
    """One tuning run in ``work``; returns its report."""
    cfg = TuneConfig(rules=str(work / "rules" / "koala_fb.rules"),
                     scenarios=["static", "compare"], params=PARAMS,
                     constraints=["V0 <= 0.5*Vmax"], trials=trials, seeds=3, holdout=0,
                     seed=0, batch=8, emit="overrides", out=str(work / f"{name}.txt"),
                     report=str(work / f"{name}.json"), progress=False, **kw)  # type: ignore
    return tune(cfg)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=16)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        shutil.copytree(ROOT / "rules", work / "rules")
        rows = []
        for backend in ("numpy", "c"):
            rep = measure(work, f"local-{backend}", args.trials, backend=backend,
                          workers=args.workers)
            rows.append((f"local, {args.workers} worker processes, {backend}", rep))
        from dask.distributed import LocalCluster

        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                          host="127.0.0.1", dashboard_address=None) as cluster:
            rep = measure(work, "dask", args.trials, backend="numpy", executor="dask",
                          scheduler=cluster.scheduler_address)
            rows.append((f"Dask LocalCluster, {args.workers} workers, numpy", rep))
    print(f"fbdsl tune throughput: {args.trials} trials, static + compare x 3 seeds")
    print(f"| {'executor':<44} | trials/min |")
    print(f"|{'-' * 46}|{'-' * 12}|")
    for label, rep in rows:
        print(f"| {label:<44} | {rep['throughput']['trials_per_min']:>10.1f} |")
    local, dask = ([(t["params"], t["value"]) for t in rep["trials"]]
                   for rep in (rows[0][1], rows[2][1]))
    print(f"Dask and local (numpy) gave the same trials and objectives: "
          f"{'yes' if local == dask else 'NO'}")


if __name__ == "__main__":
    main()
