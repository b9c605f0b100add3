"""Weight vectors of the weighted sums: drawn, checked and normalised; and the threads that
solve independent chunks of them."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

import numpy as np

from prefc.base.diagnostics import Diagnostic, PrefcError


def _bad(code: str, message: str, help: str | None = None) -> PrefcError:
    return PrefcError([Diagnostic.error(code, message, help=help)])


def random_weights(k: int, m: int, seed: int = 0) -> np.ndarray:
    """``m`` weight vectors drawn uniformly from the (k-1)-simplex, shape (m, k)."""
    rng = np.random.default_rng(seed)
    return rng.dirichlet(np.ones(k), size=m)


def default_workers() -> int:
    """Threads for independent weight chunks: the cores this process may use, at most 4."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(4, cores))


@contextmanager
def pool(workers: int | None, tasks: int) -> Iterator[Callable]:
    """``map`` over a thread pool of ``workers`` (in order), or the plain one for one worker."""
    n = min(default_workers() if workers is None else max(1, workers), tasks)
    if n <= 1:
        yield map
        return
    pool = ThreadPoolExecutor(n, thread_name_prefix="prefc-weights")
    try:
        yield pool.map
    finally:  # on an interrupt: drop the chunks not started, finish the running ones
        pool.shutdown(wait=True, cancel_futures=True)


def check_weights(weights: np.ndarray, k: int) -> np.ndarray:
    """The weight vectors as rows; E0601 for a wrong length, a negative or non-finite
    entry, or an all-zero vector."""
    w = np.atleast_2d(np.asarray(weights, dtype=np.float64))
    objectives = "see `prefc compile --emit objectives` for the objectives of this order"
    if w.ndim != 2 or w.shape[1] != k:
        raise _bad("E0601", f"each weight vector needs {k} entries (one per objective), "
                            f"got {w.shape[-1] if w.ndim == 2 else tuple(w.shape)}",
                   help=objectives)
    bad_entry = ~np.isfinite(w).all(axis=1) | (w < 0).any(axis=1)
    bad = np.flatnonzero(bad_entry | ~w.any(axis=1))
    if bad.size:  # the first offending vector, as it was given
        i = int(bad[0])
        text = ",".join(f"{x:g}" for x in w[i])
        if bad_entry[i]:
            raise _bad("E0601", f"weight vector {i + 1} ({text}) has a negative or "
                                "non-finite entry", help="weights are finite and >= 0")
        raise _bad("E0601", f"weight vector {i + 1} ({text}) is all zeros",
                   help="give some objective a positive weight")
    return w


def normalise(weights: np.ndarray) -> np.ndarray:
    """Each row scaled to sum 1 (by its largest entry first, so huge weights do not
    overflow); rows that already sum to 1 within 1e-12 are kept exactly as given."""
    w = np.asarray(weights, dtype=np.float64)
    with np.errstate(over="ignore"):
        total = w.sum(axis=1, keepdims=True)
    scaled = np.where(np.isfinite(total), w, w / w.max(axis=1, keepdims=True))
    total = scaled.sum(axis=1, keepdims=True)
    return np.where(np.abs(total - 1.0) <= 1e-12, w, scaled / total)
