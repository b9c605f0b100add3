"""prefc against Storm on the garden, in one run: build, 1,000 weighted sums, Pareto query.

    python benchmarks/bench_storm.py [--spec examples/garden.pref] [--weights 1000]
                                     [--precision 1e-4] [--order weak]

Storm is measured on both export routes (DRN of prefc's product; PRISM modules + PDFA module,
built by Storm). Ratios are prefc time / Storm time (below 1: prefc faster). The Pareto query
is Storm's ``multi(Pmax=? ...)`` at the given absolute precision against prefc's linear
support at the same precision. Prints a table; asserts nothing about time.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default=str(ROOT / "examples" / "garden.pref"))
    ap.add_argument("--order", default="weak")
    ap.add_argument("--weights", type=int, default=1000)
    ap.add_argument("--precision", type=float, default=1e-4)
    ap.add_argument("--no-pareto", action="store_true", help="skip the Pareto query")
    args = ap.parse_args()

    from prefc.compiler import compile_file
    from prefc.engines import storm
    from prefc.engines.registry import get_engine
    from prefc.export.drn import product_to_drn
    from prefc.export.prism import write_prism
    from prefc.planning.momdp import MOMDP
    from prefc.planning.product import build_product
    from prefc.planning.weights import random_weights

    storm.stormpy_module()
    rows: list[tuple[str, float, float, float, str]] = []

    compiled, t_compile = timed(lambda: compile_file(args.spec))
    product, t_product = timed(lambda: build_product(compiled.mdp, compiled.pdfa))
    momdp = MOMDP.build(product, compiled.pdfa, args.order)
    k = momdp.k
    t_prefc = t_compile + t_product

    drn_text, t_write_drn = timed(lambda: product_to_drn(momdp, mdp=compiled.mdp))
    sm_drn, t_load_drn = timed(lambda: storm.load_drn(drn_text, k))
    with tempfile.TemporaryDirectory() as tmp:
        (nm, _props), t_write_nm = timed(lambda: write_prism(compiled, momdp.goals, tmp))
        sm_nm, t_build_nm = timed(lambda: storm.load_prism(nm, k))
    rows.append(("build (MDP+product)", t_prefc, t_write_drn + t_load_drn,
                 t_write_nm + t_build_nm,
                 f"{product.n_states:,} states; Storm/PRISM {sm_nm.n_states:,}"))

    W = random_weights(k, args.weights, seed=0)
    builtin = get_engine("builtin")
    ours, t_ours = timed(lambda: builtin.weighted(momdp, W))
    via_drn, t_drn = timed(lambda: storm.weighted(sm_drn, W))
    via_nm, t_nm = timed(lambda: storm.weighted(sm_nm, W))
    err = max(np.abs(via_drn.optimum - ours.optimum).max(),
              np.abs(via_nm.optimum - ours.optimum).max())
    rows.append((f"{args.weights:,} weighted sums", t_ours, t_drn, t_nm,
                 f"max |Δ optimum| {err:.1e}"))

    if not args.no_pareto:
        front, t_front = timed(lambda: builtin.front(momdp, args.precision))
        sp_drn = storm.pareto(sm_drn, args.precision)
        sp_nm = storm.pareto(sm_nm, args.precision)
        rows.append((f"Pareto, precision {args.precision:g}", t_front, sp_drn.seconds,
                     sp_nm.seconds, f"vertices prefc {front.n_vertices}, Storm "
                                    f"{len(sp_drn.under)} / {len(sp_nm.under)}"))

    name = Path(args.spec).stem
    print(f"{name}, order {args.order}, {k} objectives; MDP {compiled.mdp.n_states:,} states /"
          f" {compiled.mdp.n_transitions:,} transitions; baseline: Storm in the same run")
    head = f"{'task':<26}{'prefc s':>9}{'Storm DRN s':>13}{'ratio':>8}{'Storm PRISM s':>15}" \
           f"{'ratio':>8}  note"
    print(head)
    print("-" * len(head))
    for task, a, b, c, note in rows:
        print(f"{task:<26}{a:>9.2f}{b:>13.2f}{a / b:>8.2f}{c:>15.2f}{a / c:>8.2f}  {note}")


if __name__ == "__main__":
    main()
