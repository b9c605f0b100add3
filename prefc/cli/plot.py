"""Pictures of a Pareto front (``prefc solve --front --plot front.png|svg``).

Panels: every pair of objectives (the vertices projected, with the pair's own upper-right
boundary), a 3-D view of the first three objectives (the front's triangles between vertices),
and the paper's Figure-style slice: the best trade-offs between Z2 and Z3 among the policies
with P(Z1) ≈ c (traced exactly by small LPs over mixtures of the vertices; the vertices
within ``band`` of c are marked). matplotlib is imported lazily with the Agg backend.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
from scipy.optimize import linprog

from prefc.base import files
from prefc.planning.front import Front, corner_points


def upper_right_2d(points: np.ndarray) -> np.ndarray:
    """The vertices of the upper-right boundary of conv(points) in 2-D, by increasing x:
    the upper hull (monotone chain) from the highest point to the rightmost one, exactly."""
    pts = np.unique(np.asarray(points, dtype=float), axis=0)  # sorted by x, then y
    if pts.shape[0] <= 1:
        return pts
    top = pts[np.lexsort((-pts[:, 0], -pts[:, 1]))[0]]  # max y, then max x
    right = pts[np.lexsort((-pts[:, 1], -pts[:, 0]))[0]]  # max x, then max y
    chain: list[np.ndarray] = []
    for p in pts[(pts[:, 0] >= top[0])]:
        if p[0] == top[0] and p[1] != top[1]:
            continue  # below the top point on its vertical: not on the boundary
        while len(chain) >= 2:
            (ax, ay), (bx, by) = chain[-2], chain[-1]
            if (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax) >= 0:  # not a right turn
                chain.pop()
            else:
                break
        chain.append(p)
        if p[0] == right[0] and p[1] == right[1]:
            break
    return np.array(chain)


def under_boundary(points: np.ndarray, boundary: np.ndarray, atol: float = 1e-12) -> bool:
    """Whether every point lies on or under the piecewise-linear upper-right boundary."""
    bx, by = boundary[:, 0], boundary[:, 1]
    for x, y in np.asarray(points, dtype=float):
        if x > bx[-1] + atol or y > by[0] + atol:
            return False
        if x <= bx[0]:
            continue  # left of the top point: bounded by its height
        if y > np.interp(x, bx, by) + atol:
            return False
    return True


def slice_front(front: Front, c: float, axes: tuple[int, int] = (1, 2), fixed: int = 0,
                n_dirs: int = 90) -> np.ndarray:
    """The upper-right boundary (in objectives ``axes``) of the achievable vectors with
    Z_fixed ≥ c: support points of mixtures of the front's vertices, by HiGHS."""
    V = front.values
    u = V.shape[0]
    pts = []
    for th in np.linspace(0.0, math.pi / 2, n_dirs):
        w = np.zeros(front.k)
        w[axes[0]], w[axes[1]] = math.cos(th), math.sin(th)
        res = linprog(-(V @ w), A_ub=-V[:, fixed][None, :], b_ub=[-c],
                      A_eq=np.ones((1, u)), b_eq=[1.0], bounds=(0, None), method="highs")
        if res.status == 0:
            pts.append(res.x @ V[:, list(axes)])
    if not pts:
        return np.zeros((0, 2))
    return upper_right_2d(np.asarray(pts))


def front_triangles(front: Front) -> tuple[list[np.ndarray], np.ndarray]:
    """Triangles of the 3-D front (first three objectives) whose corners are all vertices,
    and their outward unit normals (t × 3)."""
    from scipy.spatial import ConvexHull, QhullError

    V = np.unique(front.values[:, :3], axis=0)
    none = ([], np.zeros((0, 3)))
    if V.shape[0] < 3:
        return none
    lo = V.min(axis=0) - 1.0
    pts = corner_points(V, lo)
    try:
        hull = ConvexHull(pts)
    except QhullError:
        return none
    real = (pts > lo).all(axis=1)
    keep = [t for t, (simplex, eq) in enumerate(zip(hull.simplices, hull.equations,
                                                    strict=True))
            if real[simplex].all() and (eq[:3] >= -1e-9).all()]
    return [pts[hull.simplices[t]] for t in keep], hull.equations[keep, :3]


def facing_view(triangles: list[np.ndarray], normals: np.ndarray,
                ranges: np.ndarray) -> tuple[float, float]:
    """Elevation and azimuth (degrees) of a 3-D view that looks at the front face on: along
    the area-weighted mean of its normals in the axes' scaled box (a front that is a thin
    sliver is otherwise often seen edge on)."""
    if not triangles:
        return 30.0, -60.0  # matplotlib's default
    T = np.asarray(triangles)
    area = np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
    n = (area[:, None] * normals).sum(axis=0) * np.maximum(ranges, 1e-12)
    n /= np.linalg.norm(n) or 1.0
    return (math.degrees(math.asin(float(np.clip(n[2], -1.0, 1.0)))),
            math.degrees(math.atan2(float(n[1]), float(n[0]))))


def plot_front(front: Front, path: str | Path, names: list[str] | None = None, *,
               slice_value: float | None = None, band: float = 0.002,
               title: str | None = None) -> Path:
    """Draw the front into ``path`` (format from its suffix: png, svg, pdf)."""
    import matplotlib

    matplotlib.use("Agg")
    matplotlib.rcParams["svg.fonttype"] = "none"  # SVG text stays text (searchable)
    import matplotlib.pyplot as plt

    k = front.k
    names = names or [f"Z{i + 1}" for i in range(k)]
    V = front.values
    pairs = list(itertools.combinations(range(k), 2))
    extra = 2 if k >= 3 else 0
    n_panels = max(len(pairs), 1) + extra
    cols = min(3, n_panels)
    rows = math.ceil(n_panels / cols)
    fig = plt.figure(figsize=(4.6 * cols, 4.2 * rows))
    panel = 1
    if k == 1:
        ax = fig.add_subplot(rows, cols, panel)
        ax.axvline(float(V[0, 0]), color="C0")
        ax.set_xlabel(names[0])
        ax.set_title("the single objective's optimum")
    for i, j in pairs:
        ax = fig.add_subplot(rows, cols, panel)
        panel += 1
        ax.scatter(V[:, i], V[:, j], s=8, alpha=0.5, label="vertices (deterministic)")
        b = upper_right_2d(V[:, [i, j]])
        ax.plot(b[:, 0], b[:, 1], "-o", ms=2.5, color="C3", lw=1.2,
                label="front (projection)")  # the markers show a front of one point
        ax.set_xlabel(names[i])
        ax.set_ylabel(names[j])
        ax.grid(alpha=0.3)
    if pairs:
        fig.axes[0].legend(fontsize=7, loc="lower left")
    if k >= 3:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        ax3 = fig.add_subplot(rows, cols, panel, projection="3d")
        panel += 1
        tris, normals = front_triangles(front)
        if tris:
            ax3.add_collection3d(Poly3DCollection(tris, alpha=0.35, facecolor="C0",
                                                  edgecolor="C0", linewidths=0.2))
        ax3.scatter(V[:, 0], V[:, 1], V[:, 2], s=4, color="C3")
        spans = []
        for setter, col in ((ax3.set_xlim, 0), (ax3.set_ylim, 1), (ax3.set_zlim, 2)):
            lo, hi = float(V[:, col].min()), float(V[:, col].max())
            pad = max(1e-3, 0.05 * (hi - lo))
            setter(lo - pad, hi + pad)
            spans.append(hi - lo + 2 * pad)
        elev, azim = facing_view(tris, normals, np.array(spans))
        ax3.view_init(elev=elev, azim=azim)
        ax3.set_xlabel(names[0])
        ax3.set_ylabel(names[1])
        ax3.set_zlabel(names[2])
        ax3.set_title("front (3-D view, face on)")
        c = float(slice_value) if slice_value is not None else 0.99 * float(V[:, 0].max())
        ax = fig.add_subplot(rows, cols, panel)
        s = slice_front(front, c)
        if s.size:
            ax.plot(s[:, 0], s[:, 1], "-o", ms=3, color="C3",
                    label=f"best trade-offs with {names[0]} ≥ {c:.4g} (randomized)")
        near = np.abs(V[:, 0] - c) <= band
        ax.scatter(V[near, 1], V[near, 2], s=14, color="C0",
                   label=f"vertices with |{names[0]} − {c:.4g}| ≤ {band:g}")
        ax.set_xlabel(names[1])
        ax.set_ylabel(names[2])
        ax.set_title(f"slice {names[0]} ≈ {c:.4g}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    fig.suptitle(title or f"Pareto front: {front.n_vertices} vertices, gap {front.gap:.2g}")
    fig.tight_layout()
    out = Path(path)
    with files.replacing(out) as tmp:
        fig.savefig(tmp, dpi=130)
    plt.close(fig)
    return out
