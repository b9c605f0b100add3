"""The tables' keys of a block all at once (:mod:`prefc.mdp.keys`) equal those from the
variable columns, on blocks of any size and on sub-blocks, for tables met in any order."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import prefc.mdp.keys as keys_module
from prefc.base.diagnostics import Reporter
from prefc.mdp.expand import Expander
from prefc.spec.model import check_model
from prefc.spec.names import collect

from .mdp_util import items_of


@dataclass
class Spec:
    vars: tuple[int, ...]
    names: tuple[str, ...]
    los: tuple[int, ...]
    strides: tuple[int, ...]


MODEL = """mdp { module m { a : [-2..3] init 0; b : [0..6] init 0; c : bool init false;
  d : [5..9] init 5; [go] a < 3 -> (a'=a+1); } }"""


def specs(ex: Expander, rng) -> list[Spec]:
    out = []
    for _ in range(6):
        vs = tuple(sorted(rng.choice(4, int(rng.integers(0, 4)), replace=False).tolist()))
        radix = [int(ex.radix[v]) for v in vs]
        strides = tuple(math.prod(radix[i + 1:]) for i in range(len(vs)))
        out.append(Spec(vs, tuple(ex.names[v] for v in vs),
                        tuple(int(ex.lo[v]) for v in vs), strides))
    return out


def _expander() -> Expander:
    reporter = Reporter()
    model = check_model(collect(items_of(MODEL), reporter), {})
    assert model is not None
    return Expander(model, reporter)


def test_every_key_at_once_equals_the_plain_key(monkeypatch) -> None:
    ex = _expander()
    rng = np.random.default_rng(3)
    tables = specs(ex, rng)
    at_once = 0
    for trial in range(40):
        n = int(rng.integers(1, 300))
        if trial == 30:  # larger blocks than KEYS_AT_ONCE: from the columns
            monkeypatch.setattr(keys_module, "KEYS_AT_ONCE", 16)
        codes = rng.integers(0, ex.space, n)
        env = ex.env(codes)
        sub = env.take(np.flatnonzero(rng.random(n) < 0.5))
        for t in rng.permutation(len(tables)).tolist():
            got = ex.table_key(env, tables[t])
            plain = keys_module.plain_key(ex.env(codes), tables[t])
            assert got.dtype == np.int64 and np.array_equal(got, plain)
            assert np.array_equal(ex.table_key(sub, tables[t]),
                                  keys_module.plain_key(sub, tables[t]))
        at_once += keys_module.EVERY in env.cache
    assert 20 <= at_once < 40  # after the first blocks, every key at once while small


def test_tables_laid_end_to_end_get_their_offsets() -> None:
    """A layout's keys (each table's key plus its offset) equal the plain ones, and once
    it has been met on REMEMBER_AFTER blocks are rows of the block's keys at once."""
    ex = _expander()
    rng = np.random.default_rng(5)
    tables = specs(ex, rng)
    offsets = np.cumsum([0, 40, 7, 900, 3, 12])
    after = keys_module.REMEMBER_AFTER
    for trial in range(after + 3):
        codes = rng.integers(0, ex.space, int(rng.integers(1, 200)))
        env = ex.env(codes)
        got = ex.laid_keys(env, "layout", tables, offsets)
        want = np.stack([keys_module.plain_key(env, t) for t in tables]) + offsets[:, None]
        assert got.dtype == np.int64 and np.array_equal(got, want)
        assert (keys_module.EVERY in env.cache) == (trial >= after)
        if trial >= after:
            assert np.shares_memory(got, env.cache[keys_module.EVERY])


def test_first_seen_is_np_unique_with_index_and_inverse() -> None:
    """The codes module's small-array np.unique: values, first occurrences, inverse."""
    from prefc.mdp.codes import first_seen

    rng = np.random.default_rng(1)
    for _ in range(200):
        a = rng.integers(0, int(rng.integers(1, 50)), int(rng.integers(1, 100)))
        want = np.unique(a, return_index=True, return_inverse=True)
        for got, ref in zip(first_seen(a), want, strict=True):
            assert np.array_equal(got, ref.reshape(-1))
