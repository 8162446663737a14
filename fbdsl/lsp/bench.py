"""How fast ``fbdsl lsp`` answers, measured as an editor sees it: a server process, a real
stdio pipe, JSON-RPC round trips (``fbdsl bench`` reports these figures)."""

from __future__ import annotations

import re
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from fbdsl.lsp.client import Client

REQUESTS = ("hover", "definition", "references", "completion", "documentSymbol")


def _positions(text: str) -> list[dict]:
    """Positions on every name of the file (outside comments), in order."""
    out = []
    for k, line in enumerate(text.split("\n")):
        code = line.split("#")[0]
        for m in re.finditer(r"[A-Za-z_][A-Za-z_0-9]*", code):
            out.append({"line": k, "character": m.start() + 1})
    return out


def _params(kind: str, uri: str, pos: dict) -> dict:
    doc: dict[str, Any] = {"textDocument": {"uri": uri}}
    if kind == "documentSymbol":
        return doc
    doc["position"] = pos
    if kind == "references":
        doc["context"] = {"includeDeclaration": True}
    return doc


def lsp_latency(rules: Path, rounds: int = 20) -> dict[str, Any]:
    """Milliseconds per answer for ``rules`` (its text opened as an unsaved copy next to it,
    so includes resolve).

    ``check_ms``: didSave to published diagnostics (a full ``fbdsl check`` of the text and
    re-indexing it; median of 5).
    ``warm``: each request kind on an unchanged document (median, max over ``rounds``
    positions).  ``after_edit``: the same requests sent straight after a didChange, so the
    answer includes re-indexing the new text.  ``parse_ms``: one ``parse_text`` of the file
    in this process (best of 5), to read the others against on a busy machine.
    """
    text = rules.read_text(encoding="utf-8")
    positions = _positions(text)
    with tempfile.TemporaryDirectory(dir=rules.parent) as tmp:
        copy = Path(tmp) / rules.name
        copy.write_text(text, encoding="utf-8")
        uri = copy.resolve().as_uri()
        client = Client(Path.cwd(), debounce_ms=200)
        try:
            client.initialize(Path.cwd())
            client.open(uri, text.replace('include "', 'include "../'))
            client.diagnostics(uri)
            checks = []
            for _ in range(5):      # didSave re-checks at once (no debounce)
                t0 = time.perf_counter()
                client.notify("textDocument/didSave", {"textDocument": {"uri": uri}})
                client.diagnostics(uri)
                checks.append((time.perf_counter() - t0) * 1e3)
            check_ms = statistics.median(checks)
            warm: dict[str, list[float]] = {k: [] for k in REQUESTS}
            cold: dict[str, list[float]] = {k: [] for k in REQUESTS}
            version = 1
            step = max(1, len(positions) // rounds)
            for pos in positions[::step][:rounds]:
                for kind in REQUESTS:
                    t0 = time.perf_counter()
                    client.request(f"textDocument/{kind}", _params(kind, uri, pos))
                    warm[kind].append((time.perf_counter() - t0) * 1e3)
                for kind in REQUESTS:
                    version += 1
                    edited = text.replace('include "', 'include "../') + f"\n# edit {version}\n"
                    client.change(uri, edited, version)
                    t0 = time.perf_counter()
                    client.request(f"textDocument/{kind}", _params(kind, uri, pos))
                    cold[kind].append((time.perf_counter() - t0) * 1e3)
        finally:
            client.close()
    lines = text.count("\n") + 1
    from fbdsl.lang.parse import parse_text

    parses = []
    for _ in range(5):      # calibration: how fast this machine parses the file right now
        t0 = time.perf_counter()
        parse_text(text, str(rules))
        parses.append((time.perf_counter() - t0) * 1e3)

    def summary(d: dict[str, list[float]]) -> dict[str, dict[str, float]]:
        return {k: {"median": statistics.median(v), "max": max(v)} for k, v in d.items()}

    return {"file": str(rules), "lines": lines, "check_ms": check_ms,
            "parse_ms": min(parses), "warm": summary(warm), "after_edit": summary(cold)}
