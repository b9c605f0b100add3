"""Typed compilation of MDP expressions to vectorised numpy closures (no eval/exec).

An expression compiles to a :class:`CExpr`: its type (``int``, ``double`` or ``bool``), a
closure ``vec(env)`` evaluating it on every state of a block of states at once, and a closure
``exact(vals)`` evaluating it on one state with exact arithmetic (ints, Fractions, bools) —
used to fold constants and to recover exact probabilities. Type errors are reported with
their location and yield an ``error`` expression that silences follow-on errors.

Evaluation errors (division or `mod` by zero, 64-bit integer overflow) are found per state:
every expression carries an interval of its possible values, computed from the variables'
ranges, and only an operation whose operands may be 0 / may overflow gets a runtime check
(``CExpr.risky``). A check records the states where it fails in ``Env.errs``, restricted to
``Env.need``: the states where the value is used. `&`, `|`, `->` and `? :` narrow ``need``
for the operand they may skip, so `x != 0 & y/x > 1` is fine at x = 0, as in PRISM. Values
are still computed on the whole block (vectorised); only the reporting is restricted.
"""

from __future__ import annotations

import decimal
from collections.abc import Callable, Mapping

import numpy as np

from prefc.base.diagnostics import Reporter
from prefc.base.source import Span
from prefc.lang import ast
from prefc.spec.arith import (
    OVERFLOW_MESSAGE,
    div_bounds,
    fits,
    kind_text,
    mul0,
    vchecked,
    vdiv,
    vplain,
    xdiv,
)
from prefc.spec.calls import BuiltinCalls
from prefc.spec.suggest import closest, rename_fix
from prefc.spec.values import (
    DOUBLE_MAX,
    I32_MAX,
    I32_MIN,
    I64_MAX,
    I64_MIN,
    INF,
    INT_LIMIT,
    NUMERIC,
    OVERFLOW_HELP,
    CExpr,
    ConstSym,
    Env,
    EvalError,
    Exact,
    Value,
    VarSym,
    Vec,
    const_expr,
    error_expr,
    exact_number,
    scientific,
    to_exact,
)


class Scope(BuiltinCalls):
    """Names an MDP expression may use: variables, constants, formulas, defined props."""

    def __init__(
        self,
        reporter: Reporter,
        consts: Mapping[str, ConstSym],
        variables: Mapping[str, VarSym],
        formulas: Mapping[str, ast.Expr],
        props: Mapping[str, ast.Expr | None],
    ):
        self.reporter = reporter
        self.consts = consts
        self.variables = variables
        self.formulas = formulas
        self.props = props
        self._compiled: dict[str, CExpr] = {}
        self._active: list[str] = []
        self._wide_reported = self._double_eq_reported = False

    @property
    def reported_once(self) -> tuple[bool, bool]:
        """Which of the once-per-spec warnings (W0503, W0502) this scope has given."""
        return self._wide_reported, self._double_eq_reported

    # ---- entry point ----
    def compile(self, expr: ast.Expr, expect: str | None = None, what: str = "") -> CExpr:
        """Compile ``expr``; ``expect`` = "bool" | "int" | "number" reports a type mismatch."""
        c = self._compile(expr)
        self._check_wide(c)
        if expect is not None and c.type != "error":
            ok = (
                c.type in NUMERIC
                if expect == "number"
                else (c.type == expect or (expect == "double" and c.type == "int"))
            )
            if not ok:
                want = {"number": "a number", "bool": "a Boolean", "int": "an integer"}.get(
                    expect, expect
                )
                self.reporter.error(
                    "E0501",
                    f"{what or 'expression'} must be {want}, found {kind_text(c.type)}",
                    expr.span,
                    help="use floor(...) or ceil(...) to get an integer"
                    if expect == "int" and c.type == "double"
                    else None,
                )
                return error_expr(expr.span)
        return c

    def _check_wide(self, c: CExpr) -> None:
        """W0503, once per spec: an integer that may leave PRISM's 32-bit range, where
        prefc (64-bit, overflow an error) and PRISM (32-bit Java ints) disagree."""
        if c.type != "int" or self._wide_reported or (c.lo >= I32_MIN and c.hi <= I32_MAX):
            return
        self._wide_reported = True
        self.reporter.warning(
            "W0503",
            "this integer may leave PRISM's 32-bit range (-2^31 to 2^31-1): prefc computes "
            "with 64-bit integers, PRISM with 32-bit ones, so the two can differ here",
            c.span,
            help="keep the values below 2^31 if the model is also run by PRISM (Storm, like "
                 "prefc, uses 64 bits)",
        )

    def _double_equality(self, span: Span) -> None:
        """W0502, once per spec: `=` / `!=` on doubles, which PRISM decides in binary64
        while prefc folds constant arithmetic exactly (0.1 + 0.2 = 0.3 holds here)."""
        if self._double_eq_reported:
            return
        self._double_eq_reported = True
        self.reporter.warning(
            "W0502",
            "`=` / `!=` on doubles: prefc computes constant arithmetic exactly (so 0.1 + 0.2 = "
            "0.3 holds) and per-state arithmetic in binary64, PRISM always in binary64",
            span,
            help="compare with a tolerance, e.g. `abs(p - 0.3) < 1e-9`, or use integers",
        )

    # ---- the compiler proper ----
    def _fits(self, value: Value, type_: str, span: Span) -> bool:
        """Integers are 64-bit and reals binary64 in the explorer: report a constant that
        does not fit."""
        if type_ == "double" and abs(value) > DOUBLE_MAX:  # type: ignore[arg-type]
            self.reporter.error(
                "E0509",
                f"the number {scientific(value)} is beyond the range of a double (at most "
                f"about 1.8e308)",
                span,
            )
            return False
        if type_ == "int" and not -INT_LIMIT <= int(value) <= INT_LIMIT:
            shown = f"the integer {value}" if abs(int(value)) < 10**30 else \
                "an integer of more than 30 digits"
            self.reporter.error(
                "E0509",
                f"{shown} is too large (prefc's integers are 64-bit, at most 2^62 in "
                f"magnitude)",
                span,
            )
            return False
        return True

    def _compile(self, e: ast.Expr) -> CExpr:
        if isinstance(e, ast.IntLit):
            if not self._fits(e.value, "int", e.span):
                return error_expr(e.span)
            return const_expr(e.value, "int", e.span)
        if isinstance(e, ast.RealLit):
            value = exact_number(e.text)
            if value is None:
                tiny = decimal.Decimal(e.text).adjusted() < 0
                self.reporter.error("E0509", f"the number {e.text} lies far outside the range "
                                    "of a double (about 4.9e-324 to 1.8e308)", e.span,
                                    help="write 0 for a number this small" if tiny else None)
                return error_expr(e.span)
            if not self._fits(value, "double", e.span):
                return error_expr(e.span)
            return const_expr(value, "double", e.span)
        if isinstance(e, ast.BoolLit):
            return const_expr(e.value, "bool", e.span)
        if isinstance(e, ast.LastLit):
            return self._temporal(e, "last")
        if isinstance(e, ast.Name):
            return self._name(e)
        if isinstance(e, ast.Unary):
            if e.op in ast.TEMPORAL_OPS:
                return self._temporal(e, e.op)
            return self._unary(e)
        if isinstance(e, ast.Binary):
            if e.op in ast.TEMPORAL_OPS:
                return self._temporal(e, e.op)
            return self._binary(e)
        if isinstance(e, ast.Ite):
            return self._ite(e)
        if isinstance(e, ast.Call):
            return self._call(e)
        self.reporter.error("E0501", "unsupported expression in the MDP", e.span)
        return error_expr(e.span)

    def _temporal(self, e: ast.Expr, op: str) -> CExpr:
        self.reporter.error(
            "E0207",
            f"temporal operator `{op}` in an MDP expression",
            e.span,
            help="temporal operators belong in goals and defs; props and the MDP are "
            "evaluated in one state",
        )
        return error_expr(e.span)

    def _name(self, e: ast.Name) -> CExpr:
        name = e.id
        if name in self.variables:
            var = self.variables[name]
            if var.type == "bool":

                def vec_b(env: Env, name: str = name) -> np.ndarray:
                    key = ("b", name)
                    got = env.cache.get(key)
                    if got is None:
                        got = env.cols[name] != 0
                        env.cache[key] = got
                    return got

                return CExpr("bool", vec_b, lambda vals: bool(vals[name]), e.span)
            return CExpr(
                "int",
                lambda env: env.cols[name],
                lambda vals: int(vals[name]),
                e.span,
                lo=var.lo,
                hi=var.hi,
            )
        if name in self.consts:
            sym = self.consts[name]
            if not self._fits(sym.value, sym.type, e.span):
                return error_expr(e.span)
            return const_expr(sym.value, sym.type, e.span)
        if name in self.formulas or (name in self.props and self.props[name] is not None):
            return self._formula(e, name)
        if name in self.props:
            self.reporter.error(
                "E0213",
                f"`{name}` is a free prop; it has no value in an MDP expression",
                e.span,
                help="define it over the MDP's variables: prop NAME = expr;",
            )
            return error_expr(e.span)
        guess = closest(name, [*self.variables, *self.consts, *self.formulas,
                               *(p for p, v in self.props.items() if v is not None)])
        self.reporter.error(
            "E0201",
            f"undeclared name `{name}`",
            e.span,
            help=f"did you mean `{guess}`?" if guess is not None
            else "declare it as a variable of a module, a `const` or a `formula`",
            fixes=[rename_fix(e.span, guess)] if guess is not None else [],
        )
        return error_expr(e.span)

    def _formula(self, e: ast.Name, name: str) -> CExpr:
        if name in self._compiled:
            body = self._compiled[name]
        else:
            if name in self._active:
                self.reporter.error(
                    "E0204", f"formula `{name}` is defined in terms of itself", e.span
                )
                return error_expr(e.span)
            self._active.append(name)
            src = self.formulas.get(name)
            if src is None:
                src = self.props[name]
                assert src is not None
                body = self.compile(src, "bool", f"prop `{name}`")
            else:
                body = self._compile(src)
            self._active.pop()
            self._compiled[name] = body
        if body.type == "error":
            return error_expr(e.span)
        if body.is_const:
            return const_expr(body.const, body.type, e.span)  # type: ignore[arg-type]
        key = ("f", name)
        if body.risky:  # cache the value with its errors on the whole block

            def vec_r(env: Env) -> object:
                got = env.cache.get(key)
                if got is None:
                    need, errs = env.need, env.errs
                    env.need, env.errs = None, []
                    try:
                        got = (body.vec(env), env.errs)  # type: ignore[assignment]
                    finally:
                        env.need, env.errs = need, errs
                    env.cache[key] = got  # type: ignore[assignment]
                value, found = got  # type: ignore[misc]
                for span, message, help_, bad in found:
                    env.flag(span, message, help_, bad)
                return value

            return CExpr(body.type, vec_r, body.exact, e.span, lo=body.lo, hi=body.hi, risky=True)

        def vec(env: Env) -> object:
            got = env.cache.get(key)
            if got is None:
                got = body.vec(env)
                env.cache[key] = got  # type: ignore[assignment]
            return got

        return CExpr(body.type, vec, body.exact, e.span, lo=body.lo, hi=body.hi)

    def _fold(self, c: CExpr) -> CExpr:
        """Evaluate a constant expression now (exactly), reporting evaluation errors."""
        try:
            value = c.exact({})
        except EvalError as exc:
            self.reporter.error("E0509", exc.message, exc.span)
            return error_expr(c.span)
        if not self._fits(value, c.type, c.span):
            return error_expr(c.span)
        return const_expr(value, c.type, c.span)

    def _mk(
        self,
        type_: str,
        vec: Vec,
        exact: Exact,
        span: Span,
        *parts: CExpr,
        lo: float = -INF,
        hi: float = INF,
        risky: bool = False,
    ) -> CExpr:
        if type_ == "int":  # a checked result is within int64; keep the bounds finite-ish
            lo, hi = max(lo, I64_MIN), min(hi, I64_MAX)
        c = CExpr(type_, vec, exact, span, lo=lo, hi=hi, risky=risky or any(p.risky for p in parts))
        if all(p.is_const for p in parts):
            c = self._fold(c)
        self._check_wide(c)
        return c

    def _mismatch(self, e: ast.Expr, message: str) -> CExpr:
        self.reporter.error("E0501", message, e.span)
        return error_expr(e.span)

    def _unary(self, e: ast.Unary) -> CExpr:
        a = self._compile(e.operand)
        if a.type == "error":
            return a
        if e.op == "!":
            if a.type != "bool":
                return self._mismatch(e, f"`!` needs a Boolean, found {kind_text(a.type)}")
            return self._mk(
                "bool", lambda env: np.logical_not(a.vec(env)), lambda v: not a.exact(v), e.span, a
            )
        if a.type not in NUMERIC:
            return self._mismatch(e, f"`-` needs a number, found {kind_text(a.type)}")
        lo, hi = -a.hi, -a.lo
        if a.type == "int" and not fits(lo, hi):

            def vec_neg(env: Env) -> object:
                x = a.vec(env)
                env.flag(e.span, OVERFLOW_MESSAGE.format("-"), OVERFLOW_HELP, np.equal(x, I64_MIN))
                with np.errstate(all="ignore"):
                    return -x

            return self._mk(a.type, vec_neg, lambda v: -a.exact(v), e.span, a, lo=lo, hi=hi,
                            risky=True)
        return self._mk(
            a.type, lambda env: -a.vec(env), lambda v: -a.exact(v), e.span, a, lo=lo, hi=hi
        )

    def _binary(self, e: ast.Binary) -> CExpr:
        a, b = self._compile(e.left), self._compile(e.right)
        if "error" in (a.type, b.type):
            return error_expr(e.span)
        op = e.op
        if op in ast.ARITH_OPS:
            if a.type not in NUMERIC or b.type not in NUMERIC:
                return self._mismatch(
                    e, f"`{op}` needs numbers, found {kind_text(a.type)} and {kind_text(b.type)}"
                )
            if op == "/":
                zero = b.lo <= 0 <= b.hi
                lo, hi = (-INF, INF) if zero else div_bounds(a, b)
                return self._mk(
                    "double", vdiv(a, b, e.span, zero), xdiv(a, b, e.span), e.span, a, b,
                    lo=lo, hi=hi, risky=zero,
                )
            t = "int" if a.type == b.type == "int" else "double"
            fn = {"+": np.add, "-": np.subtract, "*": np.multiply}[op]
            xf: Callable[[Value, Value], Value] = {
                "+": lambda x, y: x + y,
                "-": lambda x, y: x - y,
                "*": lambda x, y: x * y,
            }[op]
            if op == "*":
                corners = [mul0(x, y) for x in (a.lo, a.hi) for y in (b.lo, b.hi)]
                lo, hi = min(corners), max(corners)
            elif op == "+":
                lo, hi = a.lo + b.lo, a.hi + b.hi
            else:
                lo, hi = a.lo - b.hi, a.hi - b.lo
            check = t == "int" and not fits(lo, hi)
            vec = vchecked(op, a, b, e.span) if check else vplain(fn, a, b)
            return self._mk(
                t,
                vec,
                lambda v: xf(a.exact(v), b.exact(v)),
                e.span,
                a,
                b,
                lo=lo,
                hi=hi,
                risky=check,
            )
        if op in ast.COMPARISON_OPS:
            both_num = a.type in NUMERIC and b.type in NUMERIC
            both_bool = a.type == b.type == "bool"
            if not (both_num or (both_bool and op in ("=", "!="))):
                return self._mismatch(
                    e, f"`{op}` cannot compare {kind_text(a.type)} with {kind_text(b.type)}"
                )
            fn = {
                "=": np.equal,
                "!=": np.not_equal,
                "<": np.less,
                "<=": np.less_equal,
                ">": np.greater,
                ">=": np.greater_equal,
            }[op]
            xc: Callable[[Value, Value], bool] = {
                "=": lambda x, y: x == y,
                "!=": lambda x, y: x != y,
                "<": lambda x, y: x < y,
                "<=": lambda x, y: x <= y,
                ">": lambda x, y: x > y,
                ">=": lambda x, y: x >= y,
            }[op]
            if op in ("=", "!=") and "double" in (a.type, b.type):
                self._double_equality(e.span)
            return self._mk("bool", vplain(fn, a, b), lambda v: xc(a.exact(v), b.exact(v)),
                            e.span, a, b)
        if op in ("&", "|", "->", "<->"):
            if a.type != "bool" or b.type != "bool":
                return self._mismatch(
                    e, f"`{op}` needs Booleans, found {kind_text(a.type)} and {kind_text(b.type)}"
                )
            vb: Callable[[object, object], object] = {
                "&": np.logical_and,
                "|": np.logical_or,
                "->": lambda x, y: np.logical_or(np.logical_not(x), y),
                "<->": np.equal,
            }[op]
            xb: Exact = {  # short-circuiting, as the vector form's error reports
                "&": lambda v: a.exact(v) and b.exact(v),
                "|": lambda v: a.exact(v) or b.exact(v),
                "->": lambda v: (not a.exact(v)) or b.exact(v),
                "<->": lambda v: a.exact(v) == b.exact(v),
            }[op]
            vec = vplain(vb, a, b)
            if b.risky and op != "<->":  # the right operand matters only where ...
                when: Callable[[object], object] = (
                    np.logical_not if op == "|" else lambda x: x  # `|`: a is false
                )

                def vec(env: Env) -> object:
                    x = a.vec(env)
                    return vb(x, env.narrowed(when(x), b))

            return self._mk("bool", vec, xb, e.span, a, b)
        return self._mismatch(e, f"operator `{op}` is not allowed in an MDP expression")

    def _ite(self, e: ast.Ite) -> CExpr:
        c, a, b = self._compile(e.cond), self._compile(e.then), self._compile(e.otherwise)
        if "error" in (c.type, a.type, b.type):
            return error_expr(e.span)
        if c.type != "bool":
            return self._mismatch(
                e.cond, f"the condition of `?:` must be a Boolean, found {kind_text(c.type)}"
            )
        if a.type == b.type:
            t = a.type
        elif a.type in NUMERIC and b.type in NUMERIC:
            t = "double"
        else:
            return self._mismatch(
                e, "the branches of `?:` have different types "
                f"({kind_text(a.type)}, {kind_text(b.type)})"
            )
        if c.is_const:  # fold the choice: `slip ? 0.7 : 1.0`
            chosen = a if c.const else b
            if t == chosen.type:
                return chosen
            if chosen.is_const:
                return const_expr(to_exact(chosen.const, t), t, e.span)  # type: ignore[arg-type]

        def exact(v: Mapping[str, int]) -> Value:
            out = a.exact(v) if c.exact(v) else b.exact(v)
            return to_exact(out, t)

        def vec(env: Env) -> object:
            cond = c.vec(env)
            x = env.narrowed(cond, a) if a.risky else a.vec(env)
            y = env.narrowed(np.logical_not(cond), b) if b.risky else b.vec(env)
            return np.where(cond, x, y)

        return self._mk(
            t, vec, exact, e.span, c, a, b, lo=min(a.lo, b.lo), hi=max(a.hi, b.hi)
        )
