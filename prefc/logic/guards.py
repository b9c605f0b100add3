"""Transition guards: propositional formulas over the atoms, as BDDs (the ``dd`` package).

A guard stands for the set of letters (sets of true atoms) that satisfy it. All guards of a
process live in one BDD manager (``SPACE``), so that guards of different automata combine and
equal guards are the same node (``key``). Variables are declared on first use; nothing below
depends on the variable order (no dynamic reordering either, so node keys are stable while a
guard is referenced).

Two BDD engines stand behind one small adapter (``new_manager``): CUDD (``dd.cudd``, C, in
``dd``'s binary wheels) when it imports, else ``dd``'s pure-Python ``dd.autoref``;
``PREFC_BDD=autoref`` chooses the latter. Both give reduced ordered BDDs of one variable
order, so guard texts, letter orders and state numberings are identical across the two.
"""

from __future__ import annotations

import gc
import os
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import dd.autoref
import dd.bdd
import numpy as np

from prefc.logic.alphabet import Letter

try:  # CUDD through dd's Cython wrapper: the fast engine
    import dd.cudd as _cudd
except ImportError:  # pragma: no cover - a dd built without CUDD
    _cudd = None

Guard = Any  # a dd Function (dd.cudd or dd.autoref) of the space's manager
CUDD_MEMORY = 256 * 2**20  # bytes CUDD plans its tables for (they grow on demand)
CUDD_CACHE = 2**14  # computed-table slots at first: CUDD's default takes ms to allocate
_MAX_MEMO = 1_000_000  # least letters remembered (with their nodes) before starting afresh
MAX_SCRATCH_VARS = 5_000
BACKENDS = ("cudd", "autoref") if _cudd is not None else ("autoref",)


def default_backend() -> str:
    """``cudd`` when available, unless ``PREFC_BDD`` names another engine."""
    want = os.environ.get("PREFC_BDD", "")
    return want if want in BACKENDS else BACKENDS[0]


def new_manager(backend: str | None = None) -> Any:
    """A fresh BDD manager of the engine ``backend`` (default: ``default_backend()``),
    dynamic reordering off."""
    backend = backend or default_backend()
    if backend == "cudd" and _cudd is not None:
        bdd = _cudd.BDD(memory_estimate=CUDD_MEMORY, initial_cache_size=CUDD_CACHE)
    elif backend == "autoref":
        bdd = dd.autoref.BDD()
    else:
        raise ValueError(f"unknown BDD engine {backend!r} (one of {', '.join(BACKENDS)})")
    bdd.configure(reordering=False)
    return bdd


@contextmanager
def paused_gc() -> Iterator[None]:
    """No cyclic garbage collection inside: BDD work allocates millions of small objects and
    Python's collector would rescan them (40% of a large translation); reference counting
    still frees them."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


class GuardSpace:
    """One BDD manager with one variable per atom."""

    def __init__(self, backend: str | None = None) -> None:
        self.backend = backend or default_backend()
        self.bdd = new_manager(self.backend)
        release(self.bdd)  # guards may outlive the space (in caches, in kept DFAs)
        self.true: Guard = self.bdd.true
        self.false: Guard = self.bdd.false
        self._min_letter: dict[int, tuple[Guard, tuple[int, int] | None]] = {}
        self._vars: dict[str, Guard] = {}
        self._names: list[str] = []  # the declared names, sorted (see _rank_names)
        self._bit: dict[str, int] | None = None
        self._scratch: Any = None
        self.scratch_tags = 0  # variable prefixes handed out in the scratch manager

    def scratch(self) -> Any:
        """A work manager of the same engine, reused across translations (starting a CUDD
        manager costs ~1 ms, the whole of a small translation): each translation declares
        fresh variables (``scratch_tags``), so earlier ones never sit below its atoms;
        replaced once it holds ``MAX_SCRATCH_VARS`` variables."""
        if self._scratch is None or len(self._scratch.vars) > MAX_SCRATCH_VARS:
            self._scratch = new_manager(self.backend)
            release(self._scratch)
        return self._scratch

    def var(self, name: str) -> Guard:
        """The guard ``name`` (the atom is true)."""
        got = self._vars.get(name)
        if got is None:
            if name not in self.bdd.vars:
                self.bdd.declare(name)
                self._bit = None  # the ranks of the names change
            got = self._vars[name] = self.bdd.var(name)
        return got

    def letter(self, letter: Iterable[str], atoms: Iterable[str]) -> Guard:
        """The cube of one letter over ``atoms`` (atoms not in the letter are false)."""
        inside = set(letter)
        g = self.true
        for a in atoms:
            g = g & (self.var(a) if a in inside else ~self.var(a))
        return g

    def cube(self, values: dict[str, bool]) -> Guard:
        """The conjunction of literals ``atom = value``."""
        g = self.true
        for a, v in values.items():
            g = g & (self.var(a) if v else ~self.var(a))
        return g

    # -- reading a guard --------------------------------------------------------------------

    @staticmethod
    def key(g: Guard) -> int:
        """The node id: equal guards have equal keys (while referenced)."""
        return int(g)

    def branches(self, g: Guard) -> tuple[str, Guard, Guard]:
        """(variable, low cofactor, high cofactor) of a non-constant guard."""
        return self._branches(g)

    def _branches(self, g: Guard) -> tuple[str, Guard, Guard]:
        """(variable, low cofactor, high cofactor) of a non-constant guard."""
        low, high = g.low, g.high
        if g.negated:  # complemented edge: the cofactors of the complement
            low, high = ~low, ~high
        return g.var, low, high

    def min_letter(self, g: Guard) -> tuple[str, ...]:
        """The canonically least letter in ``g`` (fewest atoms, then sorted names); the
        letter order of ``prefc.logic.alphabet``. ``g`` must not be false."""
        got = self._least(g)
        assert got is not None, "min_letter of the false guard"
        n = len(self._names)
        return tuple(a for i, a in enumerate(self._names) if got[1] >> (n - 1 - i) & 1)

    def letter_key(self, g: Guard) -> tuple[int, int]:
        """Sort key of a guard: its least letter in the canonical letter order, as (size,
        -mask), the mask giving the least name the highest bit. Letters of one size compare
        as their masks do backwards: the first difference of the sorted name tuples is the
        least name in one letter and not in the other."""
        got = self._least(g)
        assert got is not None, "letter_key of the false guard"
        return (got[0], -got[1])

    def letter_keys(self, guards: Iterable[Guard]) -> list[tuple[int, int]]:
        """``letter_key`` of each guard (none false), in one pass over the memo."""
        memo = self._min_letter
        if self._bit is None or len(memo) > _MAX_MEMO:
            self._rank_names()
        bit = self._bit
        assert bit is not None
        out = []
        for g in guards:
            hit = memo.get(int(g))
            got = hit[1] if hit is not None else self._least_node(g, memo, bit)
            out.append((got[0], -got[1]))
        return out

    def _least(self, g: Guard) -> tuple[int, int] | None:
        """(size, mask) of the least letter in ``g``, None for false; memoised per node
        across calls (the memo keeps its nodes referenced, so their keys stay theirs)."""
        memo = self._min_letter
        if self._bit is None or len(memo) > _MAX_MEMO:
            self._rank_names()
        bit = self._bit
        assert bit is not None
        hit = memo.get(int(g))
        if hit is not None:
            return hit[1]
        return self._least_node(g, memo, bit)

    def _least_node(self, h: Guard, memo: dict, bit: dict[str, int]) -> tuple[int, int] | None:
        """The recursion of ``_least`` (as deep as the guard has variables)."""
        low, high = h.low, h.high
        if h.negated:  # complemented edge: the cofactors of the complement
            low, high = ~low, ~high
        lo = memo.get(int(low))
        lo = lo[1] if lo is not None else self._least_node(low, memo, bit)
        hi = memo.get(int(high))
        hi = hi[1] if hi is not None else self._least_node(high, memo, bit)
        best = lo
        if hi is not None:  # the name is on no other branch of the path
            size, mask = hi[0] + 1, hi[1] | bit[h.var]
            if best is None or size < best[0] or (size == best[0] and mask > best[1]):
                best = (size, mask)
        memo[int(h)] = (h, best)
        return best

    def conjoin_disjoint(self, g: Guard, h: Guard) -> Guard:
        """``g & h`` for guards over disjoint atoms: its least letter is the union of
        theirs, remembered without a walk over the conjunction."""
        gh = g & h
        a, b = self._least(g), self._least(h)
        if a is not None and b is not None:
            self._min_letter.setdefault(int(gh), (gh, (a[0] + b[0], a[1] | b[1])))
        return gh

    def disjoin(self, g: Guard, h: Guard) -> Guard:
        """``g | h``; its least letter, the lesser of theirs, remembered if both are."""
        gh = g | h
        memo = self._min_letter
        k = int(gh)
        if self._bit is not None and k not in memo:
            a, b = memo.get(int(g)), memo.get(int(h))
            if a is not None and b is not None:
                x, y = a[1], b[1]
                memo[k] = (gh, y if x is None or (y is not None and (y[0], -y[1]) < (x[0], -x[1]))
                           else x)
        return gh

    def _rank_names(self) -> None:
        """Bits of the declared names, the least name highest; a fresh least-letter memo."""
        self._names = sorted(self.bdd.vars)
        n = len(self._names)
        self._bit = {a: 1 << (n - 1 - i) for i, a in enumerate(self._names)}
        self._min_letter.clear()
        self._min_letter[int(self.true)] = (self.true, (0, 0))
        self._min_letter[int(self.false)] = (self.false, None)

    def evaluate(self, g: Guard, letters: Sequence[Letter]) -> np.ndarray:
        """Bool per letter: whether the letter satisfies ``g`` (vectorised over letters)."""
        names = sorted(self.support(g))
        col = {a: i for i, a in enumerate(names)}
        bits = np.array([[a in x for a in names] for x in letters], dtype=bool)
        bits = bits.reshape(len(letters), len(names))
        return self.evaluate_bits(g, bits, col)

    def evaluate_bits(self, g: Guard, bits: np.ndarray, col: dict[str, int]) -> np.ndarray:
        """Like ``evaluate`` with letters given as a bool matrix, columns named by ``col``."""
        memo: dict[int, np.ndarray] = {}

        def val(h: Guard) -> np.ndarray:
            k = int(h)
            got = memo.get(k)
            if got is None:
                if h == self.true:
                    got = np.ones(bits.shape[0], dtype=bool)
                elif h == self.false:
                    got = np.zeros(bits.shape[0], dtype=bool)
                else:
                    name, low, high = self._branches(h)
                    got = np.where(bits[:, col[name]], val(high), val(low))
                memo[k] = got
            return got

        return val(g)

    def support(self, g: Guard) -> set[str]:
        return set(self.bdd.support(g))

    def cubes(self, g: Guard) -> list[dict[str, bool]]:
        """Disjoint cubes (paths to true) whose union is ``g``."""
        out: list[dict[str, bool]] = []

        def walk(h: Guard, path: dict[str, bool]) -> None:
            if h == self.false:
                return
            if h == self.true:
                out.append(dict(path))
                return
            name, low, high = self._branches(h)
            path[name] = False
            walk(low, path)
            path[name] = True
            walk(high, path)
            del path[name]

        walk(g, {})
        return out

    def text(self, g: Guard) -> str:
        """A readable propositional formula: ``true``, ``false`` or a disjunction of cubes
        (``a & !b | c``), literals in name order, cubes in canonical order."""
        if g == self.true:
            return "true"
        if g == self.false:
            return "false"
        terms = []
        for c in self.cubes(g):
            lits = [a if c[a] else "!" + a for a in sorted(c)]
            terms.append((len(lits), [x.lstrip("!") for x in lits], " & ".join(lits)))
        terms.sort()
        return " | ".join(t[2] for t in terms)


class _QuietManager(dd.bdd.BDD):
    """The low-level manager at interpreter exit: guards may still be referenced then (in
    caches, in DFAs the caller kept), which ``dd`` would report as an error on deletion."""

    def __del__(self) -> None:
        pass


def release(bdd: Any) -> None:
    """Let a scratch manager be freed by reference counting alone: ``dd.autoref`` would
    otherwise run a full garbage collection (and check for live nodes) when it is deleted
    (CUDD managers need nothing)."""
    if isinstance(bdd, dd.autoref.BDD):
        bdd.true.manager.__class__ = _QuietManager


SPACE = GuardSpace()
