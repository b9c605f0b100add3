"""The explicit terminating MDP that every later stage reads (DESIGN.md §2, §6).

Stored as Storm stores MDPs: one sparse row per state–action choice, rows grouped by state.
State ``terminal`` is the paper's s⊥: it has no choices and the empty label (letter -1).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import scipy.sparse as sp

from prefc.base.source import Span
from prefc.logic.alphabet import Letter, letter_sort_key


class ChoiceRows:
    """Views shared by every model stored as choice rows grouped by state (MDP, product)."""

    transitions: sp.csr_matrix
    row_starts: np.ndarray

    @property
    def n_states(self) -> int:
        return int(self.row_starts.shape[0] - 1)

    @property
    def n_choices(self) -> int:
        return int(self.transitions.shape[0])

    @property
    def n_transitions(self) -> int:
        """(s, a, s') triples with positive probability (successors of a choice merged)."""
        return int(self.transitions.nnz)

    def choice_state(self) -> np.ndarray:
        """The state of every choice row (int64, length n_choices)."""
        return np.repeat(np.arange(self.n_states, dtype=np.int64), np.diff(self.row_starts))


class LazyValuations:
    """The ``valuations`` field: an array, or a function giving it, called on first access
    (a PRISM-size model's valuations cost a pass over every state and variable, and most
    uses of the MDP never read them)."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.slot = "_" + name

    def __get__(self, obj: object, owner: type | None = None) -> np.ndarray | None:
        if obj is None:
            return None  # the field's default
        got = obj.__dict__[self.slot]
        if callable(got):
            got = obj.__dict__[self.slot] = got()
        return got

    def __set__(self, obj: object, value: np.ndarray | Callable[[], np.ndarray] | None
                ) -> None:
        obj.__dict__[self.slot] = value


@dataclass
class ExplicitMDP(ChoiceRows):
    transitions: sp.csr_matrix  # (n_choices, n_states) probabilities; row r is one choice
    row_starts: np.ndarray  # int64 (n_states + 1,): choices of s are rows row_starts[s]:[s+1]
    choice_actions: np.ndarray  # int32 (n_choices,): index into action_names
    action_names: tuple[str, ...]
    initial: int
    terminal: int  # s⊥
    letters: np.ndarray  # int32 (n_states,): index into alphabet; -1 for s⊥
    alphabet: tuple[Letter, ...]  # the letters reachable states produce, canonical order
    atoms: tuple[str, ...]  # the props, sorted
    variables: tuple[str, ...] = ()  # names of the state variables (valuation columns)
    # int64 (n_states, n_vars); s⊥'s row is all -1 (given as an array or a function of none)
    valuations: LazyValuations = LazyValuations()
    origin: Span | None = None  # the mdp block, for late diagnostics
    exact_probabilities: dict[int, str] = field(default_factory=dict)  # optional exact texts
    # Added by the MDP compiler (all optional): the type of each variable ("int" | "bool"),
    # the names of explicit-form states, and every probability exactly as
    # probability_numerators[i] / probability_denominator (denominator 0: not known exactly).
    # exact_probabilities holds the entries of transitions.data whose shortest float text
    # (repr) is not exact, e.g. {17: "1/15"}; every other entry's repr is exact.
    variable_types: tuple[str, ...] = ()
    state_names: tuple[str, ...] = ()
    probability_numerators: np.ndarray | None = None  # int64, parallel to transitions.data
    probability_denominator: int = 0

    def describe_state(self, s: int) -> str:
        """A state valuation in source terms, e.g. ``(x=1, y=0)``; ``s⊥`` for the terminal."""
        if s == self.terminal:
            return "s⊥"
        if self.state_names:
            return self.state_names[s]
        if self.valuations is None or not self.variables:
            return f"s{s}"
        types = self.variable_types or ("int",) * len(self.variables)
        vals = ", ".join(
            f"{v}={('true' if x else 'false') if t == 'bool' else int(x)}"
            for v, t, x in zip(self.variables, types, self.valuations[s], strict=True)
        )
        return f"({vals})"

    def probability_text(self, i: int) -> str:
        """The exact text of ``transitions.data[i]``: ``"1/15"`` or a decimal like ``"0.07"``."""
        text = self.exact_probabilities.get(i)
        return text if text is not None else repr(float(self.transitions.data[i]))


def exact_texts(num: np.ndarray | None, den: int) -> dict[int, str]:
    """Entries whose shortest float text is not their exact value -> "n/d"."""
    if num is None or not len(num):
        return {}
    hi = int(num.max())
    # numerators in a short range (as are most: 0 <= num <= den): counted, not sorted
    small = int(num.min()) >= 0 and hi <= max(1 << 16, len(num) // 4)
    if small:
        uniq = np.flatnonzero(np.bincount(num, minlength=hi + 1))
    else:
        uniq, inv = np.unique(num, return_inverse=True)
    inexact = np.zeros(len(uniq), dtype=bool)
    texts = []
    for i, u in enumerate(uniq.tolist()):
        f = Fraction(u, den)
        texts.append(f"{f.numerator}/{f.denominator}" if f.denominator != 1 else str(f.numerator))
        inexact[i] = Fraction(repr(float(f))) != f
    if not inexact.any():
        return {}
    if small:
        slot = np.zeros(hi + 1, dtype=np.int64)
        slot[uniq] = np.arange(len(uniq))
        inv = slot[num]
    where = np.flatnonzero(inexact[inv])
    text_arr = np.asarray(texts, dtype=object)
    return dict(zip(where.tolist(), text_arr[inv[where]].tolist(), strict=True))


def letters_from_truth(
    truth: np.ndarray, atoms: Sequence[str], terminal: int
) -> tuple[np.ndarray, tuple[Letter, ...]]:
    """Letter ids per state from a (n_states, n_atoms) truth matrix (row ``terminal`` ignored)."""
    n = truth.shape[0]
    letters = np.full(n, -1, dtype=np.int32)
    keep = np.ones(n, dtype=bool)
    keep[terminal] = False
    if not keep.any():
        return letters, ()
    kept = truth[keep]
    if 0 < kept.shape[1] <= 62:  # rows as bit patterns (atom 0 the highest bit): one int sort
        weights = np.left_shift(1, np.arange(kept.shape[1] - 1, -1, -1, dtype=np.int64))
        packed, inv = np.unique(kept.astype(np.int64) @ weights, return_inverse=True)
        rows = (packed[:, None] & weights[None, :]) != 0
    else:
        rows, inv = np.unique(kept, axis=0, return_inverse=True)
    sets = [frozenset(a for a, t in zip(atoms, row, strict=True) if t) for row in rows]
    order = sorted(range(len(sets)), key=lambda i: letter_sort_key(sets[i]))
    rank = np.empty(len(sets), dtype=np.int32)
    rank[order] = np.arange(len(sets), dtype=np.int32)
    letters[keep] = rank[np.asarray(inv).reshape(-1)]
    return letters, tuple(sets[i] for i in order)
