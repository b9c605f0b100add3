"""Each state's index into a table over some variables (Σ (value − lo) · stride, the key
of :mod:`prefc.mdp.tables`), for a block of states. On a small block the keys of every
table met so far come out of one matrix product of their strides and the block's digits
(a few numpy calls per block, not a few per table and block: what a deep model's many small
blocks cost); the product is a sparse one, in scipy (a dense one would go to a threaded BLAS,
whose threads wait for a busy core)."""

from __future__ import annotations

from typing import Protocol

import numpy as np
import scipy.sparse as sp

from prefc.mdp.codes import FLOAT_EXACT
from prefc.spec.values import Env

KEYS_AT_ONCE = 8192  # blocks up to this many states get every known table's keys at once
# a table is remembered once met on this many blocks (the product's rows cost each block:
# not for tables of the first blocks only, replaced by a layout or a larger table later)
REMEMBER_AFTER = 8
EVERY = "every table key"  # the block cache's entry of those keys (tables x states)


class Keyed(Protocol):
    vars: tuple[int, ...]
    names: tuple[str, ...]
    los: tuple[int, ...]
    strides: tuple[int, ...]


def plain_key(env: Env, t: Keyed) -> np.ndarray:
    """``t``'s key on ``env`` from its variable columns."""
    got = None
    for name, lo, stride in zip(t.names, t.los, t.strides, strict=True):
        part = env.cols[name] - lo
        if stride != 1:
            part = part * stride
        got = part if got is None else got + part
    return np.zeros(env.n, dtype=np.int64) if got is None else got


class TableKeys:
    """The tables' keys, cached on each block; the tables met on a block whose codes are
    known are remembered (their strides one row of a matrix) for the blocks after it."""

    def __init__(self, radix: np.ndarray, mult: np.ndarray):
        self.radix, self.mult = radix.astype(np.float64), mult.astype(np.float64)
        # float division of the codes is exact (FLOAT_EXACT), and so is a key's sum
        self.exact = bool(len(radix) == 0 or float(mult[0] * radix[0]) <= FLOAT_EXACT)
        self.rows: dict[object, int] = {}  # a table's variables (or a list's key) -> row
        # each row's variables, strides and constant term (a list's offset of its table)
        self.specs: list[tuple[tuple[int, ...], tuple[int, ...], int]] = []
        self.matrix: sp.csr_matrix | None = None
        self.met: dict[object, int] = {}  # blocks that met a table not remembered yet
        self.used = np.empty(0, dtype=np.int64)  # the variables some table reads

    def key(self, env: Env, t: Keyed, codes: np.ndarray | None) -> np.ndarray:
        """``t``'s key on ``env`` (``codes``: the block's codes, None for a sub-block)."""
        ck = ("table key", t.vars)
        got = env.cache.get(ck)
        if got is not None:
            return got
        row = self.rows.get(t.vars)
        if codes is not None and row is not None and env.n <= KEYS_AT_ONCE:
            every = env.cache.get(EVERY)
            if every is None:
                every = env.cache[EVERY] = self._every(codes)
            got = every[row] if row < len(every) else plain_key(env, t)
        else:
            got = plain_key(env, t)
            if codes is not None and self.exact and row is None and self._met(t.vars):
                self.rows[t.vars] = len(self.specs)
                self.specs.append((t.vars, t.strides, 0))
                self.matrix = None
        env.cache[ck] = got
        return got

    def laid(self, env: Env, name: object, tables: list, offsets: np.ndarray,
             codes: np.ndarray | None) -> np.ndarray:
        """The keys of tables laid end to end (``name``: the layout, one per ``tables``),
        each plus its offset (tables x states): rows of the block's keys at once (a view)
        once remembered."""
        row = self.rows.get(name)
        if codes is not None and row is not None and env.n <= KEYS_AT_ONCE:
            every = env.cache.get(EVERY)
            if every is None:
                every = env.cache[EVERY] = self._every(codes)
            if row + len(tables) <= len(every):
                return every[row:row + len(tables)]
        got = np.stack([plain_key(env, t) for t in tables]) + offsets[:, None]
        if codes is not None and self.exact and row is None and self._met(name):
            self.rows[name] = len(self.specs)
            self.specs += [(t.vars, t.strides, int(o))
                           for t, o in zip(tables, offsets.tolist(), strict=True)]
            self.matrix = None
        return got

    def _met(self, name: object) -> bool:
        """Count a block meeting ``name`` unremembered; whether to remember it now."""
        self.met[name] = met = self.met.get(name, 0) + 1
        return met >= REMEMBER_AFTER

    def _every(self, codes: np.ndarray) -> np.ndarray:
        """Every remembered table's key on the block of ``codes`` (tables x states)."""
        if self.matrix is None:  # sparse: a dense product would go to a threaded BLAS
            self.used = np.array(sorted({v for vs, _, _ in self.specs for v in vs}), np.int64)
            col = {v: i for i, v in enumerate(self.used.tolist())}
            ones = len(self.used)  # the column of the constant terms (a row of ones below)
            rows, cols, vals = [], [], []
            for r, (vs, strides, const) in enumerate(self.specs):
                rows += [r] * (len(vs) + 1)
                cols += [col[v] for v in vs] + [ones]
                vals += [float(x) for x in strides] + [float(const)]
            self.matrix = sp.csr_matrix((vals, (rows, cols)),
                                        shape=(len(self.specs), ones + 1))
        # code // mult of every variable up to the last used (exact: FLOAT_EXACT); the
        # digit (value − lo) of variable i is that of i less r_i times that of i − 1
        last = int(self.used[-1]) + 1 if len(self.used) else 0
        quot = np.empty((last, len(codes)))
        np.floor(np.divide(codes.astype(np.float64)[None, :], self.mult[:last, None],
                           out=quot), out=quot)
        q = np.empty((len(self.used) + 1, len(codes)))
        used = self.used
        np.multiply(quot[np.maximum(used - 1, 0)], self.radix[used][:, None], out=q[:-1])
        np.subtract(quot[used], q[:-1], out=q[:-1])
        if len(used) and used[0] == 0:  # the first variable: its quotient is its digit
            q[0] = quot[0]
        q[-1] = 1.0
        return (self.matrix @ q).astype(np.int64)
