"""How the front end scales: ``fbdsl check`` work (compile + render every diagnostic) on
generated files at two sizes, and the time ratio (about the size ratio when linear).

    .venv/bin/python bench/frontend_scale.py [--size N] [--factor K]

Cases: N ``const`` lines; N duplicated ``connect`` lines (rules/koala_fb.rules plus N
copies of one connection); N duplicate definitions (N errors); N undefined names among N
constants (N errors, each looking for a suggestion); N ``connect`` lines naming an area
without sensors (N warnings).  Each case is timed at N and K*N in this process.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from fbdsl.lang.frontend import check_file

ROOT = Path(__file__).resolve().parent.parent
KOALA = (ROOT / "rules" / "koala_fb.rules").read_text().replace(
    'include "robots/koala.rules"', f'include "{ROOT / "rules" / "robots" / "koala.rules"}"')

SMALL = """sensor L0 left I 10
sensor R0 right I 10
sensors in [0, 1] { NEAR = left_shoulder(0.2, 0.5) }
output v_left side left in [-1, 1] { N = triangle(-1, 0, 1) }
output v_right side right in [-1, 1] { N = triangle(-1, 0, 1) }
connect area I is NEAR -> N crossed
"""
CASES: dict[str, Callable[[int], str]] = {
    "const lines": lambda n: "".join(f"const c{i} = {i}\n" for i in range(n)),
    "duplicated connect": lambda n: KOALA + "connect area I is NEAR -> NVB crossed\n" * n,
    "duplicate definitions": lambda n: "const a = 1\n" * n,
    "undefined names": lambda n: "".join(f"const a{i} = {i}\n" for i in range(n))
    + "".join(f"const b{i} = x{i}\n" for i in range(n)),
    "warnings (empty area)": lambda n: SMALL + "connect area IV is NEAR -> N crossed\n" * n,
}


def seconds(path: Path) -> tuple[float, int]:
    """Time to compile ``path`` and render its diagnostics; how many there were."""
    start = time.perf_counter()
    comp = check_file(path)
    comp.diagnostics.render()
    return time.perf_counter() - start, len(comp.diagnostics.items)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", type=int, default=5000)
    ap.add_argument("--factor", type=int, default=4)
    args = ap.parse_args()
    n, k = args.size, args.factor
    print(f"| case | N = {n} | N = {k * n} | ratio (linear: about {k}) | diagnostics at {k}N |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name, make in CASES.items():
            times = []
            for size in (n, k * n):
                path = Path(tmp) / f"case{size}.rules"
                path.write_text(make(size))
                times.append(seconds(path))
            (t1, _), (t2, count) = times
            print(f"| {name} | {t1:.2f} s | {t2:.2f} s | {t2 / t1:.1f} | {count} |", flush=True)


if __name__ == "__main__":
    main()
