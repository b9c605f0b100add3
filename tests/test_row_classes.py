"""Row classes of a CSR matrix (rows with exactly equal stored entries share a class): the
hashed grouping equals the definition, ids are numbered by first row, and a hash collision
falls back to the exact records rather than merging different rows."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from prefc.planning import plan


@st.composite
def matrices(draw) -> sp.csr_matrix:
    m = draw(st.integers(1, 5))
    pool = draw(st.lists(st.lists(st.sampled_from([0.0, 0.5, 0.25, 1.0]), min_size=m,
                                  max_size=m), min_size=1, max_size=5))
    picks = draw(st.lists(st.integers(0, len(pool) - 1), max_size=30))
    T = sp.csr_matrix(np.array([pool[i] for i in picks]).reshape(len(picks), m))
    T.sort_indices()
    return T


def by_definition(T: sp.csr_matrix) -> list[int]:
    seen: dict[tuple, int] = {}
    out = []
    for i in range(T.shape[0]):
        a, b = T.indptr[i], T.indptr[i + 1]
        key = (tuple(T.indices[a:b]), tuple(T.data[a:b]))
        out.append(seen.setdefault(key, len(seen)))
    return out


@settings(max_examples=200, deadline=None)
@given(matrices())
def test_row_classes_follow_the_definition(T: sp.csr_matrix) -> None:
    assert plan.row_classes(T).tolist() == by_definition(T)
    assert plan._exact_row_classes(T).tolist() == by_definition(T)


def test_a_hash_collision_never_merges_different_rows(monkeypatch: pytest.MonkeyPatch) -> None:
    T = sp.csr_matrix(np.array([[0.5, 0.5], [1.0, 0.0], [0.5, 0.5], [0.0, 0.0]]))
    monkeypatch.setattr(plan, "_row_hashes", lambda T: np.zeros(T.shape[0], dtype=np.uint64))
    assert plan.row_classes(T).tolist() == [0, 1, 0, 2]
