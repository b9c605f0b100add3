"""The garden's exact Pareto front (Case 1 and Case 2; weak, strong, weak*) against Storm.

For each case and order: prefc's exact front (vertices, facets, certified gap, wall and CPU
time), the same front computed by prefc at an earlier revision (``--before``, default the
front before the sweep: commit 9a3c824; exported with ``git archive`` and run in a child
process on the same machine, in the same run: the baseline) and Storm's multi-objective
Pareto query on the same product MDP (built from prefc's DRN export) at precision 1e-2: its
under-approximation's vertex count and time. The two prefc fronts must agree: each one's
vertices lie within the tolerance of the other's facets.
Storm runs in a child process with a time limit (``--storm-timeout``); a run that exceeds it
is reported as "> limit". The ratio column is Storm's time over prefc's (a lower bound when
Storm timed out). Target: prefc's exact front faster than Storm's approximate one.

    python benchmarks/bench_front.py [--cases 1,2] [--orders weak,strong,weak*]
                                     [--storm-timeout 600] [--epsilon E] [--no-baseline]
                                     [--before REV] [--repeat N]
"""

from __future__ import annotations

import argparse
import atexit
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from prefc.compiler import Options, compile_file  # noqa: E402
from prefc.planning.front import pareto_front  # noqa: E402
from prefc.planning.objectives import objective_sets  # noqa: E402
from prefc.planning.plan import make_plan  # noqa: E402
from prefc.planning.product import build_product  # noqa: E402

GARDEN = ROOT / "examples" / "garden.pref"
PRECISION = "1/100"
BEFORE = "9a3c824"  # the front before the sweep (weighted sums made policies for every row)

# run in a child process on a `git archive` of the baseline revision (PYTHONPATH=that tree)
BEFORE_CHILD = """
import sys, time
import numpy as np
from prefc.compiler import Options, compile_file
from prefc.planning.front import pareto_front
from prefc.planning.objectives import objective_sets
from prefc.planning.plan import make_plan
from prefc.planning.product import build_product
garden, slip, order, out, eps, cap = sys.argv[1:7]
compiled = compile_file(garden, Options(overrides={"slip": slip}))
product = build_product(compiled.mdp, compiled.pdfa)
plan = make_plan(product)
objectives = objective_sets(product.n_nodes, product.node_edges, order)
t, c = time.perf_counter(), time.process_time()
front = pareto_front(product, objectives, plan=plan, max_vertices=int(cap),
                     epsilon=None if eps == "none" else float(eps))
wall, cpu = time.perf_counter() - t, time.process_time() - c
import prefc
np.savez(out, values=front.values, normals=front.normals, offsets=front.offsets,
         gap=front.gap, wall=wall, cpu=cpu, module=prefc.__file__)
"""


def storm_child(drn: str, k: int) -> None:
    """Run in a child process: build the DRN model, query the Pareto front, print JSON."""
    import stormpy

    t0 = time.perf_counter()
    model = stormpy.build_model_from_drn(drn)
    t1 = time.perf_counter()
    prop = "multi(" + ", ".join(f'Pmax=? [F "Z{i + 1}"]' for i in range(k)) + ")"
    formula = stormpy.parse_properties(prop)[0]
    env = stormpy.Environment()
    env.modelchecker().multi().precision = stormpy.Rational(PRECISION)
    result = stormpy.model_checking(model, formula, environment=env)
    t2 = time.perf_counter()
    vertices = result.get_under_approximation().vertices
    print(json.dumps({"build_s": t1 - t0, "check_s": t2 - t1, "vertices": len(vertices)}))


def storm_available() -> bool:
    try:
        import stormpy  # noqa: F401
    except ImportError:
        return False
    return True


def run_storm(product, pdfa, mdp, order: str, k: int, timeout: float) -> dict:
    from prefc.export.drn import product_to_drn
    from prefc.planning.momdp import MOMDP

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "garden.drn"
        t = time.perf_counter()
        path.write_text(product_to_drn(MOMDP.build(product, pdfa, order), mdp=mdp),
                        encoding="utf-8")
        export = time.perf_counter() - t
        try:
            out = subprocess.run([sys.executable, __file__, "--storm-child", str(path), str(k)],
                                 capture_output=True, text=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            return {"timeout": timeout, "export_s": export}
    if out.returncode != 0:
        return {"error": (out.stderr.strip().splitlines() or ["failed"])[-1]}
    return {**json.loads(out.stdout.strip().splitlines()[-1]), "export_s": export}


def run_before(tree: Path, slip: str, order: str, epsilon: float | None,
               max_vertices: int) -> dict:
    """The front at the baseline revision (exported to ``tree``), in a child process."""
    import os

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "front.npz"
        env = {**os.environ, "PYTHONPATH": str(tree)}
        subprocess.run([sys.executable, "-c", BEFORE_CHILD, str(tree / "examples" /
                        "garden.pref"), slip, order, str(out),
                        "none" if epsilon is None else str(epsilon), str(max_vertices)],
                       env=env, cwd=tree, check=True)  # cwd: `-c` puts it first on sys.path
        with np.load(out) as data:
            result = {key: data[key] for key in data.files}
    if not str(result["module"]).startswith(str(tree)):
        raise SystemExit(f"the baseline imported prefc from {result['module']}, not {tree}")
    return result


def export_revision(rev: str, into: Path) -> Path:
    """``git archive rev`` unpacked into ``into``."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True,
                             check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="1,2")
    ap.add_argument("--orders", default="weak,strong,weak*")
    ap.add_argument("--storm-timeout", type=float, default=600.0)
    ap.add_argument("--epsilon", type=float, default=None, help="prefc: stop within E")
    ap.add_argument("--no-storm", action="store_true")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--before", default=BEFORE, help="the baseline revision (git)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run prefc and the baseline alternately N times; report the fastest")
    ap.add_argument("--max-vertices", type=int, default=20_000)
    ap.add_argument("--storm-child", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.storm_child:
        storm_child(args.storm_child[0], int(args.storm_child[1]))
        return
    drn_ok = (ROOT / "prefc" / "export" / "drn.py").exists()
    use_storm = not args.no_storm and storm_available() and drn_ok
    if not use_storm:
        why = ("--no-storm" if args.no_storm else "stormpy is not installed"
               if not storm_available() else "prefc/export/drn.py is missing")
        print(f"note: the Storm column is skipped ({why})")
    header = (f"{'case':<6} {'order':<7} {'k':>2} {'vertices':>8} {'facets':>7} {'gap':>9} "
              f"{'sums':>6} {'prefc s':>8} {'cpu s':>6} {'before s':>8} {'cpu s':>6} "
              f"{'x':>5} {'x cpu':>5} | {'Storm pts':>9} {'Storm s':>9} {'ratio':>7}")
    print(header)
    print("-" * len(header))
    before_tree = None
    if not args.no_baseline:
        before_tree = export_revision(args.before, Path(tempfile.mkdtemp(prefix="front-")))
        atexit.register(shutil.rmtree, before_tree, True)
    for case in args.cases.split(","):
        slip = "true" if case.strip() == "2" else "false"
        compiled = compile_file(GARDEN, Options(overrides={"slip": slip}))
        product = build_product(compiled.mdp, compiled.pdfa)
        plan = make_plan(product)
        for order in args.orders.split(","):
            objectives = objective_sets(product.n_nodes, product.node_edges, order)
            mine = mine_cpu = before_wall = before_cpu = np.inf
            for _ in range(args.repeat):  # alternately; the fastest of each counts
                t, c = time.perf_counter(), time.process_time()
                front = pareto_front(product, objectives, plan=plan, epsilon=args.epsilon,
                                     max_vertices=args.max_vertices)
                mine = min(mine, time.perf_counter() - t)
                mine_cpu = min(mine_cpu, time.process_time() - c)
                if before_tree is not None:
                    base = run_before(before_tree, slip, order, args.epsilon,
                                      args.max_vertices)
                    before_wall = min(before_wall, float(base["wall"]))
                    before_cpu = min(before_cpu, float(base["cpu"]))
            before = "-"
            if before_tree is not None:
                # two certified fronts agree up to their gaps (near-coplanar points within
                # the tolerance may be found by one and not the other)
                slack = max(front.gap, float(base["gap"])) + 1e-9
                assert (front.values @ base["normals"].T - base["offsets"]).max() <= slack
                assert (base["values"] @ front.normals.T - front.offsets).max() <= slack
                before = (f"{before_wall:>8.2f} {before_cpu:>6.2f} {before_wall / mine:>5.2f} "
                          f"{before_cpu / mine_cpu:>5.2f}")
            line = (f"{case:<6} {order:<7} {len(objectives):>2} {front.n_vertices:>8} "
                    f"{front.normals.shape[0]:>7} {front.gap:>9.1e} "
                    f"{front.stats['weights_solved']:>6} {mine:>8.2f} {mine_cpu:>6.2f} "
                    f"{before:>27} | ")
            if use_storm:
                s = run_storm(product, compiled.pdfa, compiled.mdp, order, len(objectives),
                              args.storm_timeout)
                if "timeout" in s:
                    line += (f"{'-':>9} {'> ' + format(s['timeout'], '.0f'):>9} "
                             f"{'> ' + format(s['timeout'] / mine, '.1f'):>7}")
                elif "error" in s:
                    line += f"error: {s['error'][:60]}"
                else:
                    total = s["build_s"] + s["check_s"]
                    line += f"{s['vertices']:>9} {total:>9.2f} {total / mine:>7.1f}"
            else:
                line += "(skipped)"
            print(line, flush=True)
    print(f"\nprefc: exact front (certified to 1e-9 unless --epsilon), wall and CPU seconds; "
          f"before: the same front at revision {args.before} (same run, a child process); "
          "x = before / prefc (wall; with --repeat the fastest of each), x cpu the same for CPU "
          "seconds (steadier on a shared machine); Storm: Pareto query, "
          f"precision {PRECISION}, time = DRN parse/build + model checking (export excluded)")


if __name__ == "__main__":
    main()
