"""The scaling suite: garden-like models from 10^4 to 10^7 product transitions, prefc and Storm.

For each member of the family (benchmarks/garden_family.py: grid, battery, birds, slip), in
one run, each tool in a fresh child process (so peak memory is its own):

* prefc: build (compile_source: parse, check, PDFA, MDP), product, 1,000 weighted sums
  (plan + solve), front at epsilon 1e-3; wall time, CPU time and peak RSS per stage (VmHWM,
  reset per stage) — on a shared machine the CPU time is the steadier number;
* Storm sparse on the DRN route (prefc's product) and on the PRISM route (modules + PDFA
  module, built by Storm): build, one weighted sum, Pareto query at precision 1e-2;
* Storm's symbolic engines (dd, hybrid) on the PRISM export: build, Pmax of Z1 and one weighted
  sum (the reachability reward of the export's reward structure w1, as
  ``--backend storm --storm-engine dd|hybrid --values`` asks it), checked against prefc's;
* the growth exponent of every column (least-squares slope of log time on log transitions).

    python benchmarks/bench_scale.py [--sizes 0,1,2] [--max-transitions 2e7]
                                     [--weights 1000] [--storm-timeout 600] [--no-storm]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from garden_family import Garden  # noqa: E402

SIZES = [  # product transitions, roughly: 1e4 .. 2e7 (index 7: 1.02e7)
    Garden(3, 3, 4), Garden(3, 3, 6), Garden(4, 4, 10), Garden(5, 4, 12),
    Garden(5, 4, 12, slip=True), Garden(6, 5, 14, slip=True), Garden(4, 4, 10, birds=2),
    Garden(5, 4, 12, birds=2),
]
EPSILON = 1e-3
STORM_PRECISION = 1e-2


def _rss_reset() -> None:
    with contextlib.suppress(OSError):
        Path("/proc/self/clear_refs").write_text("5")


def _rss_peak() -> int:
    """Peak resident set size (bytes) since the last reset."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
    return 0


def _stage(out: dict, name: str, fn, *, tolerant: bool = False):
    _rss_reset()
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        result = fn()
    except Exception as exc:  # a Storm stage that fails: recorded, the others still run
        if not tolerant:
            raise
        out[name] = {"error": (str(exc).splitlines() or ["failed"])[0][:100]}
        return None
    out[name] = {"s": time.perf_counter() - t0, "cpu": time.process_time() - c0,
                 "peak": _rss_peak()}
    return result


def prefc_child(index: int, weights: int, tmp: str) -> dict:
    import numpy as np

    from prefc.base.source import SourceFile
    from prefc.compiler import compile_source
    from prefc.export.drn import product_to_drn
    from prefc.export.prism import prism_model
    from prefc.planning.front import pareto_front
    from prefc.planning.momdp import MOMDP
    from prefc.planning.objectives import membership, objective_sets
    from prefc.planning.plan import make_plan
    from prefc.planning.product import build_product
    from prefc.planning.weighted import solve
    from prefc.planning.weights import random_weights

    g = SIZES[index]
    out: dict = {}
    compiled = _stage(out, "build", lambda: compile_source(SourceFile(f"{g.name}.pref",
                                                                      g.source())))
    product = _stage(out, "product", lambda: build_product(compiled.mdp, compiled.pdfa))
    objectives = objective_sets(product.n_nodes, product.node_edges, "weak")
    W = random_weights(len(objectives), weights, seed=0)

    def sums():
        plan = make_plan(product)
        return plan, solve(product, objectives, W, plan=plan)

    plan, res = _stage(out, "weighted", sums)
    front = _stage(out, "front", lambda: pareto_front(product, objectives, plan=plan,
                                                       epsilon=EPSILON))
    out.update({"mdp_states": compiled.mdp.n_states, "mdp_transitions":
                compiled.mdp.n_transitions, "states": product.n_states,
                "transitions": product.n_transitions, "k": len(objectives),
                "vertices": front.n_vertices, "gap": front.gap,
                "optimum0": float(res.optimum[0]), "weights": weights})
    t0 = time.perf_counter()
    momdp = MOMDP.build(product, compiled.pdfa, "weak")
    Path(tmp, "product.drn").write_text(product_to_drn(momdp, mdp=compiled.mdp),
                                        encoding="utf-8")
    nm, _props = prism_model(compiled, momdp.goals)
    memb = membership(objectives, product.n_nodes)
    Path(tmp, "model.nm").write_text(nm + _rewards(nm, W[0]), encoding="utf-8")
    symbolic, _props = prism_model(compiled, momdp.goals, rewards=W[:1].tolist())
    Path(tmp, "symbolic.nm").write_text(symbolic, encoding="utf-8")
    out["export_s"] = time.perf_counter() - t0
    out["w0"] = W[0].tolist()
    del memb, np
    return out


def _rewards(nm: str, w) -> str:
    """A reward structure "w": at done states, the weights of the objectives they lie in."""
    items = []
    for i, wi in enumerate(w):
        m = re.search(rf'^label "Z{i + 1}" = (.*);$', nm, flags=re.M)
        if m:
            items.append(f"  {m.group(1)} : {float(wi)!r};")
    return '\nrewards "w"\n' + "\n".join(items) + "\nendrewards\n"


def storm_child(route: str, engine: str, tmp: str, k: int, w0: list[float]) -> dict:
    import numpy as np
    import stormpy

    from prefc.engines import storm

    out: dict = {}
    if engine == "sparse":
        if route == "drn":
            sm = _stage(out, "build", lambda: storm.load_drn(Path(tmp, "product.drn"), k))
        else:
            sm = _stage(out, "build", lambda: storm.load_prism(Path(tmp, "model.nm"), k))
        out["states"] = sm.n_states
        out["transitions"] = sm.n_transitions
        r = _stage(out, "weighted", lambda: storm.weighted(sm, np.array([w0])), tolerant=True)
        if r is not None:
            out["optimum0"] = float(r.optimum[0])
        p = _stage(out, "pareto", lambda: storm.pareto(sm, STORM_PRECISION), tolerant=True)
        if p is not None:
            out["vertices"] = len(p.under)
    else:
        from prefc.engines.storm_symbolic import symbolic_program

        program, props = symbolic_program(Path(tmp, "symbolic.nm").read_text(encoding="utf-8"),
                                          ['Pmax=? [F "Z1"]', 'R{"w1"}max=? [F "counted"]'])
        model = _stage(out, "build", lambda: stormpy.build_symbolic_model(program, props))
        out["states"] = int(model.nr_states)
        out["transitions"] = int(model.nr_transitions)
        eng = {"dd": stormpy.Engine.DD, "hybrid": stormpy.Engine.HYBRID}[engine]
        values = []
        for name, prop in zip(("pmax", "weighted"), props, strict=True):
            try:
                res = _stage(out, name, lambda prop=prop: stormpy.model_checking(
                    model, prop, only_initial_states=True, engine=eng))
                if res is None:
                    out[name] = {"error": "no result"}
                else:
                    values.append(float(stormpy.filter_initial_states(res, model).get_max()))
            except (RuntimeError, ValueError) as exc:
                out[name] = {"error": str(exc).splitlines()[0][:80] if str(exc) else "failed"}
        if len(values) == 2:
            out["optimum0"] = values[1]
    return out


def run_child(args: list[str], timeout: float) -> dict:
    try:
        p = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True,
                           timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return {"timeout": timeout}
    if p.returncode != 0:
        return {"error": (p.stderr.strip().splitlines() or ["failed"])[-1][:100]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def _t(d: dict, stage: str) -> str:
    if "timeout" in d:
        return f"> {d['timeout']:.0f}"
    if "error" in d:
        return "error"
    s = d.get(stage)
    if not isinstance(s, dict):
        return "-"
    if "error" in s:
        return "n/a"
    return f"{s['s']:.2f}"


def _mb(d: dict, stage: str) -> str:
    s = d.get(stage)
    return f"{s['peak'] / 2**20:.0f}" if isinstance(s, dict) and "peak" in s else "-"


def _slope(xs: list[float], ys: list[float]) -> float | None:
    pts = [(math.log(x), math.log(y)) for x, y in zip(xs, ys, strict=True) if x > 0 and y > 0]
    if len(pts) < 2:
        return None
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx if sxx else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default=None, help="indices into SIZES (default: all)")
    ap.add_argument("--max-transitions", type=float, default=float("inf"))
    ap.add_argument("--weights", type=int, default=1000)
    ap.add_argument("--storm-timeout", type=float, default=600.0)
    ap.add_argument("--prefc-timeout", type=float, default=1800.0)
    ap.add_argument("--no-storm", action="store_true")
    ap.add_argument("--no-symbolic", action="store_true")
    ap.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        kind, *rest = args.child
        if kind == "prefc":
            res = prefc_child(int(rest[0]), int(rest[1]), rest[2])
        else:
            res = storm_child(rest[0], rest[1], rest[2], int(rest[3]), json.loads(rest[4]))
        print(json.dumps(res))
        return
    idx = range(len(SIZES)) if args.sizes is None else [int(i) for i in args.sizes.split(",")]
    rows = []
    for i in idx:
        g = SIZES[i]
        with tempfile.TemporaryDirectory(prefix="prefc-scale-") as tmp:
            pre = run_child(["--child", "prefc", str(i), str(args.weights), tmp],
                            args.prefc_timeout)
            row = {"name": g.name, "prefc": pre}
            if "transitions" in pre and pre["transitions"] > args.max_transitions:
                break
            if not args.no_storm and "w0" in pre:
                w0 = json.dumps(pre["w0"])
                for route, engine in (("drn", "sparse"), ("prism", "sparse"),
                                      ("prism", "dd"), ("prism", "hybrid")):
                    if engine != "sparse" and args.no_symbolic:
                        continue
                    row[f"{route}-{engine}"] = run_child(
                        ["--child", "storm", route, engine, tmp, str(pre["k"]), w0],
                        args.storm_timeout)
            rows.append(row)
            print_row(row, flush=True)
    print_table(rows, args.weights)


def print_row(row: dict, flush: bool = False) -> None:
    print(json.dumps(row), file=sys.stderr, flush=flush)


def print_table(rows: list[dict], weights: int) -> None:
    head = (f"{'model':<24} {'states':>9} {'transitions':>12} | {'build':>7} {'product':>7} "
            f"{f'{weights} sums':>9} {'front':>7} {'total':>7} {'cpu':>7} {'peak MB':>8} "
            f"{'B/trans':>7} | "
            f"{'DRN bld':>8} {'1 sum':>6} {'pareto':>7} | {'PRISM bld':>9} {'1 sum':>6} "
            f"{'pareto':>7} | {'dd bld':>7} {'Pmax':>6} {'sum':>6} | {'hyb bld':>7} "
            f"{'Pmax':>6} {'sum':>6}")
    print()
    print(head)
    print("-" * len(head))
    series: dict[str, list[tuple[float, float]]] = {}
    checks: list[str] = []
    for row in rows:
        p = row["prefc"]
        if "transitions" not in p:
            print(f"{row['name']:<24} prefc: {p}")
            continue
        n = p["transitions"]
        total = sum(p[s]["s"] for s in ("build", "product", "weighted", "front"))
        cpu = sum(p[s].get("cpu", 0.0) for s in ("build", "product", "weighted", "front"))
        for key in ("prism-dd", "prism-hybrid", "drn-sparse"):
            if "optimum0" in row.get(key, {}):
                checks.append(f"{row['name']}: {key} weighted sum - prefc's = "
                              f"{row[key]['optimum0'] - p['optimum0']:+.1e}")
        peak = max(p[s]["peak"] for s in ("build", "product", "weighted", "front"))
        cells = [f"{row['name']:<24} {p['states']:>9,} {n:>12,} |",
                 *(f"{_t(p, s):>{w}}" for s, w in (("build", 7), ("product", 7),
                                                    ("weighted", 9), ("front", 7))),
                 f"{total:>7.2f} {cpu:>7.2f} {peak / 2**20:>8.0f} {peak / n:>7.0f} |"]
        for key, stages in (("drn-sparse", ("build", "weighted", "pareto")),
                            ("prism-sparse", ("build", "weighted", "pareto")),
                            ("prism-dd", ("build", "pmax", "weighted")),
                            ("prism-hybrid", ("build", "pmax", "weighted"))):
            d = row.get(key, {"error": "skipped"})
            widths = (9 if key == "prism-sparse" else 8 if key == "drn-sparse" else 7, 6, 7
                      if "sparse" in key else 6)
            cells.append(" ".join(f"{_t(d, s):>{w}}" for s, w in zip(stages, widths,
                                                                      strict=True)) + " |")
            for s in stages:
                v = d.get(s)
                if isinstance(v, dict) and "s" in v:
                    series.setdefault(f"{key} {s}", []).append((n, v["s"]))
        for s in ("build", "product", "weighted", "front"):
            series.setdefault(f"prefc {s}", []).append((n, p[s]["s"]))
        series.setdefault("prefc total", []).append((n, total))
        series.setdefault("prefc peak memory", []).append((n, peak))
        print(" ".join(cells).rstrip(" |"))
    print()
    print("\n".join(checks))
    print()
    print("growth exponents (time ~ transitions^e, least squares over the sizes above):")
    for name, pts in series.items():
        e = _slope([x for x, _ in pts], [y for _, y in pts])
        if e is not None:
            print(f"  {name:<28} e = {e:.2f}  ({len(pts)} sizes)")
    print(f"\nprefc: seconds per stage (wall), total wall and CPU; peak MB = max peak RSS "
          f"over the stages (own process); "
          f"B/trans = that peak / product transitions. Storm: seconds, precision "
          f"{STORM_PRECISION}; '> N' timed out, n/a = the engine does not answer it.")


if __name__ == "__main__":
    main()
