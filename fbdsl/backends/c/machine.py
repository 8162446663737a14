"""The C backend for switching controllers: one freestanding C99 unit running the mode
machine of :mod:`fbdsl.semantics.machine` (the reference) on a ``<name>_state`` struct.

Layout of the generated ``.c`` (templates ``machine.h.j2`` / ``machine.c.j2``):

* every mode with a controller gets ``static void fb_run_<id>_<mode>(in, out)``: its
  sub-controller's straight-line step (the stateless generator of
  :mod:`fbdsl.backends.c.controller`, tables kept apart per mode) into a
  ``fb_results_<id>_<mode>`` struct;
* every (current mode, read mode) pair whose transition conditions read a mode's sanitized
  inputs or ``degree(...)`` gets ``static void fb_reads_<id>_<k>_<mode>(in, r)``: only
  those values (no defuzzification), into ``r[]`` (pairs reading the same values from a
  mode share one);
* ``<name>_step(s, in, out)``: this file's own inputs sanitized, ``time_in_mode += dt``, the
  transitions out of the *current* mode only (holds in declaration order, the first firing
  wins), then the (new) mode drives: its ``fb_run_*`` (direct), the watch-turn-go executor
  around it (turn_go: while turning in place no controller runs at all), or 0, 0 (halt).
  So one step computes what the active mode and its outgoing conditions need, nothing else.

Conditions compile to C comparisons joined by ``&&``/``||``/``!`` (NaN compares false in C
as in Python); constant sub-expressions are folded with the reference's own arithmetic.
The double build equals the reference bit for bit wherever the sub-controllers do (no
libm call involved), so modes and switch steps are the same.  Closed vocabularies have a
table each: ``MODE_KINDS``, ``COMPARE_C``, ``BOOL_C``; expressions reuse the stateless
tables (``BINOP_C``, ``FUNCTION_C``).  A node without an entry fails loudly naming the
backend and the node.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from fbdsl import ir
from fbdsl.backends.c.writer import (
    REAL_NOTES,
    Field,
    StepWriter,
    c_literal,
    c_string,
    comment_text,
    environment,
    helper_functions,
    input_doc,
    lookup,
    mangle,
    members,
    prefix_of,
    unsupported,
)
from fbdsl.ir import TURN_GO_STATE
from fbdsl.ir_text import antecedent_text, expr_text
from fbdsl.semantics import reference
from fbdsl.semantics.machine import COMPARE, TURN, WATCH

#: A node of a condition's expression (ScopedVar/Degree or an ordinary expression node).
Node = ir.CondExpr | ir.Expr

# ----------------------------------------------------------------------------- tables

#: Comparison operator -> C operator (NaN compares false in both).
COMPARE_C: dict[str, str] = {"<": "<", "<=": "<=", ">": ">", ">=": ">="}


def _bool_not(parts: list[str]) -> str:
    if len(parts) != 1:
        raise unsupported(f"'not' with {len(parts)} operands")
    return f"(!{parts[0]})"


#: Boolean operator -> rendering of its (C int) operands; the operands have no side
#: effects, so short-circuit evaluation changes nothing.
BOOL_C: dict[str, Callable[[list[str]], str]] = {
    "and": lambda parts: "(" + " && ".join(parts) + ")",
    "or": lambda parts: "(" + " || ".join(parts) + ")",
    "not": _bool_not,
}

#: Machine-level text notes per real type, appended to the stateless ones in the header.
MACHINE_REAL_NOTES: dict[str, list[str]] = {
    "double": [
        "Mode machine: the same comparisons on the same values as fbdsl.machine, so the",
        "same mode sequence and switch steps (tested step by step).",
    ],
    "float": [
        "Mode machine in single precision: timers accumulate dt in float, so a switch",
        "can come a step earlier or later where a timer meets its threshold within",
        "rounding (e.g. dt = 0.1 three times against dwell 0.3), and a condition whose",
        "value is within float rounding of its threshold can decide differently.",
        "Tested: on input sequences without such ties the float build gives the double",
        "reference's modes at every step and wheel speeds within 2e-6 of the wheel",
        "speed range (see tests/test_c_machine.py).",
    ],
}

# ----------------------------------------------------------------------------- IR walking


def _key(node: Node) -> object | None:
    """What a reads function computes for a node: ('input', name) or ('degree', ...)."""
    if isinstance(node, ir.ScopedVar) and node.scope is not None:
        return ("input", node.name)
    if isinstance(node, ir.Degree):
        return ("degree", ir.antecedent_key(node.antecedent))
    return None


def _file(span_file: str) -> str:
    return comment_text(Path(span_file).name)


# ----------------------------------------------------------------------------- generator


@dataclass
class _Reads:
    """One reads function: what the conditions out of ``source`` read from ``mode``."""

    source: ir.Mode
    mode: ir.Mode
    name: str
    keys: list[object] = field(default_factory=list)
    antecedents: dict[object, ir.Antecedent] = field(default_factory=dict)

    @property
    def array(self) -> str:
        return f"c{self.mode.id}"


@dataclass
class _MachineCode:
    """What machine.h.j2 / machine.c.j2 lay out; everything here is already C text."""

    prefix: str
    guard: str
    real: str
    banner: str
    source_name: str
    header_name: str
    inputs: list[Field]
    outputs: list[Field]
    state: list[Field]
    modes: list[Field]
    input_names: list[str]
    output_names: list[str]
    state_names: list[str]
    mode_names: list[str]
    needs_math: bool
    helpers: list[str]
    tables: list[str]
    functions: list[list[str]]
    init: list[str]
    body: list[str]
    batch_in: list[str]
    batch_out: list[str]
    mode_doc: list[str]
    real_note: list[str]


class _MachineGen:
    """Generates the C of one switching controller."""

    def __init__(self, ctl: ir.Controller, real: str):
        m = ctl.machine
        if not isinstance(m, ir.Machine):
            raise unsupported(f"mode machine {m!r} of switching controller '{ctl.name}'")
        self.ctl, self.m, self.real = ctl, m, real
        self.prefix = prefix_of(ctl)
        self.members_in, self.members_out = members(ctl)
        self.state_members = mangle([v.name for v in m.state])
        self.mode_names = mangle([md.name for md in m.modes])
        self.top = StepWriter(ctl, real)          # the step: own inputs, helpers, conditions
        self.gens: list[StepWriter] = [self.top]
        self.functions: list[list[str]] = []
        self.run: dict[int, tuple[str, str, dict[str, str]]] = {}  # id -> fn, type, members
        self.reads: dict[tuple[int, int], _Reads] = {}
        for md in m.modes:
            if md.kind not in MODE_KINDS:
                raise unsupported(md.kind)
            if md.controller is not None:
                self._run_function(md)
        for t in m.transitions:
            src = m.modes[t.source]
            for node in ir.condition_nodes(t.condition):
                key = _key(node)
                if key is None:
                    continue
                assert isinstance(node, ir.ScopedVar | ir.Degree)
                mode = self.mode(node.scope)  # type: ignore[arg-type]
                rd = self.reads.get((src.id, mode.id))
                if rd is None:
                    rd = _Reads(src, mode, "")
                    self.reads[src.id, mode.id] = rd
                if key not in rd.keys:
                    rd.keys.append(key)
                    if isinstance(node, ir.Degree):
                        rd.antecedents[key] = node.antecedent
        # Sources reading the same values from a mode share one function (code size).
        shared: dict[tuple[int, tuple[object, ...]], str] = {}
        for rd in self.reads.values():
            key = (rd.mode.id, tuple(rd.keys))
            if key not in shared:
                count = sum(1 for k in shared if k[0] == rd.mode.id)
                shared[key] = (f"fb_reads_{rd.mode.id}_{count}_"
                               f"{self.mode_names[rd.mode.name]}")
                rd.name = shared[key]
                self._reads_function(rd)
            rd.name = shared[key]

    def mode(self, name: str) -> ir.Mode:
        return next(md for md in self.m.modes if md.name == name)

    def lit(self, value: float) -> str:
        return c_literal(value, self.real)

    def s(self, name: str) -> str:
        return f"s->{self.state_members[name]}"

    # -- the per-mode functions
    def _run_function(self, md: ir.Mode) -> None:
        sub = md.controller
        assert sub is not None
        R, P = self.real, self.prefix
        tag = f"{md.id}_{self.mode_names[md.name]}"
        g = StepWriter(sub, R, tag=f"m{md.id}_")
        self.gens.append(g)
        res_members = mangle(list(sub.result_names))
        body = g.body(self.members_in, res_members)
        fn, typ = f"fb_run_{tag}", f"fb_results_{tag}"
        doc = (f"/* Mode {comment_text(md.name)} ({md.kind.value}): controller "
               f"{comment_text(sub.name)} ({_file(sub.span.file)}). */")
        self.functions.append([
            doc,
            "typedef struct {",
            *(f"    {P}_real {res_members[n]};" for n in sub.result_names),
            f"}} {typ};",
            "",
            f"static void {fn}(const {P}_inputs *in, {typ} *out)",
            "{",
            *body,
            "}",
        ])
        self.run[md.id] = (fn, typ, res_members)

    def _reads_function(self, rd: _Reads) -> None:
        sub = rd.mode.controller
        assert sub is not None
        g = StepWriter(sub, self.real, tag=f"m{rd.mode.id}_")
        self.gens.append(g)
        leaves = [leaf for a in rd.antecedents.values() for leaf in ir.antecedent_leaves(a)]
        used = {k[1] for k in rd.keys if isinstance(k, tuple) and k[0] == "input"}
        used |= {leaf.var for leaf in leaves}
        closure = ir.derived_closure(sub.inputs, used)
        if not any(i.name in closure for i in sub.crisp_inputs):
            g.emit("(void)in;")
        g.sanitized_inputs(closure, self.members_in)
        mu = g.memberships({(leaf.var, leaf.set) for leaf in leaves})
        g.emit()
        for j, key in enumerate(rd.keys):
            assert isinstance(key, tuple)
            if key[0] == "input":
                g.emit(f"r[{j}] = {g.var[key[1]]};  /* {comment_text(key[1])} */")
            else:
                ante = rd.antecedents[key]
                g.emit(f"r[{j}] = {g.antecedent(ante, mu)};  /* degree("
                       f"{comment_text(antecedent_text(ante))}) */")
        self.functions.append([
            (f"/* What transition conditions read from mode {comment_text(rd.mode.name)}: "
             "r[j] in order. */"),
            f"static void {rd.name}(const {self.prefix}_inputs *in, {self.real} *r)",
            "{",
            *g.lines,
            "}",
        ])

    # -- conditions
    def cexpr(self, e: Node, src: ir.Mode) -> str:
        g = self.top
        if not ir.reads_values(e):
            return self.lit(reference.eval_expr(e, {}))  # type: ignore[arg-type]

        def leaf(node: object) -> str:
            """This file's input, or what a mode's read function stored for ``src``."""
            assert isinstance(node, ir.ScopedVar | ir.Degree)
            if isinstance(node, ir.ScopedVar) and node.scope is None:
                return g.var[node.name]
            rd = self.reads[src.id, self.mode(node.scope).id]  # type: ignore[arg-type]
            return f"{rd.array}[{rd.keys.index(_key(node))}]"

        return g.expr(e, leaf)  # type: ignore[arg-type]

    def condition(self, c: ir.Condition, src: ir.Mode) -> str:
        if isinstance(c, ir.Compare):
            op = lookup(COMPARE_C, c.op, "comparison")
            if not (ir.reads_values(c.left) or ir.reads_values(c.right)):
                value = COMPARE[c.op](reference.eval_expr(c.left, {}),  # type: ignore[arg-type]
                                      reference.eval_expr(c.right, {}))  # type: ignore[arg-type]
                return "1" if value else "0"
            return f"({self.cexpr(c.left, src)} {op} {self.cexpr(c.right, src)})"
        if isinstance(c, ir.BoolOp):
            render = lookup(BOOL_C, c.op, "boolean operator")
            return render([self.condition(p, src) for p in c.operands])
        raise unsupported(c)

    # -- the step
    def own_inputs(self) -> None:
        """Sanitized locals for this file's inputs the step reads (dt always)."""
        g, m = self.top, self.m
        used = {"dt"}
        used |= {md.turn_go.heading for md in m.modes if md.turn_go is not None}
        used |= {n.name for t in m.transitions for n in ir.condition_nodes(t.condition)
                 if isinstance(n, ir.ScopedVar) and n.scope is None}
        own = {i.name for i in m.inputs}
        used = ir.derived_closure(m.inputs, used)
        g.emit("/* This file's own inputs, sanitized by its own definitions. */")
        g.use("fb_sanitize")
        for k, inp in enumerate(m.inputs):
            if inp.name not in used:
                continue
            local = f"p{k}"
            if inp.expr is None:
                raw, doc = f"in->{self.members_in[inp.name]}", inp.name
            else:
                bad = set(ir.expr_vars(inp.expr)) - own
                if bad:
                    raise unsupported(f"derived input {inp.name!r} reading {sorted(bad)}")
                raw, doc = g.expr(inp.expr), f"{inp.name} = {expr_text(inp.expr)}"
            g.emit(f"const {self.real} {local} = fb_sanitize({raw}, {self.lit(inp.nan_value)},"
                   f" {self.lit(inp.lo)}, {self.lit(inp.hi)});  /* {comment_text(doc)} */")
            g.var[inp.name] = local

    def body(self) -> list[str]:
        g, m = self.top, self.m
        self.own_inputs()
        dt = g.var["dt"]
        sources = [md for md in m.modes if md.kind is not ir.ModeKind.HALT
                   and any(t.source == md.id for t in m.transitions)]
        if sources:
            g.emit("int fired = 0;")
            g.emit(f"{self.real} target = {self.lit(0.0)};")
        g.emit()
        g.emit(f"{self.s('time_in_mode')} = {self.s('time_in_mode')} + {dt};")
        if sources:
            self.transitions(sources, dt)
        self.drive()
        g.emit(f"out->{self.members_out['mode']} = {self.s('mode')};")
        return g.lines

    def transitions(self, sources: list[ir.Mode], dt: str) -> None:
        g, m, z = self.top, self.m, self.lit(0.0)
        g.emit()
        g.emit("/* Transitions out of the current mode: every hold updated in declaration "
               "order, the first")
        g.emit("   whose condition holds with hold >= after and time_in_mode >= dwell "
               "(not for halt) fires. */")
        for n, md in enumerate(sources):
            word = "if" if n == 0 else "} else if"
            g.emit(f"{word} ({self.s('mode')} == {self.lit(float(md.id))}) {{  /* mode "
                   f"{comment_text(md.name)}, dwell {comment_text(repr(md.dwell))} */")
            reads = [rd for (src, _), rd in self.reads.items() if src == md.id]
            for rd in reads:
                g.emit(f"{self.real} {rd.array}[{len(rd.keys)}];", 2)
            g.emit("int ok;", 2)
            for rd in reads:
                g.emit(f"{rd.name}(in, {rd.array});", 2)
            for k, t in enumerate(m.transitions):
                if t.source != md.id:
                    continue
                tgt = m.modes[t.target]
                hold = self.s(f"hold_{k}")
                g.emit(f"/* transition {k} (line {t.span.line}): {comment_text(md.name)} -> "
                       f"{comment_text(tgt.name)} after {comment_text(repr(t.after))} */", 2)
                g.emit(f"ok = {self.condition(t.condition, md)};", 2)
                g.emit(f"{hold} = ok ? {hold} + {dt} : {z};", 2)
                fire = f"!fired && ok && {hold} >= {self.lit(t.after)}"
                if tgt.kind is not ir.ModeKind.HALT:   # dwell never delays a halt
                    fire += f" && {self.s('time_in_mode')} >= {self.lit(md.dwell)}"
                g.emit(f"if ({fire}) {{", 2)
                g.emit("fired = 1;", 3)
                g.emit(f"target = {self.lit(float(tgt.id))};", 3)
                g.emit("}", 2)
        g.emit("}")
        g.emit("if (fired) {")
        g.emit(f"{self.s('mode')} = target;", 2)
        resets = ["time_in_mode", *(f"hold_{k}" for k in range(len(m.transitions)))]
        resets += [n for n in TURN_GO_STATE if n in self.state_members]
        for name in resets:
            g.emit(f"{self.s(name)} = {z};", 2)
        g.emit("}")

    def drive(self) -> None:
        g = self.top
        g.emit()
        g.emit("/* The (new) mode drives; a halting mode stops both motors. */")
        g.emit(f"out->{self.members_out['v_left']} = {self.lit(0.0)};")
        g.emit(f"out->{self.members_out['v_right']} = {self.lit(0.0)};")
        first = True
        for md in self.m.modes:
            if md.kind is ir.ModeKind.HALT:
                g.emit(f"/* mode {comment_text(md.name)} ({md.id}) halts: 0, 0 */")
        for md in self.m.modes:
            if md.kind is ir.ModeKind.HALT:
                continue
            word = "if" if first else "} else if"
            first = False
            g.emit(f"{word} ({self.s('mode')} == {self.lit(float(md.id))}) {{  /* mode "
                   f"{comment_text(md.name)} ({md.kind.value}) */")
            MODE_KINDS[md.kind](self, md)
        if not first:
            g.emit("}")


def _drive_direct(mg: _MachineGen, md: ir.Mode) -> None:
    g = mg.top
    fn, typ, res = mg.run[md.id]
    g.emit(f"{typ} r;", 2)
    g.emit(f"{fn}(in, &r);", 2)
    for name in ("v_left", "v_right"):
        g.emit(f"out->{mg.members_out[name]} = r.{res[name]};", 2)


def _drive_halt(mg: _MachineGen, md: ir.Mode) -> None:
    raise AssertionError("halting modes drive nothing (handled by _MachineGen.drive)")


def _drive_turn_go(mg: _MachineGen, md: ir.Mode) -> None:
    """The watch-turn-go executor (fbdsl.semantics.machine._drive), statement for statement."""
    g, tg, s, lit = mg.top, md.turn_go, mg.s, mg.lit
    assert tg is not None
    fn, typ, res = mg.run[md.id]
    heading, dt, z = g.var[tg.heading], g.var["dt"], lit(0.0)
    vl, vr = (f"out->{mg.members_out[n]}" for n in ("v_left", "v_right"))
    g.use("fb_abs")
    g.use("fb_wrap")

    def turn(err: str, depth: int) -> None:
        # w = turn_speed if err > 0 else -turn_speed; (v_left, v_right) = (-w, w)
        g.emit(f"{vl} = {err} > {z} ? {lit(-tg.turn_speed)} : {lit(tg.turn_speed)};", depth)
        g.emit(f"{vr} = {err} > {z} ? {lit(tg.turn_speed)} : {lit(-tg.turn_speed)};", depth)

    g.emit("int watch = 1;", 2)
    g.emit(f"if ({s('tg_phase')} == {lit(TURN)}) {{  /* turning in place */", 2)
    g.emit(f"const {mg.real} err = fb_wrap({s('tg_target')} - {heading});", 3)
    g.emit(f"{s('tg_turn_left')} = {s('tg_turn_left')} - {dt};", 3)
    g.emit(f"if (fb_abs(err) > {lit(tg.tolerance)} && {s('tg_turn_left')} > {z}) {{", 3)
    turn("err", 4)
    g.emit("watch = 0;", 4)
    g.emit("} else {  /* reached, or given up: watch at once */", 3)
    g.emit(f"{s('tg_phase')} = {lit(WATCH)};", 4)
    g.emit(f"{s('tg_go_left')} = {s('tg_blocked')} != {z} ? {lit(tg.go_step)} : {z};", 4)
    g.emit("}", 3)
    g.emit("}", 2)
    g.emit("if (watch) {", 2)
    g.emit(f"{typ} r;", 3)
    g.emit("int going;", 3)
    g.emit(f"{fn}(in, &r);", 3)
    steer, speed = f"r.{res['steer']}", f"r.{res['speed']}"
    g.emit(f"going = {s('tg_go_left')} > {z} && {speed} > {z};", 3)
    g.emit(f"{s('tg_go_left')} = {s('tg_go_left')} - {dt};", 3)
    g.emit(f"if (!going && fb_abs({steer}) > {lit(tg.deadband)}) {{", 3)
    g.emit(f"{s('tg_phase')} = {lit(TURN)};", 4)
    g.emit(f"{s('tg_target')} = {heading} + {steer};", 4)
    g.emit(f"{s('tg_blocked')} = {speed} <= {z} ? {lit(1.0)} : {z};", 4)
    g.emit(f"{s('tg_turn_left')} = {lit(2.0)} * fb_abs({steer}) / {lit(tg.turn_rate)} + "
           f"{lit(0.5)};", 4)
    turn(steer, 4)
    g.emit("} else {", 3)
    g.emit(f"{vl} = {speed};", 4)
    g.emit(f"{vr} = {speed};", 4)
    g.emit("}", 3)
    g.emit("}", 2)


#: How each kind of mode produces v_left, v_right (fbdsl.semantics.machine._drive).
MODE_KINDS: dict[ir.ModeKind, Callable[[_MachineGen, ir.Mode], None]] = {
    ir.ModeKind.DIRECT: _drive_direct,
    ir.ModeKind.TURN_GO: _drive_turn_go,
    ir.ModeKind.HALT: _drive_halt,
}


def _mode_doc(m: ir.Machine) -> Iterable[str]:
    for md in m.modes:
        line = f"{md.id}: {md.name}, {md.kind.value}"
        if md.controller is not None:
            line += f", controller {md.controller.name} ({Path(md.controller.span.file).name})"
        if md.turn_go is not None:
            line += f", on {md.turn_go.heading}"
        if md.dwell:
            line += f", dwell {md.dwell!r} s"
        yield comment_text(line)
    for k, t in enumerate(m.transitions):
        after = f" after {t.after!r} s" if t.after else ""
        yield comment_text(f"transition {k} (line {t.span.line}): {m.modes[t.source].name} -> "
                           f"{m.modes[t.target].name}{after}")


def _state_doc(v: ir.StateVar) -> str:
    docs = {
        "mode": "the current mode's id (a MODE_ constant, stored as a real)",
        "time_in_mode": "seconds since the current mode was entered",
        "tg_phase": "watch-turn-go: 0 watch/go, 1 turning in place",
        "tg_target": "watch-turn-go: the heading a turn aims for, degrees",
        "tg_blocked": "watch-turn-go: 1 when the turn was decided with speed <= 0",
        "tg_turn_left": "watch-turn-go: seconds before the turn is given up",
        "tg_go_left": "watch-turn-go: seconds the robot still goes straight",
    }
    if v.name.startswith("hold_"):
        return f"seconds transition {v.name[5:]}'s condition has held"
    return docs.get(v.name, v.name)


def code(ctl: ir.Controller, real: str) -> _MachineCode:
    gen = _MachineGen(ctl, real)
    m = gen.m
    prefix = gen.prefix
    body = gen.body()
    crisp = [i.name for i in ctl.crisp_inputs]
    inputs = [Field(gen.members_in[n], comment_text(input_doc(ctl.input(n)))) for n in crisp]
    outputs = [
        Field(gen.members_out["v_left"], "left wheel speed of the active mode"),
        Field(gen.members_out["v_right"], "right wheel speed of the active mode"),
        Field(gen.members_out["mode"], f"the active mode's id ({prefix}_MODE_...)"),
    ]
    state = [Field(gen.state_members[v.name], comment_text(_state_doc(v))) for v in m.state]
    modes = [Field(gen.mode_names[md.name], comment_text(f"{md.name} ({md.kind.value})"))
             for md in m.modes]
    helpers = helper_functions(real, set().union(*(g.helpers for g in gen.gens)))
    tables: dict[str, str] = {}
    for g in gen.gens:
        for name, text in g.tables.items():
            tables.setdefault(name, text)
    source = comment_text(Path(ctl.span.file).name)
    return _MachineCode(
        prefix=prefix,
        guard=f"FBDSL_{prefix.upper()}_H",
        real=real,
        banner=f"Generated by fbdsl from {source} (switching controller "
               f"{comment_text(ctl.name)}, real = {real}). Do not edit: edit the .rules "
               "file and regenerate.",
        source_name=f"{prefix}.c",
        header_name=f"{prefix}.h",
        inputs=inputs,
        outputs=outputs,
        state=state,
        modes=modes,
        input_names=[c_string(n) for n in crisp],
        output_names=[c_string(n) for n in ir.Machine.RESULTS],
        state_names=[c_string(v.name) for v in m.state],
        mode_names=[c_string(md.name) for md in m.modes],
        needs_math=any(g.needs_math for g in gen.gens),
        helpers=helpers,
        tables=list(tables.values()),
        functions=gen.functions,
        init=[f"s->{gen.state_members[v.name]} = {c_literal(v.initial, real)};"
              for v in m.state],
        body=body,
        batch_in=[f"x.{f.member} = in[{prefix}_IN_{f.member}][i];" for f in inputs],
        batch_out=[f"out[{prefix}_OUT_{f.member}][i] = y.{f.member};" for f in outputs],
        mode_doc=list(_mode_doc(m)),
        real_note=REAL_NOTES[real] + MACHINE_REAL_NOTES[real],
    )


def generate(ctl: ir.Controller, real: str = "double") -> dict[str, str]:
    """``{"<name>.h": text, "<name>.c": text}`` of switching controller ``ctl``."""
    c = code(ctl, real)
    env = environment()
    return {
        c.header_name: env.get_template("machine.h.j2").render(c=c),
        c.source_name: env.get_template("machine.c.j2").render(c=c),
    }


__all__ = ["BOOL_C", "COMPARE_C", "MODE_KINDS", "generate"]
