"""The built-in functions of MDP expressions (`min`, `max`, `floor`, `ceil`, `abs`, `mod`,
`pow`), compiled like the operators of :mod:`prefc.spec.expr`: a typed :class:`CExpr`
with its bounds and, where an argument may make it fail, a runtime check per state."""

from __future__ import annotations

import math
from collections.abc import Mapping
from fractions import Fraction

import numpy as np

from prefc.base.diagnostics import Reporter
from prefc.base.source import Span
from prefc.lang import ast
from prefc.spec.arith import OVERFLOW_MESSAGE, fits, kind_text, pow_bounds, to_int
from prefc.spec.values import (
    BUILTINS,
    DIV_HELP,
    I64_MIN,
    INF,
    MOD_HELP,
    MOD_NEGATIVE,
    MOD_ZERO,
    NUMERIC,
    OVERFLOW_HELP,
    CExpr,
    Env,
    EvalError,
    Exact,
    Value,
    Vec,
    error_expr,
    to_exact,
)


class BuiltinCalls:
    """The compilation of calls; :class:`prefc.spec.expr.Scope` provides the rest."""

    reporter: Reporter

    def _compile(self, e: ast.Expr) -> CExpr:
        raise NotImplementedError

    def _mismatch(self, e: ast.Expr, message: str) -> CExpr:
        raise NotImplementedError

    def _mk(self, type_: str, vec: Vec, exact: Exact, span: Span, *parts: CExpr,
            lo: float = -INF, hi: float = INF, risky: bool = False) -> CExpr:
        raise NotImplementedError

    def _call(self, e: ast.Call) -> CExpr:
        name = e.func.name
        if name not in BUILTINS:
            self.reporter.error(
                "E0201",
                f"unknown function `{name}` in an MDP expression",
                e.func.span,
                help="available: " + ", ".join(BUILTINS),
            )
            return error_expr(e.span)
        args = [self._compile(x) for x in e.args]
        if any(x.type == "error" for x in args):
            return error_expr(e.span)
        arity = {"floor": 1, "ceil": 1, "abs": 1, "mod": 2, "pow": 2}.get(name)
        if (arity is not None and len(args) != arity) or (arity is None and len(args) < 1):
            need = f"{arity} argument(s)" if arity else "at least one argument"
            return self._mismatch(e, f"`{name}` takes {need}, given {len(args)}")
        for x, src in zip(args, e.args, strict=True):
            if x.type not in NUMERIC:
                return self._mismatch(src, f"`{name}` needs numbers, found {kind_text(x.type)}")
        all_int = all(x.type == "int" for x in args)
        if name in ("min", "max"):
            t = "int" if all_int else "double"
            red = np.minimum if name == "min" else np.maximum
            pick = min if name == "min" else max

            def vec_mm(env: Env) -> object:
                out = args[0].vec(env)
                for x in args[1:]:
                    out = red(out, x.vec(env))
                return out

            return self._mk(
                t,
                vec_mm,
                lambda v: to_exact(pick(x.exact(v) for x in args), t),
                e.span,
                *args,
                lo=pick(x.lo for x in args),
                hi=pick(x.hi for x in args),
            )
        a = args[0]
        if name in ("floor", "ceil"):
            rnd = np.floor if name == "floor" else np.ceil
            xr = math.floor if name == "floor" else math.ceil
            if a.type == "int":
                return a
            lo = xr(a.lo) if math.isfinite(a.lo) else a.lo
            hi = xr(a.hi) if math.isfinite(a.hi) else a.hi
            check = not fits(lo, hi)

            def vec_r(env: Env) -> object:
                r = rnd(a.vec(env))
                if check:
                    with np.errstate(invalid="ignore"):
                        env.flag(e.span, OVERFLOW_MESSAGE.format(name), OVERFLOW_HELP,
                                 np.logical_not(np.abs(r) < 2.0**63))
                return to_int(r)

            return self._mk(
                "int", vec_r, lambda v: int(xr(a.exact(v))), e.span, a, lo=lo, hi=hi, risky=check
            )
        if name == "abs":
            lo = 0 if a.lo <= 0 <= a.hi else min(abs(a.lo), abs(a.hi))
            hi = max(abs(a.lo), abs(a.hi))
            check = a.type == "int" and not fits(lo, hi)

            def vec_abs(env: Env) -> object:
                x = a.vec(env)
                if check:
                    env.flag(e.span, OVERFLOW_MESSAGE.format("abs"), OVERFLOW_HELP,
                             np.equal(x, I64_MIN))
                with np.errstate(all="ignore"):
                    return np.abs(x)

            return self._mk(
                a.type, vec_abs, lambda v: abs(a.exact(v)), e.span, a, lo=lo, hi=hi, risky=check
            )
        b = args[1]
        if name == "mod":
            if not all_int:
                return self._mismatch(e, "`mod` needs integers")

            def x_mod(v: Mapping[str, int]) -> Value:
                d = b.exact(v)
                if d <= 0:
                    raise EvalError(MOD_ZERO if d == 0 else MOD_NEGATIVE, e.span)
                return a.exact(v) % d

            nonpositive = b.lo <= 0  # PRISM: mod(i, n) needs n > 0; then 0 <= result < n

            def v_mod(env: Env) -> object:
                d = b.vec(env)
                if nonpositive:
                    env.flag(e.span, MOD_ZERO, DIV_HELP, np.equal(d, 0))
                    env.flag(e.span, MOD_NEGATIVE, MOD_HELP, np.less(d, 0))
                with np.errstate(divide="ignore", invalid="ignore"):
                    return np.mod(a.vec(env), d)

            hi = max(0, b.hi - 1)
            return self._mk("int", v_mod, x_mod, e.span, a, b, lo=0, hi=hi, risky=nonpositive)
        # pow
        t = "int" if all_int else "double"

        def x_pow(v: Mapping[str, int]) -> Value:
            base, ex = a.exact(v), b.exact(v)
            if t == "int" and ex < 0:
                raise EvalError("`pow` of integers with a negative exponent", e.span)
            if isinstance(ex, Fraction) and ex.denominator != 1:
                raise EvalError("`pow` with a fractional exponent is not exact", e.span)
            if base == 0 and ex < 0:
                raise EvalError("`pow` of 0 with a negative exponent", e.span)
            return to_exact(Fraction(base) ** int(ex), t)

        if t == "double":

            def v_pow(env: Env) -> object:
                with np.errstate(all="ignore"):
                    return np.power(np.asarray(a.vec(env), dtype=np.float64), b.vec(env))

            return self._mk(t, v_pow, x_pow, e.span, a, b)
        negative = b.lo < 0
        lo, hi = pow_bounds(a, b)
        check = not fits(lo, hi)

        def v_ipow(env: Env) -> object:
            base, ex = a.vec(env), b.vec(env)
            if negative:
                neg = np.less(ex, 0)
                env.flag(e.span, "`pow` of integers with a negative exponent",
                         "use a double base, e.g. pow(1.0 * x, y)", neg)
                ex = np.where(neg, 0, ex)
            if check:
                with np.errstate(all="ignore"):
                    big = np.abs(np.power(np.asarray(base, dtype=np.float64), ex)) >= 2.0**63
                env.flag(e.span, OVERFLOW_MESSAGE.format("pow"), OVERFLOW_HELP, big)
                ex = np.where(big, 0, ex)
            with np.errstate(all="ignore"):
                return np.power(base, ex)

        return self._mk(t, v_ipow, x_pow, e.span, a, b, lo=lo, hi=hi, risky=negative or check)
