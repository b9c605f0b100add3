"""The exact Pareto front of the MOMDP (DESIGN.md §6: "The whole Pareto front").

Under randomized memoryless policies the achievable value vectors form a convex polytope P whose
vertices are values of deterministic policies. We compute the *downward closure* D of P inside
the box v ≥ lo (lo strictly below every achievable vector): its facets are the floor facets
v_i ≥ lo_i and the *front facets*, whose outward normals are non-negative. The upper-right
boundary of D is the Pareto front.

Inner approximation: the convex hull (Qhull, scipy.spatial.ConvexHull) of the vertices found so
far together with their "dominated corner" projections (v with any subset of coordinates set to
lo) — always full-dimensional, even for one vertex or a lower-dimensional front; only the
projections that can be vertices go to Qhull (:func:`floor_points`). Each round solves the
weighted sum in the direction of every uncertified front facet's normal (one batched call of
prefc.planning.weighted.sweep, which makes and evaluates policies only for the normals whose
optimum lies beyond their facet; a zero entry is replaced by an equivalent strictly positive
weight where an affine relation between the objectives allows, else refined
lexicographically, so every vertex is Pareto optimal). A facet is certified when that optimum
does not exceed its offset by more than ``tol`` — or when the outer approximation (the
halfspaces w·v ≤ optimum(w) of every weight solved so far, intersected by Qhull) already
rises at most that far above it, which needs no solve. When all are, inner = outer
approximation and the front is exact. With ``epsilon`` the loop stops once every front facet
is within ``epsilon`` of its optimum; ``gap`` is the final
max over facets of optimum − offset (0 up to ``tol`` when exact).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

from prefc.base.diagnostics import Diagnostic, PrefcError
from prefc.planning.plan import Plan, make_plan
from prefc.planning.product import ProductMDP
from prefc.planning.reduce import Reduction, reduce_determined
from prefc.planning.repeated import WithoutRepeats, drop_repeated_choices
from prefc.planning.weighted import Sweep, sweep

TOL = 1e-9  # default certification tolerance on optimum − offset
MAX_DIM = 8  # Qhull and the 2^k corner projections get expensive beyond this
NEG = 1e-7  # a normal entry above −NEG counts as non-negative (then clipped to 0)
ActionMap = Callable[[np.ndarray], np.ndarray]  # blocks of local actions, mapped
DIGITS = 12  # rounding of normals used as cache keys and for merging coplanar simplices


@dataclass
class Front:
    """Vertices (deterministic policies) and front facets of the Pareto front."""

    objectives: list[frozenset[int]]
    values: np.ndarray  # (u, k) vertex value vectors, sorted lexicographically (descending)
    outcomes: np.ndarray  # (u, n_nodes) P(ending in node j) per vertex
    actions: np.ndarray  # (u, n_states) local action per state (-1 terminal/unreached)
    weights: np.ndarray  # (u, k) strictly positive weights each vertex policy is optimal for
    normals: np.ndarray  # (f, k) unit, non-negative outward normals of the front facets
    offsets: np.ndarray  # (f,) normal·v ≤ offset for every achievable v
    gap: float  # max over facets of (weighted-sum optimum − offset); ≤ tol when exact
    exact: bool
    tol: float
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def n_vertices(self) -> int:
        return int(self.values.shape[0])

    @property
    def k(self) -> int:
        return len(self.objectives)

    def policy_rows(self, product: ProductMDP, i: int) -> np.ndarray:
        """Vertex i's deterministic policy as product choice rows (-1 where undefined)."""
        a = self.actions[i].astype(np.int64)
        return np.where(a >= 0, product.row_starts[:-1] + a, -1)

    def contains(self, v: np.ndarray, atol: float = 1e-9) -> bool:
        """Is ``v`` weakly dominated by the inner approximation (every facet: n·v ≤ offset)?"""
        v = np.asarray(v, dtype=float)
        return bool((self.normals @ v <= self.offsets + atol).all())

    def distance_outside(self, v: np.ndarray) -> float:
        """max over facets of n·v − offset (≤ 0: v is achievable, given the front is exact)."""
        return float(np.max(self.normals @ np.asarray(v, dtype=float) - self.offsets))

    def document(self, digits: int = 6) -> dict[str, Any]:
        """The JSON field ``"front"`` (values in objective order, outcomes by node id)."""

        def r(x: float) -> float:
            return round(float(x), digits)

        verts = [{"values": [r(x) for x in self.values[i]],
                  "outcomes": {str(j): r(p) for j, p in enumerate(self.outcomes[i])},
                  "weights": [r(w) for w in self.weights[i]]}
                 for i in range(self.n_vertices)]
        facets = [{"normal": [r(x) for x in n], "offset": r(b)}
                  for n, b in zip(self.normals, self.offsets, strict=True)]
        return {"vertices": verts, "facets": facets, "gap": float(f"{self.gap:.3g}"),
                "exact": self.exact, "tolerance": self.tol}


def _bad(message: str) -> PrefcError:
    return PrefcError([Diagnostic.error("E0601", message)])


def corner_points(points: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """``points`` and every projection of them onto the floors v_S = lo_S (S ⊆ coordinates)."""
    k = points.shape[1]
    masks = np.array(list(itertools.product((False, True), repeat=k)), dtype=bool)  # (2^k, k)
    out = np.where(masks[:, None, :], lo[None, None, :], points[None, :, :]).reshape(-1, k)
    return np.unique(out, axis=0)


@dataclass
class Hull:
    """The inner approximation's front facets (unit normals ≥ 0, offsets) and its vertices."""

    normals: np.ndarray
    offsets: np.ndarray
    vertex_mask: np.ndarray  # over the input points: is an extreme point of D


def _qhull(pts: np.ndarray) -> ConvexHull:
    try:
        return ConvexHull(pts)
    except QhullError:  # precision trouble: let Qhull merge harder
        return ConvexHull(pts, qhull_options="Qx C-0")


def _with_floors(points: np.ndarray, lo: np.ndarray, coords: tuple[int, ...],
                 vertex: dict[tuple[int, ...], np.ndarray]) -> np.ndarray:
    """In the coordinates ``coords``: the points, their projections p_S onto the floors
    whose other coordinates T make a vertex of T's downward closure (``vertex[T]``), and
    the corner lo."""
    blocks = [points[:, list(coords)]]
    for size in range(1, len(coords)):
        for T in itertools.combinations(coords, size):
            p = np.tile(lo[list(coords)], (int(vertex[T].sum()), 1))
            p[:, [coords.index(t) for t in T]] = points[vertex[T]][:, list(T)]
            blocks.append(p)
    blocks.append(lo[list(coords)][None, :])
    return np.vstack(blocks)


def floor_points(points: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """The points and those of their floor projections that can be vertices of D.

    D's face on the floors v_S = lo_S is lo_S × D_T (T: the other coordinates, D_T the
    downward closure of the points' projections onto T), so a projection p_S is a vertex
    of D only when p_T is a vertex of D_T — decided by a hull in |T| dimensions, smallest
    T first. The same hull as with every corner projection (:func:`corner_points`), from
    far fewer points: on the garden's strong front, a seventh."""
    n, k = points.shape
    vertex: dict[tuple[int, ...], np.ndarray] = {}
    for size in range(1, k):
        for T in itertools.combinations(range(k), size):
            if size == 1:
                vertex[T] = points[:, T[0]] == points[:, T[0]].max()
                continue
            try:
                ids = _qhull(_with_floors(points, lo, T, vertex)).vertices
            except QhullError:  # keep them all: more points never change the hull
                ids = np.arange(n)
            vertex[T] = np.zeros(n, dtype=bool)
            vertex[T][ids[ids < n]] = True
    return np.unique(_with_floors(points, lo, tuple(range(k)), vertex), axis=0)


def inner_hull(points: np.ndarray, lo: np.ndarray) -> Hull:
    """Front facets of conv(points ∪ corner projections); points need k ≥ 2 columns."""
    pts = floor_points(points, lo)
    hull = _qhull(pts)
    eq = hull.equations
    n = eq[:, :-1]
    front = np.flatnonzero((n >= -NEG).all(axis=1) & (n > NEG).any(axis=1))
    n = np.clip(n[front], 0.0, None)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    n, inv = np.unique(np.round(n, DIGITS), axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    # offset of each (clipped, merged) normal: the max over the points of its facets; the
    # solver's certificate later bounds every achievable vector against exactly this offset
    on = np.einsum("fk,fjk->fj", n[inv], pts[hull.simplices[front]]).max(axis=1)
    b = np.full(n.shape[0], -np.inf)
    np.maximum.at(b, inv, on)
    # extreme points among the inputs: Qhull's hull vertices that are input points
    vert_pts = pts[hull.vertices]
    key = {tuple(p) for p in vert_pts.tolist()}
    mask = np.array([tuple(p) in key for p in points.tolist()], dtype=bool)
    return Hull(n, b, mask)


def outer_bounds(solved: list[tuple[np.ndarray, np.ndarray]], lo: np.ndarray,
                 values: np.ndarray, normals: np.ndarray, block: int = 256) -> np.ndarray:
    """max n·v over the outer approximation {v ≥ lo : w·v ≤ optimum(w) for every solved w}
    (which holds every achievable vector), for each row n of ``normals``; inf where Qhull
    cannot tell. A facet whose bound is within the threshold of its offset is certified."""
    k = normals.shape[1]
    W = np.vstack([w for w, _ in solved] + [-np.eye(k)])
    b = np.concatenate([-o for _, o in solved] + [lo])
    inside = lo + 0.5 * (values.min(axis=0) - lo)  # strictly below every found point
    if not (W @ inside + b < 0).all():
        return np.full(normals.shape[0], np.inf)
    try:
        corners = HalfspaceIntersection(np.hstack([W, b[:, None]]), inside).intersections
    except (QhullError, ValueError):
        return np.full(normals.shape[0], np.inf)
    out = np.empty(normals.shape[0])
    for i in range(0, normals.shape[0], block):
        out[i:i + block] = (normals[i:i + block] @ corners.T).max(axis=1)
    return out + 1e-12 * (1.0 + np.abs(out))  # Qhull's rounding, on the safe side


def nondominated(points: np.ndarray) -> np.ndarray:
    """Mask of the points no other point dominates (≥ everywhere, > somewhere; exact)."""
    ge = (points[None, :, :] >= points[:, None, :]).all(axis=2)  # [i, j]: j ≥ i
    gt = (points[None, :, :] > points[:, None, :]).any(axis=2)
    return ~((ge & gt).any(axis=1))


def _key(n: np.ndarray) -> bytes:
    return np.round(n, DIGITS).tobytes()


def pareto_front(product: ProductMDP, objectives: list[frozenset[int]], *,
                 epsilon: float | None = None, tol: float = TOL, plan: Plan | None = None,
                 max_rounds: int = 500, max_vertices: int = 20_000,
                 progress: Callable[[dict[str, Any]], None] | None = None) -> Front:
    """The Pareto front (exact up to ``tol``, or within ``epsilon``) of the weighted sums.

    The weighted sums run on the product without its determined states (whose value
    vector no policy changes, :mod:`prefc.planning.reduce`) and without the choices that
    repeat an earlier choice of their state (:mod:`prefc.planning.repeated`); the vertex
    policies are then mapped back, completed (first choice at the determined states) and
    evaluated on the full product for their outcomes."""
    t0 = time.perf_counter()
    if plan is None:
        plan = make_plan(product)
    fits = 2 <= len(objectives) <= MAX_DIM
    red = reduce_determined(product, plan, objectives) if fits else None
    base, base_objectives = (product, objectives) if red is None else (red.product,
                                                                       red.objectives)
    rep = drop_repeated_choices(base) if fits else None
    solved = base if rep is None else rep.product
    solve_plan = plan if solved is product else make_plan(solved)
    front = _pareto_front(solved, base_objectives, epsilon, tol, solve_plan, max_rounds,
                          max_vertices, progress, _back_to_full(rep, red))
    if rep is not None:
        front.stats["repeated_choices"] = base.n_choices - solved.n_choices
    if red is None:
        return front
    front.objectives = list(objectives)
    front.outcomes = red.full_outcomes(front.outcomes)
    front.stats.update({"reduced_states": red.product.n_states,
                        "reduced_transitions": red.product.n_transitions,
                        "total_s": time.perf_counter() - t0})
    return front


def _back_to_full(rep: WithoutRepeats | None, red: Reduction | None) -> ActionMap | None:
    """The map of blocks of the solved product's local actions to the full product's: the
    repeated choices' original rows, then the determined states' first choices."""
    if rep is None and red is None:
        return None
    maps: dict[str, ActionMap] = {}

    def back(actions: np.ndarray) -> np.ndarray:
        for name, step in (("rep", rep), ("red", red)):
            if step is not None:
                if name not in maps:  # made for the type of the first block it meets
                    maps[name] = step.action_map(actions.dtype)
                actions = maps[name](actions)
        return actions

    return back


def _pareto_front(product: ProductMDP, objectives: list[frozenset[int]],
                  epsilon: float | None, tol: float, plan: Plan | None, max_rounds: int,
                  max_vertices: int, progress: Callable[[dict[str, Any]], None] | None,
                  back: ActionMap | None = None) -> Front:
    t0 = time.perf_counter()
    k = len(objectives)
    if k == 0:
        raise _bad("there are no objectives (a single preference node?)")
    if k > MAX_DIM:
        raise _bad(f"the exact front is limited to {MAX_DIM} objectives; this order has {k}")
    if epsilon is not None and not epsilon >= 0:
        raise _bad(f"--epsilon must be a non-negative number, got {epsilon}")
    threshold = max(tol, epsilon or 0.0)
    if plan is None:
        plan = make_plan(product)
    stats: dict[str, Any] = {"rounds": 0, "weights_solved": 0, "solve_s": 0.0, "hull_s": 0.0}

    store = _Store(product)
    optimum: dict[bytes, float] = {}  # weighted-sum optimum per solved normal
    solved: list[tuple[np.ndarray, np.ndarray]] = []  # (weights, optima) of every round
    stats["outer_certified"] = 0

    def run(W: np.ndarray, offsets: np.ndarray | None, add: bool = True) -> None:
        """Solve the weight rows of W; keep each new optimum unless it is within
        ``threshold`` of the facet (offset) whose normal it was solved for. Rows that stay
        within it only need their optimum: no policy is made or evaluated for them."""
        ts = time.perf_counter()
        if not add:  # the last round only measures the gap
            off = np.full(W.shape[0], np.inf)
        else:
            off = np.full(W.shape[0], -np.inf) if offsets is None else offsets
        res = sweep(product, objectives, W, off, threshold, plan=plan,
                    check_proper=stats["rounds"] == 0)
        stats["solve_s"] += time.perf_counter() - ts
        stats["weights_solved"] += W.shape[0]
        stats["rounds"] += 1
        if not res.certified.all():
            raise PrefcError([Diagnostic.error(
                "E0606", "a weighted-sum policy could not be certified Pareto optimal")])
        opt = res.optimum.copy()
        opt[res.improving] = np.maximum(opt[res.improving],
                                        (res.weights * res.values).sum(axis=1))
        store.add(res)
        for i, w in enumerate(W):
            optimum[_key(w)] = float(opt[i])
        solved.append((W, opt))

    if k == 1:
        run(np.ones((1, 1)), None)
        v = store.values[0]
        return Front(list(objectives), store.values, store.outcomes,
                     store.actions(np.arange(store.size), back), store.weights, np.ones((1, 1)),
                     v.copy(), 0.0, True, tol,
                     {**stats, "vertices": 1, "facets": 1, "found": 1,
                      "total_s": time.perf_counter() - t0})

    W: np.ndarray = np.vstack([np.eye(k), np.full((1, k), 1.0 / k)])
    offs: np.ndarray | None = None
    lo = np.full(k, -1.0)
    add = True
    while True:
        run(W, offs, add)
        th = time.perf_counter()
        lo = np.minimum(lo, store.values.min(axis=0) - 1.0)
        hull = inner_hull(store.values, lo)  # dominated points are never vertices of D
        store.keep(hull.vertex_mask)  # a point inside the hull never becomes a vertex
        stats["hull_s"] += time.perf_counter() - th
        best = np.array([optimum.get(_key(n), np.inf) for n in hull.normals])
        todo = ~np.isfinite(best)
        upper = best.copy()  # a bound on each facet's support: its optimum, or outer bound
        if todo.any() and add:  # facets the outer approximation already certifies
            idx = np.flatnonzero(todo)
            bound = outer_bounds(solved, lo, store.values, hull.normals[idx])
            upper[idx] = np.maximum(bound, hull.offsets[idx])
            ok = bound - hull.offsets[idx] <= threshold
            best[idx[ok]] = upper[idx[ok]]
            todo[idx[ok]] = False
            stats["outer_certified"] += int(ok.sum())
        stats.setdefault("history", []).append(
            {"points": store.size, "facets": int(best.size), "unsolved": int(todo.sum()),
             "gap": float((upper - hull.offsets).max(initial=0.0)),
             "s": round(time.perf_counter() - t0, 3)})
        if progress is not None:
            progress(stats["history"][-1])
        if not todo.any() or not add:
            # every facet's normal is solved (a gap above the threshold would mean a stall:
            # the optimum was not a new point; it is reported, not hidden)
            break
        if stats["rounds"] >= max_rounds or store.size >= max_vertices:
            add = False  # one last round only to measure the gap
        W, offs = hull.normals[todo], hull.offsets[todo]
    gaps = best - hull.offsets
    gap = float(max(gaps.max(initial=0.0), 0.0))
    sel = np.lexsort(store.values.T[::-1])[::-1]
    stats.update({"vertices": int(sel.size), "facets": int(hull.normals.shape[0]),
                  "found": store.found, "total_s": time.perf_counter() - t0})
    return Front(list(objectives), store.values[sel], store.outcomes[sel],
                 store.actions(sel, back), store.weights[sel], hull.normals, hull.offsets, gap,
                 gap <= tol, tol, stats)


class _Store:
    """The points found so far with their outcomes, weights and policies (local actions).

    The policies stay in the blocks they were found in (one block per round); ``keep``
    only drops the ids of points that left the hull, and ``actions`` gathers the rows
    of the kept points once, at the end."""

    def __init__(self, product: ProductMDP) -> None:
        self.product = product
        self.values = np.zeros((0, 0))
        self.outcomes = np.zeros((0, product.n_nodes))
        counts = np.diff(product.row_starts)
        self.dtype = np.int8 if counts.max(initial=1) < 2**7 else np.int16 \
            if counts.max(initial=1) < 2**15 else np.int32
        self.blocks: list[np.ndarray] = []  # (b, n_states) local actions per round
        self.ids = np.zeros(0, dtype=np.int64)  # per kept point: its row over all blocks
        self.weights = np.zeros((0, 0))
        self.seen: set[bytes] = set()
        self.found = 0

    @property
    def size(self) -> int:
        return int(self.values.shape[0])

    def add(self, res: Sweep) -> None:
        """Add the optima of the improving rows that are new points."""
        fresh = []
        for i in range(res.values.shape[0]):
            key = np.round(res.values[i], DIGITS).tobytes()
            if key not in self.seen:
                self.seen.add(key)
                fresh.append(i)
        if not fresh:
            return
        idx = np.array(fresh)
        v = res.values[idx]
        self.values = v if self.size == 0 else np.vstack([self.values, v])
        self.outcomes = np.vstack([self.outcomes, res.outcomes[idx]])
        self.ids = np.concatenate([self.ids, self.found + np.arange(idx.size)])
        self.blocks.append(res.actions[res.policy_index[idx]].astype(self.dtype, copy=False))
        w = res.certificates[idx]
        self.weights = w if self.weights.size == 0 else np.vstack([self.weights, w])
        self.found += idx.size

    def keep(self, mask: np.ndarray) -> None:
        self.values, self.outcomes = self.values[mask], self.outcomes[mask]
        self.ids, self.weights = self.ids[mask], self.weights[mask]

    def actions(self, order: np.ndarray, back: ActionMap | None = None,
                block: int = 64) -> np.ndarray:
        """The kept points' local actions (rows in ``order``), mapped by ``back`` (to the
        full product) a block of rows at a time."""
        starts = np.cumsum([0] + [b.shape[0] for b in self.blocks])
        want = self.ids[order]
        parts = []
        for lo in range(0, max(want.size, 1), block):
            sub = want[lo:lo + block]
            rows = np.empty((sub.size, self.product.n_states), dtype=self.dtype)
            owner = np.searchsorted(starts, sub, side="right") - 1
            for j, b in enumerate(self.blocks):
                at = np.flatnonzero(owner == j)
                if at.size:
                    rows[at] = b[sub[at] - starts[j]]
            parts.append(rows if back is None else back(rows))
        return np.concatenate(parts)
