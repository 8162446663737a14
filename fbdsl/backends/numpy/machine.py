"""The NumPy backend for switching controllers: one module running the mode machine over a
batch of N independent states.

The generated module holds every mode's sub-controller as a ``_block_<mode>`` function
(the stateless backend's straight-line code, with names kept apart per mode) that also
returns what the transition conditions read from that mode: sanitized input values and
``degree(...)`` antecedents.  ``step(state, inputs)`` is the reference step
(``fbdsl.semantics.machine``) vectorized over the rows with masks: every row's transitions, holds,
dwell and watch-turn-go phase are decided at once with ``np.where``, rows in different
modes side by side.  A mode's block runs (over all rows) only when some row needs it in
this step: a condition of a transition out of a mode that some row is in reads it, or
some row drives with it.

Closed vocabularies have one table each: ``MODE_KINDS`` (how a mode drives),
``COMPARE_OPS``, ``BOOL_OPS``; expressions reuse the stateless backend's ``FUNCTIONS`` and
``BINARY``.  A node without an entry raises NotImplementedError naming backend and node.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from fbdsl import ir
from fbdsl.backends.numpy.writer import (
    BACKEND,
    BLOCK_ROWS,
    CLIPPED_SOURCE,
    BlockWriter,
    Writer,
    exec_source,
    expr,
    lit,
    unsupported,
)
from fbdsl.ir import TURN_GO_STATE
from fbdsl.semantics import reference
from fbdsl.semantics.machine import COMPARE, TURN, WATCH

#: A node of a condition's expression (the IR types the operands of Neg/BinOp/Call as
#: plain expressions; inside conditions they may be ScopedVar or Degree too).
Node = ir.CondExpr | ir.Expr

# ----------------------------------------------------------------------------- tables

#: Comparison operator -> NumPy operator (NaN compares false, as in the reference).
COMPARE_OPS: dict[str, str] = {"<": "<", "<=": "<=", ">": ">", ">=": ">="}


def _and(parts: list[str]) -> str:
    return "(" + " & ".join(parts) + ")"


def _or(parts: list[str]) -> str:
    return "(" + " | ".join(parts) + ")"


def _not(parts: list[str]) -> str:
    if len(parts) != 1:
        raise ValueError("'not' takes one operand")
    return f"(~{parts[0]})"


#: Boolean operator -> rendering of its (boolean array) operands.
BOOL_OPS: dict[str, Callable[[list[str]], str]] = {"and": _and, "or": _or, "not": _not}

# ----------------------------------------------------------------------------- module text

_HELPERS = '''
def _wrap(a):
    """wrap(a) of fbdsl.machine (while a > 180: a -= 360; while a <= -180: a += 360),
    exactly: for finite |a| < 2**53 every step of those loops is exact, so the result is
    the one value in (-180, 180] congruent to a modulo 360, which fmod gives exactly too.
    NaN stays NaN; the loops never end for +-inf, so no caller can rely on those."""
    r = np.fmod(a, 360.0)
    r = np.where(r > 180.0, r - 360.0, np.where(r <= -180.0, r + 360.0, r)) + 0.0
    return np.where(a == 0.0, a, r)   # the loops keep -0.0, fmod makes -360 -> -0.0


def _column(value, n):
    """One input as a float64 array of length n (scalars and length-1 arrays broadcast)."""
    if type(value) is np.ndarray and value.shape == (n,) and value.dtype == np.float64:
        return value
    a = np.asarray(value, dtype=np.float64)
    if a.shape == (n,):
        return a
    if a.ndim == 0 and n == 1:
        return a.reshape(1)          # a Python float for one robot: cheaper than broadcasting
    if a.ndim > 1:
        raise ValueError("inputs must be scalars or 1-D arrays")
    return np.broadcast_to(a, (n,))


def _run(block, rows, n, *columns):
    """A mode's block over all n rows, in slices of at most `rows` (bounded memory)."""
    if n <= rows:
        return block(*columns)
    parts = [block(*(c[s:s + rows] for c in columns)) for s in range(0, n, rows)]
    return tuple(np.concatenate([np.broadcast_to(v, (min(rows, n - k * rows),))
                                 for k, v in enumerate(values)]) for values in zip(*parts))
'''


@dataclass
class _Block:
    """One mode's generated functions and where their returned values sit.

    ``_block_<mode>`` returns the results, then the reads (what conditions read: sanitized
    inputs and degrees); ``_reads_<mode>`` returns the reads alone.  In step() they are
    held in ``b<id>`` and ``c<id>`` (the reads, whichever function gave them)."""

    mode: ir.Mode
    id: int
    params: list[str]              # raw input columns both take (r_<input>)
    rows: int                      # rows per slice of _block_<mode>
    n_results: int
    lines: list[str] = field(default_factory=list)
    reads_lines: list[str] = field(default_factory=list)
    constants: list[str] = field(default_factory=list)
    results: dict[str, int] = field(default_factory=dict)
    reads: dict[object, int] = field(default_factory=dict)

    @property
    def full(self) -> str:
        return f"b{self.id}"

    @property
    def cond(self) -> str:
        return f"c{self.id}"


def _wanted(mode: ir.Mode, reads: list[Node]) -> list[object]:
    """The keys of what conditions read from ``mode``, in first-use order."""
    out: list[object] = []
    for node in reads:
        key: object
        if isinstance(node, ir.ScopedVar) and node.scope == mode.name:
            key = ("input", node.name)
        elif isinstance(node, ir.Degree) and node.scope == mode.name:
            key = ("degree", ir.antecedent_key(node.antecedent), node.antecedent)
            if any(k[:2] == key[:2] for k in out if isinstance(k, tuple)):
                continue
        else:
            continue
        if key not in out:
            out.append(key)
    return out


def _emit_reads(g: BlockWriter, wanted: list[object]) -> list[str]:
    """Emit what conditions read into ``g``'s code; return the names holding them."""
    values = []
    for k, key in enumerate(wanted):
        assert isinstance(key, tuple)
        if key[0] == "input":
            values.append(g.names[key[1]])
        else:
            name = f"deg{k}"
            g.w.emit(f"{name} = {g.antecedent(key[2])}  # degree")
            values.append(name)
    return values


def _sanitize(w: Writer, inp: ir.Input, name: str, raw: str) -> None:
    """Emit ``name = `` the sanitized ``raw`` (the stateless backend's rendering)."""
    if not inp.lo <= inp.hi:
        raise ValueError(f"input '{inp.name}' has an empty universe")
    w.emit(f"{name} = {BlockWriter.sanitize(inp, raw)[0]}")   # the first step reads the raw value
    for step in BlockWriter.sanitize(inp, name)[1:]:
        w.emit(f"{name} = {step}")


def _text(name: str) -> str:
    """A file or controller name, safe inside generated comments and docstrings."""
    return "".join(c if c.isprintable() and c not in "\\'\"" else "?" for c in name)


def _file(span_file: str) -> str:
    return _text(os.path.basename(span_file))


class _MachineGen:
    """Generates the module of one switching controller."""

    def __init__(self, ctl: ir.Controller):
        m = ctl.machine
        if not isinstance(m, ir.Machine):
            raise NotImplementedError(f"{BACKEND} backend: no rendering for the mode machine "
                                      f"{m!r} of switching controller '{ctl.name}'")
        self.ctl, self.m = ctl, m
        self.w = Writer()
        self.own = {i.name: f"p_{i.name}" for i in m.inputs}
        self.state = [v.name for v in m.state]
        self.blocks: dict[str, _Block] = {}
        reads = [n for t in m.transitions for n in ir.condition_nodes(t.condition)]
        for mode in m.modes:
            if mode.kind not in MODE_KINDS:
                raise unsupported(mode.kind)
            if mode.controller is not None:
                self.blocks[mode.name] = self._block(mode, reads)

    # -- the per-mode blocks
    def _block(self, mode: ir.Mode, reads: list[Node]) -> _Block:
        sub = mode.controller
        assert sub is not None
        g = BlockWriter(sub, prefix=f"m{mode.id}_")
        g.w.indent = 1
        results = g.body()
        blk = _Block(mode, mode.id, [f"r_{i.name}" for i in sub.crisp_inputs],
                     g.block_rows(), len(results))
        wanted = _wanted(mode, reads)
        if wanted:
            g.w.emit("# what the transition conditions read")
        values = results + _emit_reads(g, wanted)
        g.w.emit(f"return ({', '.join(values)}{',' if len(values) == 1 else ''})")
        params = [g.names[i.name] for i in sub.crisp_inputs]
        src = _file(sub.span.file)
        blk.lines = [
            f"def _block_{mode.name}({', '.join(params)}):",
            (f'    """Mode \'{mode.name}\' ({mode.kind.value}): controller \'{_text(sub.name)}\' '
             f'({src}); returns'),
            f"    {', '.join(sub.result_names)}, then what the conditions read.\"\"\"",
            *g.w.lines,
        ]
        blk.constants = g.constants
        blk.results = {name: k for k, name in enumerate(sub.result_names)}
        blk.reads = {key: k for k, key in enumerate(wanted)}
        if wanted:   # the cheap twin: only sanitized inputs and degrees, same operations
            r = BlockWriter(sub, prefix=f"m{mode.id}_")
            r.w.indent = 1
            r.inputs()
            values = _emit_reads(r, wanted)
            r.w.emit(f"return ({', '.join(values)}{',' if len(values) == 1 else ''})")
            blk.reads_lines = [
                f"def _reads_{mode.name}({', '.join(params)}):",
                f'    """Mode \'{mode.name}\': only what the conditions read (as _block_{mode.name})."""',
                *r.w.lines,
            ]
        return blk

    def need(self, mode_name: str) -> str:
        """Emit the (lazy) evaluation of a mode's whole block; return the name holding it."""
        blk = self.blocks[mode_name]
        self.w.emit(f"if {blk.full} is None:")
        self.w.emit(f"    {blk.full} = _run(_block_{mode_name}, {blk.rows}, n"
                    f"{''.join(', ' + p for p in blk.params)})")
        return blk.full

    def need_reads(self, mode_name: str, full: bool) -> None:
        """Emit the (lazy) evaluation of what conditions read from a mode: from its whole
        block when ``full`` (it will likely drive too) or already computed, else from the
        cheap reads-only function."""
        blk = self.blocks[mode_name]
        if full:
            self.need(mode_name)
            self.w.emit(f"if {blk.cond} is None:")
            self.w.emit(f"    {blk.cond} = {blk.full}[{blk.n_results}:]")
            return
        self.w.emit(f"if {blk.cond} is None:")
        self.w.emit(f"    {blk.cond} = {blk.full}[{blk.n_results}:] if {blk.full} is not None "
                    f"else _run(_reads_{mode_name}, {BLOCK_ROWS}, n"
                    f"{''.join(', ' + p for p in blk.params)})")

    # -- conditions
    def cexpr(self, e: Node) -> str:
        return expr(self.w, e, {}, self._leaf)  # type: ignore[arg-type]

    def _leaf(self, e: object) -> str:
        """A condition's ScopedVar or Degree: this file's input or a mode's read."""
        if isinstance(e, ir.ScopedVar):
            if e.scope is None:
                return self.own[e.name]
            blk = self.blocks[e.scope]
            return f"{blk.cond}[{blk.reads[('input', e.name)]}]"
        assert isinstance(e, ir.Degree)
        blk = self.blocks[e.scope]
        key = next(k for k in blk.reads if isinstance(k, tuple) and k[0] == "degree"
                   and k[1] == ir.antecedent_key(e.antecedent))
        return f"{blk.cond}[{blk.reads[key]}]"

    def condition(self, c: ir.Condition) -> str:
        if isinstance(c, ir.Compare):
            if c.op not in COMPARE_OPS:
                raise unsupported(c)
            if not (ir.reads_values(c.left) or ir.reads_values(c.right)):
                value = COMPARE[c.op](reference.eval_expr(c.left, {}),  # type: ignore[arg-type]
                                      reference.eval_expr(c.right, {}))  # type: ignore[arg-type]
                return "np.True_" if value else "np.False_"
            return f"({self.cexpr(c.left)} {COMPARE_OPS[c.op]} {self.cexpr(c.right)})"
        if isinstance(c, ir.BoolOp):
            if c.op not in BOOL_OPS:
                raise unsupported(c)
            return BOOL_OPS[c.op]([self.condition(p) for p in c.operands])
        raise unsupported(c)

    def scopes(self, c: ir.Condition) -> list[str]:
        """The modes whose blocks a condition reads, in first-use order."""
        out: list[str] = []
        for node in ir.condition_nodes(c):
            scope = node.scope if isinstance(node, ir.ScopedVar | ir.Degree) else None
            if scope is not None and scope not in out:
                out.append(scope)
        return out

    # -- the step
    def step_body(self) -> None:
        w, m = self.w, self.m
        w.emit("# this file's own inputs, sanitized by its own definitions")
        for inp in m.inputs:
            name = self.own[inp.name]
            if inp.expr is not None:
                value = expr(w, inp.expr, self.own)
                w.emit(f"{name} = np.broadcast_to({value}, (n,))  # derived")
                _sanitize(w, inp, name, name)
            else:
                _sanitize(w, inp, name, f"r_{inp.name}")
        names = [n for b in self.blocks.values() for n in (b.full, b.cond)]
        w.emit(" = ".join(names) + " = None" if names else "pass")
        w.emit("np.add(s_time_in_mode, p_dt, out=s_time_in_mode)")
        sources = [md for md in m.modes if md.kind is not ir.ModeKind.HALT
                   and any(t.source == md.id for t in m.transitions)]
        if sources:
            self.transitions(sources)
        self.drive()

    def transitions(self, sources: list[ir.Mode]) -> None:
        w, m = self.w, self.m
        w.emit("# transitions: holds in declaration order, the first firing wins")
        w.emit("fired = np.zeros(n, dtype=bool)")
        w.emit("target = s_mode")
        for md in sources:
            w.emit(f"in{md.id} = s_mode == {lit(md.id)}  # in mode '{md.name}'")
        for md in sources:
            w.emit(f"if in{md.id}.any():")
            w.indent += 1
            for k, t in enumerate(m.transitions):
                if t.source != md.id:
                    continue
                tgt = m.modes[t.target]
                w.emit(f"# transition {k}: {md.name} -> {tgt.name} "
                       f"(line {t.span.line}) after {t.after!r}")
                for scope in self.scopes(t.condition):
                    self.need_reads(scope, full=scope == md.name)
                w.emit(f"ok = {self.condition(t.condition)}")
                hold = f"s_hold_{k}"
                w.emit(f"{hold}[...] = np.where(in{md.id}, np.where(ok, {hold} + p_dt, 0.0), "
                       f"{hold})")
                fire = f"in{md.id} & ok & ({hold} >= {lit(t.after)}) & ~fired"
                if tgt.kind is not ir.ModeKind.HALT:   # dwell never delays a halt
                    fire += f" & (s_time_in_mode >= {lit(md.dwell)})"
                w.emit(f"fire = {fire}")
                w.emit(f"target = np.where(fire, {lit(tgt.id)}, target)")
                w.emit("fired |= fire")
            w.indent -= 1
        w.emit("if fired.any():")
        w.indent += 1
        w.emit("s_mode[...] = target")
        resets = ["s_time_in_mode", *(f"s_hold_{k}" for k in range(len(m.transitions)))]
        resets += [f"s_{name}" for name in TURN_GO_STATE if name in self.state]
        for name in resets:
            w.emit(f"{name}[...] = np.where(fired, 0.0, {name})")
        w.indent -= 1

    def drive(self) -> None:
        w = self.w
        w.emit("# the (new) mode drives; a halting mode stops both motors")
        w.emit("v_left = np.zeros(n)")
        w.emit("v_right = np.zeros(n)")
        for md in self.m.modes:
            MODE_KINDS[md.kind](self, md)
        w.emit("return {'v_left': v_left, 'v_right': v_right, 'mode': s_mode.copy()}")

    def result(self, md: ir.Mode, name: str) -> str:
        blk = self.blocks[md.name]
        return f"{blk.full}[{blk.results[name]}]"


def _drive_direct(g: _MachineGen, md: ir.Mode) -> None:
    w = g.w
    w.emit(f"at = s_mode == {lit(md.id)}  # mode '{md.name}' (direct)")
    w.emit("if at.any():")
    w.indent += 1
    g.need(md.name)
    w.emit(f"v_left = np.where(at, {g.result(md, 'v_left')}, v_left)")
    w.emit(f"v_right = np.where(at, {g.result(md, 'v_right')}, v_right)")
    w.indent -= 1


def _drive_halt(g: _MachineGen, md: ir.Mode) -> None:
    g.w.emit(f"# mode '{md.name}' halts: v_left = v_right = 0")


def _drive_turn_go(g: _MachineGen, md: ir.Mode) -> None:
    """The watch-turn-go executor (fbdsl.semantics.machine._drive), row masks for its branches."""
    w, tg = g.w, md.turn_go
    assert tg is not None
    heading = g.own[tg.heading]
    w.emit(f"at = s_mode == {lit(md.id)}  # mode '{md.name}' (watch-turn-go on "
           f"{tg.heading})")
    w.emit("if at.any():")
    w.indent += 1
    w.emit(f"turning = at & (s_tg_phase == {lit(TURN)})")
    w.emit("watching = at & ~turning")
    w.emit("if turning.any():")
    w.indent += 1
    w.emit(f"err = _wrap(s_tg_target - {heading})")
    w.emit("s_tg_turn_left[...] = np.where(turning, s_tg_turn_left - p_dt, s_tg_turn_left)")
    w.emit(f"keep = turning & (np.abs(err) > {lit(tg.tolerance)}) & (s_tg_turn_left > 0.0)")
    w.emit(f"spin = np.where(err > 0, {lit(tg.turn_speed)}, {lit(-tg.turn_speed)})")
    w.emit("v_left = np.where(keep, -spin, v_left)")
    w.emit("v_right = np.where(keep, spin, v_right)")
    w.emit("done = turning & ~keep  # reached, or given up: watch at once")
    w.emit(f"s_tg_phase[...] = np.where(done, {lit(WATCH)}, s_tg_phase)")
    w.emit(f"s_tg_go_left[...] = np.where(done, np.where(s_tg_blocked != 0.0, "
           f"{lit(tg.go_step)}, 0.0), s_tg_go_left)")
    w.emit("watching = watching | done")
    w.indent -= 1
    w.emit("if watching.any():")
    w.indent += 1
    g.need(md.name)
    w.emit(f"steer = {g.result(md, 'steer')}")
    w.emit(f"speed = {g.result(md, 'speed')}")
    w.emit("going = (s_tg_go_left > 0.0) & (speed > 0.0)")
    w.emit("s_tg_go_left[...] = np.where(watching, s_tg_go_left - p_dt, s_tg_go_left)")
    w.emit(f"big = watching & ~going & (np.abs(steer) > {lit(tg.deadband)})")
    w.emit("go = watching & ~big")
    w.emit(f"s_tg_phase[...] = np.where(big, {lit(TURN)}, s_tg_phase)")
    w.emit(f"s_tg_target[...] = np.where(big, {heading} + steer, s_tg_target)")
    w.emit("s_tg_blocked[...] = np.where(big, np.where(speed <= 0.0, 1.0, 0.0), "
           "s_tg_blocked)")
    w.emit(f"s_tg_turn_left[...] = np.where(big, 2.0 * np.abs(steer) / {lit(tg.turn_rate)} "
           "+ 0.5, s_tg_turn_left)")
    w.emit(f"spin = np.where(steer > 0, {lit(tg.turn_speed)}, {lit(-tg.turn_speed)})")
    w.emit("v_left = np.where(big, -spin, np.where(go, speed, v_left))")
    w.emit("v_right = np.where(big, spin, np.where(go, speed, v_right))")
    w.indent -= 2


#: How each kind of mode produces v_left, v_right (fbdsl.semantics.machine._drive).
MODE_KINDS: dict[ir.ModeKind, Callable[[_MachineGen, ir.Mode], None]] = {
    ir.ModeKind.DIRECT: _drive_direct,
    ir.ModeKind.TURN_GO: _drive_turn_go,
    ir.ModeKind.HALT: _drive_halt,
}


def generate(ctl: ir.Controller) -> str:
    """The source of the NumPy module of switching controller ``ctl`` (byte-identical for
    the same IR)."""
    g = _MachineGen(ctl)
    m = g.m
    crisp = [i.name for i in ctl.crisp_inputs]
    state = [v.name for v in m.state]
    g.w.indent = 2
    g.step_body()
    src = _file(ctl.span.file)
    out = [
        (f"# Generated by fbdsl (numpy backend) from switching controller '{_text(ctl.name)}' "
         f"({src})."),
        "# Do not edit: regenerate with `fbdsl compile`.  Semantics: fbdsl.machine.",
        f'"""Vectorized NumPy mode machine of the fbdsl switching controller \'{_text(ctl.name)}\'.',
        "",
        "new_state(n) gives one float64 array per name in STATE; step(state, inputs) advances",
        "every row by one step in place and returns v_left, v_right and mode arrays.",
        "",
        "Modes (id: name, kind, controller):",
        *(f"  {md.id}: {md.name}, {md.kind.value}"
          + (f", {_file(md.controller.span.file)}" if md.controller else "")
          + (f", dwell {md.dwell!r}" if md.dwell else "")
          for md in m.modes),
        '"""',
        "",
        "import numpy as np",
        "",
        f"INPUTS = {tuple(crisp)!r}",
        f"RESULTS = {tuple(ir.Machine.RESULTS)!r}",
        f"STATE = {tuple(state)!r}",
        (f"INITIAL = ({', '.join(lit(v.initial) for v in m.state)}"
         f"{',' if len(m.state) == 1 else ''})"),
        f"MODES = {tuple(md.name for md in m.modes)!r}",
    ]
    constants = [line for b in g.blocks.values() for line in b.constants]
    if constants:
        out += ["", "# output cells and the consequent sets' memberships on them", *constants]
    out += ["", *_HELPERS.strip("\n").splitlines()]
    if any("_clipped(" in line for b in g.blocks.values() for line in b.lines):
        out += ["", "", *CLIPPED_SOURCE.strip("\n").splitlines()]
    for b in g.blocks.values():
        out += ["", "", *b.lines]
        if b.reads_lines:
            out += ["", "", *b.reads_lines]
    out += [
        "",
        "",
        "def new_state(n=1):",
        '    """n independent initial states: one float64 array per name in STATE."""',
        "    return {name: np.full(n, value) for name, value in zip(STATE, INITIAL)}",
        "",
        "",
        "def step(state, inputs):",
        '    """Advance every row of `state` (mutated in place) by one step; `inputs` has one',
        '    array (or scalar) per name in INPUTS.  Returns v_left, v_right, mode arrays."""',
        *(f"    s_{name} = state[{name!r}]" for name in state),
        "    n = s_mode.shape[0]",
        "    try:",
        *(f"        r_{name} = _column(inputs[{name!r}], n)" for name in crisp),
        "    except KeyError:",
        "        missing = [name for name in INPUTS if name not in inputs]",
        "        if not missing:",
        "            raise",
        "        raise KeyError('missing input(s): ' + ', '.join(missing)) from None",
        "    with np.errstate(all='ignore'):",
        *g.w.lines,
    ]
    return "\n".join(out) + "\n"


class NumpyMachine:
    """A :class:`~fbdsl.evaluator.StatefulEvaluator` running a generated mode machine."""

    backend = BACKEND

    def __init__(self, ctl: ir.Controller, source: str):
        self.controller = ctl
        self.source = source
        self.namespace = exec_source(ctl, source)
        self._new_state = self.namespace["new_state"]
        self._step = self.namespace["step"]

    def new_state(self, n: int = 1) -> dict[str, np.ndarray]:
        return self._new_state(n)  # type: ignore[operator, no-any-return]

    def step(self, state: dict[str, np.ndarray],
             inputs: Mapping[str, npt.ArrayLike]) -> dict[str, np.ndarray]:
        return self._step(state, inputs)  # type: ignore[operator, no-any-return]

    def evaluate(self, inputs: Mapping[str, npt.ArrayLike]) -> dict[str, np.ndarray]:
        raise TypeError(f"controller '{self.controller.name}' has modes (state): use "
                        "new_state() and step()")


__all__ = ["BOOL_OPS", "COMPARE_OPS", "MODE_KINDS", "NumpyMachine", "generate"]
