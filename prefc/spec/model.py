"""The checked `mdp { }` block: a :class:`SymbolicModel` (DESIGN.md §2, §3).

Constants are resolved (``-D`` overrides applied and checked against their types), variables
get their ranges and mixed-radix encoding, and every guard, probability, update, prop and
`terminate when` condition is compiled to a vectorised expression (:mod:`prefc.spec.expr`).
Exploration (:mod:`prefc.mdp.explore`) and the PRISM export both read this one model.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction

from prefc.base.diagnostics import Diagnostic, Label, Reporter
from prefc.base.source import Span
from prefc.lang import ast
from prefc.lang.prism import PrismModel
from prefc.spec.expr import Scope
from prefc.spec.names import Declarations
from prefc.spec.values import (
    DOUBLE_MAX,
    INT_LIMIT,
    CExpr,
    ConstSym,
    VarSym,
    exact_number,
    format_value,
    to_exact,
)

PROB_TOLERANCE = 1e-9
END_ACTION = "end"  # the implicit action of states where `terminate when` holds
STEP_ACTION = "step"  # the single action of a model whose commands are all unlabelled
DEADLOCK_ACTION = "_deadlock"  # PRISM models: the self-loop added to deadlock states


@dataclass(frozen=True)
class Rejected:
    """Why a `-D` value is not a value of its constant's type (the text of an E0212)."""

    reason: str
    help: str | None = None


_TYPE_HELP = {"bool": "use true or false", "int": "use an integer like 10"}
_OUT_OF_RANGE = {
    "int": "the value is too large for a 64-bit integer",
    "double": "the value is outside the range of a double (about 4.9e-324 to 1.8e308)",
}


def parse_override(name: str, text: str, type_: str) -> int | Fraction | bool | Rejected:
    """The value of `-D name=text` for a constant of type `type_`, or why it has none."""
    wrong_type = f"`{name}` is {_article(type_)} constant"
    value: int | Fraction | bool | None
    if type_ == "bool":
        value = {"true": True, "false": False}.get(text.strip().lower())
    elif type_ == "int":
        digits = re.fullmatch(r"[+-]?0*([0-9]+)", text.strip())
        if digits is not None and len(digits[1]) > 20:  # past int64 without converting it
            return Rejected(_OUT_OF_RANGE["int"])
        value = None if digits is None else int(text)
    else:
        try:
            value = exact_number(text)
        except (ValueError, ZeroDivisionError):
            return Rejected(wrong_type, "use a number like 0.7 or 1/3")
        if value is None:  # an exponent far beyond binary64's
            return Rejected(_OUT_OF_RANGE["double"])
    if value is None:
        return Rejected(wrong_type, _TYPE_HELP[type_])
    limit = {"int": INT_LIMIT, "double": DOUBLE_MAX}.get(type_)
    if limit is not None and abs(value) > limit:
        return Rejected(_OUT_OF_RANGE[type_])
    return value


def _article(type_: str) -> str:
    return f"an {type_}" if type_ == "int" else f"a {type_}"


class Constants(Mapping[str, ConstSym]):
    """All constants, each resolved on first use (so declaration order does not matter)."""

    def __init__(
        self,
        decls: Mapping[str, ast.ConstDecl],
        overrides: Mapping[str, str],
        formulas: Mapping[str, ast.Expr],
        reporter: Reporter,
    ):
        self.decls, self.overrides, self.formulas, self.reporter = (
            decls,
            overrides,
            formulas,
            reporter,
        )
        self.done: dict[str, ConstSym] = {}
        self.active: set[str] = set()

    def __getitem__(self, name: str) -> ConstSym:
        if name in self.done:
            return self.done[name]
        decl = self.decls[name]
        type_ = decl.type
        value: int | Fraction | bool = to_exact(0, type_)
        if name in self.active:
            self.reporter.error(
                "E0211", f"constant `{name}` is defined in terms of itself", decl.name.span
            )
            return ConstSym(name, type_, value)
        self.active.add(name)
        if name in self.overrides:
            parsed = parse_override(name, self.overrides[name], type_)
            if isinstance(parsed, Rejected):
                self.reporter.error(
                    "E0212",
                    f"-D {name}={self.overrides[name]}: {parsed.reason}",
                    decl.name.span,
                    help=parsed.help,
                )
            else:
                value = to_exact(parsed, type_)
        elif decl.value is None:
            self.reporter.error(
                "E0211",
                f"constant `{name}` has no value",
                decl.name.span,
                help=f"give it one here or on the command line: -D {name}=...",
            )
        else:
            scope = Scope(self.reporter, self, {}, self.formulas, {})
            c = scope.compile(decl.value, type_, f"the value of `{name}`")
            if c.type != "error":
                if not c.is_const:
                    self.reporter.error(
                        "E0501",
                        f"the value of `{name}` must be a constant expression",
                        decl.value.span,
                    )
                else:
                    value = to_exact(c.const, type_)  # type: ignore[arg-type]
        self.active.discard(name)
        sym = ConstSym(name, type_, value)
        self.done[name] = sym
        return sym

    def __iter__(self):
        return iter(self.decls)

    def __len__(self) -> int:
        return len(self.decls)

    def __contains__(self, name: object) -> bool:
        return name in self.decls


@dataclass
class Variable:
    name: str
    type: str  # "int" | "bool"
    lo: int
    hi: int
    init: int
    module: int
    decl: ast.VarDecl
    mult: int = 1
    shared: bool = False  # a PRISM `global`: any module's unlabelled commands update it

    @property
    def radix(self) -> int:
        return self.hi - self.lo + 1


@dataclass
class Update:
    var: int
    value: CExpr
    node: ast.Assignment


@dataclass
class Branch:
    prob: CExpr | None  # None: probability 1
    end: bool
    updates: list[Update]
    node: ast.Branch


@dataclass
class Command:
    module: int
    action: int | None
    guard: CExpr
    branches: list[Branch]
    node: ast.Command


@dataclass
class Module:
    name: str
    node: ast.Module
    vars: list[int] = field(default_factory=list)
    sync: dict[int, list[Command]] = field(default_factory=dict)  # action -> commands
    env: list[Command] = field(default_factory=list)  # `[]` commands


@dataclass
class SymbolicModel:
    """The checked `mdp` block. The explicit form (listed `state`s) has no variables or
    modules: :mod:`prefc.mdp.explicit_form` reads its states from the block."""

    block: ast.MdpBlock
    declarations: Declarations
    constants: Constants
    variables: list[Variable] = field(default_factory=list)
    modules: list[Module] = field(default_factory=list)
    actions: list[str] = field(default_factory=list)
    terminate: list[CExpr] = field(default_factory=list)
    props: dict[str, CExpr | None] = field(default_factory=dict)  # sorted; None: free prop
    deadlock_action: int | None = None  # PRISM: deadlock states loop on this action
    diagnostics: list[Diagnostic] = field(default_factory=list)  # the warnings of the check

    @property
    def prism(self) -> PrismModel | None:
        """The PRISM model this was read from (PRISM's semantics), or None."""
        return self.block if isinstance(self.block, PrismModel) else None

    @property
    def is_explicit(self) -> bool:
        return self.block.is_explicit

    @property
    def valuation_space(self) -> int:
        """How many valuations the variables' ranges admit (an upper bound on the states)."""
        return math.prod(v.radix for v in self.variables)

    def widest_variables(self, n: int = 3) -> str:
        """The variables with the largest ranges, e.g. ``x (1,000,001 values), y (4 values)``."""
        widest = sorted(self.variables, key=lambda v: -v.radix)[:n]
        return ", ".join(f"{v.name} ({v.radix:,} values)" for v in widest)

    @property
    def anchor(self) -> Span:
        """Where model-wide diagnostics point: the `mdp` keyword."""
        s = self.block.span
        return Span(s.source, s.start, min(s.end, s.start + 3))


def resolve_constants(
    consts_d: Mapping[str, ast.ConstDecl],
    formulas: Mapping[str, ast.Expr],
    overrides: Mapping[str, str],
    reporter: Reporter,
) -> Constants:
    """Every constant's value (overrides applied, each checked against its type)."""
    consts = Constants(consts_d, overrides, formulas, reporter)
    for name in overrides:
        if name not in consts_d:
            known = ", ".join(sorted(consts_d)) or "none"
            reporter.error(
                "E0212",
                f"-D {name}=...: there is no constant named `{name}`",
                help=f"declared constants: {known}",
            )
    for name in consts_d:
        _ = consts[name]
    return consts


@dataclass
class CommandMemo:
    """Compiled commands kept across checks of one document (the language server's keystroke
    path). A command compiles the same while its ast node, its module's place, the names it
    can see (variables, modules, constants, formulas, props) and the once-per-spec warnings
    already given are the same; only commands that gave no diagnostic are kept."""

    scope: tuple = ()
    refs: tuple = ()  # the formulas and props whose ids are in scope, kept alive
    commands: dict[int, tuple[ast.Command, int, tuple[bool, bool], Command]] = field(
        default_factory=dict)

    def enter(self, variables: list[Variable], modules: list[Module],
              consts: Mapping[str, ConstSym], formulas: Mapping[str, ast.Expr],
              props: Mapping[str, ast.Expr | None]) -> None:
        """Start a check: forget every command if what the commands see has changed."""
        refs = (*formulas.values(), *props.values())
        scope = (tuple((v.name, v.type, v.lo, v.hi, v.module, v.shared) for v in variables),
                 tuple(m.name for m in modules), tuple(consts.items()),
                 tuple((k, id(e)) for k, e in formulas.items()),
                 tuple((k, id(e)) for k, e in props.items()))
        if scope != self.scope:
            self.scope, self.refs, self.commands = scope, refs, {}

    def get(self, cmd: ast.Command, module: int, seen: tuple[bool, bool]) -> Command | None:
        kept = self.commands.get(id(cmd))
        if kept is None or kept[0] is not cmd or kept[1] != module or kept[2] != seen:
            return None
        return kept[3]


def check_model(declarations: Declarations, overrides: Mapping[str, str],
                memo: CommandMemo | None = None) -> SymbolicModel | None:
    """The spec's checked MDP, or None when it has no `mdp` block (the constants and the
    ``-D`` overrides are checked either way); raises PrefcError with every diagnostic.
    A memo keeps compiled commands from one call to the next (the result is the same)."""
    reporter = Reporter()
    consts = resolve_constants(declarations.consts, declarations.formulas, overrides, reporter)
    model = None
    if declarations.blocks:
        model = SymbolicModel(declarations.blocks[0], declarations, consts)
        if not model.is_explicit:
            _compile_modules(model, reporter, memo if model.prism is None else None)
    reporter.raise_if_errors()
    if model is not None:
        model.diagnostics = list(reporter.diagnostics)
    return model


def _compile_modules(model: SymbolicModel, reporter: Reporter,
                     memo: CommandMemo | None = None) -> None:
    block, consts, formulas = model.block, model.constants, model.declarations.formulas
    modules_ast = block.modules
    if not modules_ast:
        reporter.error("E0514", "the mdp block declares no modules and no states", model.anchor)
        return

    const_scope = Scope(reporter, consts, {}, formulas, {})
    variables: list[Variable] = []
    var_index: dict[str, int] = {}
    modules: list[Module] = []
    reserved = {k: d.name for k, d in model.declarations.named.items()
                if isinstance(d, ast.ConstDecl | ast.FormulaDecl | ast.PropDecl)}
    seen_modules: dict[str, ast.Ident] = {}
    prism = model.prism
    for decl in prism.global_vars if prism is not None else ():
        if decl.name.name in var_index:
            reporter.error("E0511", f"`{decl.name.name}` is already declared", decl.name.span)
            continue
        var = _declare_var(decl, -1, const_scope, reporter)
        var.shared = True
        var_index[decl.name.name] = len(variables)
        variables.append(var)
    for mi, mod in enumerate(modules_ast):
        if mod.name.name in seen_modules:
            reporter.error(
                "E0511",
                f"module `{mod.name.name}` is declared twice",
                mod.name.span,
                labels=[Label(seen_modules[mod.name.name].span, "first declared here")],
            )
        seen_modules.setdefault(mod.name.name, mod.name)
        cm = Module(mod.name.name, mod)
        modules.append(cm)
        for decl in mod.variables:
            name = decl.name.name
            clash = var_index.get(name)
            if clash is not None or name in reserved:
                first = (
                    variables[clash].decl.name.span if clash is not None else reserved[name].span
                )
                reporter.error(
                    "E0511",
                    f"`{name}` is already declared",
                    decl.name.span,
                    labels=[Label(first, "first declared here")],
                )
                continue
            var = _declare_var(decl, mi, const_scope, reporter)
            var_index[name] = len(variables)
            cm.vars.append(len(variables))
            variables.append(var)

    props_d = model.declarations.props
    prop_exprs = {k: v.expr for k, v in props_d.items()}
    scope = Scope(
        reporter,
        consts,
        {v.name: VarSym(v.name, v.type, v.lo, v.hi) for v in variables},
        formulas,
        prop_exprs,
    )
    actions: list[str] = []
    action_index: dict[str, int] = {}  # name -> its place in actions
    for mod in modules_ast:
        for cmd in mod.commands:
            if cmd.action is not None and cmd.action.name == END_ACTION:
                reporter.error(
                    "E0511", "the action name `end` is reserved", cmd.action.span,
                    help="`end` is the implicit action of states where `terminate when` holds",
                )
            elif cmd.action is not None and cmd.action.name not in action_index:
                action_index[cmd.action.name] = len(actions)
                actions.append(cmd.action.name)
    if not any(mod.commands for mod in modules_ast):
        reporter.error(
            "E0514",
            "the mdp block has no commands: no state could move or end",
            modules_ast[0].name.span,
            help="add guarded commands to a module, e.g. `[stop] true -> end;`",
        )
        return
    implicit_step = not actions
    if implicit_step:
        actions.append(STEP_ACTION)
    if memo is not None:
        memo.enter(variables, modules, consts, formulas, prop_exprs)
        memo.commands = {id(c): memo.commands[id(c)] for mod in modules_ast
                         for c in mod.commands if id(c) in memo.commands}  # drop the gone
    for mi, mod in enumerate(modules_ast):
        for cmd in mod.commands:
            seen = scope.reported_once
            cc = memo.get(cmd, mi, seen) if memo is not None else None
            if cc is None:
                before = len(reporter.diagnostics)
                cc = _compile_command(cmd, mi, scope, variables, var_index, modules, reporter)
                if memo is not None and len(reporter.diagnostics) == before:
                    memo.commands[id(cmd)] = (cmd, mi, seen, cc)
            if cmd.action is None:
                modules[mi].env.append(cc)
            elif cmd.action.name != END_ACTION:
                cc.action = action_index[cmd.action.name]
                modules[mi].sync.setdefault(cc.action, []).append(cc)
    terminate = [
        scope.compile(t.condition, "bool", "a `terminate when` condition")
        for t in block.items
        if isinstance(t, ast.TerminateWhen)
    ]
    if prism is not None:
        name = DEADLOCK_ACTION
        while name in actions:
            name = "_" + name
        model.deadlock_action = len(actions)
        actions.append(name)
        if prism.init is not None:
            _initial_block(prism.init, scope, variables, reporter)
    if terminate:
        actions.append(END_ACTION)
    props: dict[str, CExpr | None] = {}
    for name in sorted(props_d):
        expr = props_d[name].expr
        props[name] = None if expr is None else scope.compile(expr, "bool", f"prop `{name}`")
    _check_encoding(variables, block, reporter)
    model.variables, model.modules, model.actions = variables, modules, actions
    model.terminate, model.props = terminate, props


def _initial_block(init: ast.Expr, scope: Scope, variables: list[Variable],
                   reporter: Reporter) -> None:
    """PRISM's `init ... endinit`: the variables' initial values from its one state."""
    from prefc.spec.prism_model import initial_valuation

    cond = scope.compile(init, "bool", "the `init` block")
    found = initial_valuation(init, cond, [v.name for v in variables],
                              [v.lo for v in variables], [v.radix for v in variables],
                              reporter)
    for v, x in zip(variables, found or (), strict=False):
        v.init = x


def _declare_var(decl: ast.VarDecl, module: int, scope: Scope, reporter: Reporter) -> Variable:
    """A variable; after a reported error it still exists (range [0..0]) to avoid cascades."""
    name = decl.name.name
    if isinstance(decl.type, ast.BoolType):
        type_, lo, hi = "bool", 0, 1
    else:
        type_, bounds = "int", []
        for bound in (decl.type.low, decl.type.high):
            c = scope.compile(bound, "int", "a range bound")
            if c.type != "error" and not c.is_const:
                reporter.error("E0511", "a range bound must be a constant expression", bound.span)
            bounds.append(int(c.const) if c.is_const else 0)  # type: ignore[arg-type]
        lo, hi = bounds
        if lo > hi:
            reporter.error(
                "E0511",
                f"the range of `{name}` is empty ([{lo}..{hi}])",
                decl.type.span,
                help="the lower bound must not exceed the upper bound",
            )
            lo = hi = 0
    init = lo
    if decl.init is not None:
        c = scope.compile(decl.init, type_, f"the initial value of `{name}`")
        if c.type != "error" and not c.is_const:
            reporter.error(
                "E0511", "an initial value must be a constant expression", decl.init.span
            )
        elif c.is_const and not lo <= int(c.const) <= hi:  # type: ignore[arg-type]
            reporter.error(
                "E0511",
                f"the initial value {int(c.const)} of `{name}` is outside [{lo}..{hi}]",  # type: ignore[arg-type]
                decl.init.span,
            )
        elif c.is_const:
            init = int(c.const)  # type: ignore[arg-type]
    return Variable(name, type_, lo, hi, init, module, decl)


def _compile_command(
    cmd: ast.Command,
    module: int,
    scope: Scope,
    variables: list[Variable],
    var_index: Mapping[str, int],
    modules: list[Module],
    reporter: Reporter,
) -> Command:
    guard = scope.compile(cmd.guard, "bool", "a guard")
    branches: list[Branch] = []
    several = len(cmd.branches) > 1
    for br in cmd.branches:
        prob = None
        if br.prob is not None:
            prob = scope.compile(br.prob, "double", "a probability")
        elif several:
            reporter.error(
                "E0502",
                "a branch without a probability in a command with several branches",
                br.span,
                help="write `p : update` for every branch",
            )
        updates: list[Update] = []
        first: dict[str, ast.Assignment] = {}
        for asg in br.assignments:
            name = asg.var.name
            vi = var_index.get(name)
            if vi is None:
                reporter.error(
                    "E0201",
                    f"`{name}` is not a variable",
                    asg.var.span,
                    help="only variables declared in a module can be updated",
                )
                continue
            var = variables[vi]
            if var.module != module and not var.shared:
                reporter.error(
                    "E0505",
                    f"module `{modules[module].name}` updates `{name}`, a variable of module "
                    f"`{modules[var.module].name}`",
                    asg.var.span,
                    labels=[Label(var.decl.name.span, "declared here")],
                    help="a module may only update its own variables; synchronise on an "
                    "action instead",
                )
                continue
            if name in first:
                reporter.error(
                    "E0512",
                    f"`{name}` is updated twice in one branch",
                    asg.var.span,
                    labels=[Label(first[name].span, "first update")],
                )
                continue
            first[name] = asg
            value = scope.compile(asg.value, var.type, f"the new value of `{name}`")
            updates.append(Update(vi, value, asg))
        branches.append(Branch(prob, br.kind == "end", updates, br))
    probs = [b.prob for b in branches if b.prob is not None]
    if len(probs) == len(branches) and all(p.is_const for p in probs):
        total = sum((Fraction(p.const) for p in probs), Fraction(0))  # type: ignore[arg-type]
        if abs(float(total) - 1.0) > PROB_TOLERANCE:
            reporter.error(
                "E0502",
                f"the probabilities of this command sum to {format_value(total, 'double')}",
                command_head(cmd),
                help="the branch probabilities of a command must sum to 1",
            )
    return Command(module, None, guard, branches, cmd)


def _check_encoding(variables: list[Variable], block: ast.MdpBlock, reporter: Reporter) -> None:
    mult = 1
    for var in reversed(variables):
        var.mult = mult
        mult *= var.radix
    if mult > (1 << 62):
        reporter.error(
            "E0508",
            "the variables' ranges admit more than 2^62 valuations; prefc cannot encode them",
            Span(block.span.source, block.span.start, block.span.start + 3),
            help="shrink the ranges",
        )


def command_head(cmd: ast.Command) -> Span:
    """The span of a command up to its `->` (the guard and action), for diagnostics."""
    end = cmd.guard.span.end
    return Span(cmd.span.source, cmd.span.start, end)
