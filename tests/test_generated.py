"""generated/ is exactly what `fbdsl compile rules/*.rules --target all` writes today.

A stale or stray file in generated/ fails here: regenerate with
``fbdsl compile rules/*.rules --target all --out generated``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from fbdsl.cli import main

ROOT = Path(__file__).resolve().parent.parent
RULES = sorted((ROOT / "rules").glob("*.rules"))
GENERATED = ROOT / "generated"


def test_there_are_controllers():
    assert {p.stem for p in RULES} >= {"koala_fb", "typical_fuzzy", "koala_fb_wall",
                                       "koala_fb_improved"}


@pytest.fixture(scope="module")
def fresh(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("generated")
    assert main(["compile", *map(str, RULES), "--target", "all", "--out", str(out), "-q"]) == 0
    return out


def test_generated_holds_exactly_the_compiler_output(fresh):
    assert sorted(p.name for p in GENERATED.iterdir()) == sorted(p.name for p in
                                                                 fresh.iterdir())


@pytest.mark.parametrize("name", sorted(p.name for p in GENERATED.iterdir()))
def test_generated_file_is_fresh(fresh, name):
    assert (GENERATED / name).read_bytes() == (fresh / name).read_bytes(), (
        f"generated/{name} is stale: run fbdsl compile rules/*.rules --target all "
        "--out generated")
