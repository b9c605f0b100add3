"""Values and compiled expressions of the MDP language: the types the expression compiler
(:mod:`prefc.spec.expr`) produces and exploration evaluates."""

from __future__ import annotations

import decimal
import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from prefc.base.source import Span

Value = int | Fraction | bool
NUMERIC = ("int", "double")
INT_LIMIT = 1 << 62  # integer constants beyond this cannot be explored (int64 codes)
DOUBLE_MAX = Fraction(sys.float_info.max)  # real constants beyond this are no binary64
I64_MIN, I64_MAX = -(1 << 63), (1 << 63) - 1
INF = math.inf
DIV_HELP = (
    "guard it, e.g. `x != 0 & y/x > 1` or `x = 0 ? 0 : y/x`: `&`, `|`, `=>` and `? :` "
    "evaluate an operand only in the states where it is needed"
)
OVERFLOW_HELP = (
    "prefc's integers are 64-bit (magnitude below 2^63, about 9.2e18); bound the operands, "
    "e.g. with min(...), or compute with doubles"
)
I32_MIN, I32_MAX = -(1 << 31), (1 << 31) - 1  # PRISM's integers (W0503 beyond)
MOD_ZERO = "`mod` by zero"
MOD_NEGATIVE = "`mod` by a negative number (PRISM's mod(i, n) needs n > 0)"
MOD_HELP = "mod(i, n) is i - n * floor(i / n) for n > 0, as in PRISM; write mod(i, -n) instead"
BUILTINS = ("min", "max", "floor", "ceil", "mod", "pow", "abs")


class EvalError(Exception):
    """Exact evaluation failed (division by zero, ...); carries the offending span."""

    def __init__(self, message: str, span: Span):
        super().__init__(message)
        self.message, self.span = message, span


def failed_states(errs: list[tuple[Span, str, str, np.ndarray]]) -> np.ndarray | None:
    """The states where any of ``errs`` occurred (None: nowhere)."""
    failed = None
    for *_, bad in errs:
        failed = bad if failed is None else failed | bad
    return failed


@dataclass
class Env:
    """A block of ``n`` states: one int64 column per variable, plus a per-block cache."""

    n: int
    cols: dict[str, np.ndarray]
    cache: dict[object, np.ndarray] = field(default_factory=dict)
    need: object = None  # bool mask of the states whose value is used (None: all)
    errs: list[tuple[Span, str, str, np.ndarray]] = field(default_factory=list)

    def take(self, idx: np.ndarray) -> Env:
        """The sub-block of the states at positions ``idx``."""
        return Env(int(idx.shape[0]), {k: v[idx] for k, v in self.cols.items()})

    def flag(self, span: Span, message: str, help: str, bad: object) -> None:
        """Record an evaluation error at the states ``bad`` (where the value is needed)."""
        if np.ndim(bad) == 0:
            if not bad:
                return
            bad = np.ones(self.n, dtype=bool)
        if self.need is not None:
            bad = np.logical_and(bad, self.need)
        if bad.any():  # type: ignore[union-attr]
            self.errs.append((span, message, help, np.broadcast_to(bad, (self.n,))))

    def evaluate(self, c: CExpr, need: np.ndarray | None = None
                 ) -> tuple[np.ndarray, list[tuple[Span, str, str, np.ndarray]]]:
        """``c`` on every state of the block, and the evaluation errors it met where ``need``
        holds (each: span, message, help, the states' mask)."""
        if not c.risky:
            return c.full(self), []
        self.need, self.errs = need, []
        try:
            value = c.full(self)
        finally:
            self.need = None
        errs, self.errs = self.errs, []
        return value, errs

    def narrowed(self, mask: object, c: CExpr) -> object:
        """``c`` evaluated with its errors reported only where ``mask`` (and ``need``) hold."""
        old = self.need
        self.need = mask if old is None else np.logical_and(old, mask)
        try:
            return c.vec(self)
        finally:
            self.need = old


Vec = Callable[[Env], object]
Exact = Callable[[Mapping[str, int]], Value]


@dataclass(frozen=True)
class CExpr:
    type: str  # "int" | "double" | "bool" | "error"
    vec: Vec
    exact: Exact
    span: Span
    const: Value | None = None
    is_const: bool = False
    lo: float = -INF  # bounds of the value (numbers; ints exact)
    hi: float = INF
    risky: bool = False  # evaluation may record an error (division by 0, overflow)

    def full(self, env: Env) -> np.ndarray:
        """The value on every state of ``env`` as an array of length ``env.n``."""
        v = self.vec(env)
        if np.ndim(v) == 0:
            dtype = {"bool": bool, "int": np.int64}.get(self.type, np.float64)
            return np.full(env.n, v, dtype=dtype)
        return v  # type: ignore[return-value]


def error_expr(span: Span) -> CExpr:
    return CExpr("error", lambda env: 0, lambda vals: 0, span)


def const_expr(value: Value, type_: str, span: Span) -> CExpr:
    """A constant, its vector form a numpy scalar of the right kind."""
    if type_ == "bool":
        v: object = bool(value)
    elif type_ == "int":
        v = np.int64(int(value))
    else:
        v = float(value)
    lo = hi = (int(value) if type_ == "int" else float(value)) if type_ != "bool" else 0
    return CExpr(type_, lambda env: v, lambda vals: value, span, value, True, lo, hi)


EXPONENT_LIMIT = 400  # |decimal exponent| beyond this is far outside binary64


def exact_number(text: str) -> Fraction | None:
    """The exact value of a numeric literal (`0.7`, `1e-3`, `1/3`), or None when its decimal
    exponent lies beyond ±EXPONENT_LIMIT: far outside binary64, and slow to hold exactly
    (`1e999999999` is a number of a billion digits)."""
    text = text.strip()
    try:
        first = decimal.Decimal(text.split("/")[0])  # lazy: the exponent, no digits
    except decimal.InvalidOperation:
        first = None
    if first is not None and first.is_finite() and first \
            and abs(first.adjusted()) > EXPONENT_LIMIT:
        return None
    return Fraction(text)


def scientific(value: Value) -> str:
    """A number of any size in short scientific notation (1.000e+3080), exactly rounded."""
    with decimal.localcontext() as ctx:
        ctx.prec, ctx.Emax, ctx.Emin = 4, decimal.MAX_EMAX, decimal.MIN_EMIN
        exact = Fraction(value)
        return f"{decimal.Decimal(exact.numerator) / decimal.Decimal(exact.denominator):.3e}"


def to_exact(value: Value, type_: str) -> Value:
    if type_ == "bool":
        return bool(value)
    if type_ == "int":
        return int(value)
    return Fraction(value)


def format_value(value: Value, type_: str) -> str:
    if type_ == "bool":
        return "true" if value else "false"
    if isinstance(value, Fraction) and value.denominator != 1:
        return str(value)
    return str(int(value)) if type_ == "int" else str(value)


@dataclass(frozen=True)
class VarSym:
    name: str
    type: str  # "int" | "bool"
    lo: float = -INF
    hi: float = INF


@dataclass(frozen=True)
class ConstSym:
    name: str
    type: str
    value: Value
