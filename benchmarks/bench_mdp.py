"""Build time of the MDP compiler (prefc.mdp.build.build_mdp), printed as a table.

Baselines measured in the same run: a naive per-state Python BFS of the same garden
(tests/garden_synth.py, written independently) and garden Case 1 itself. Scaled gardens
(longer battery, larger grid) show how the cost grows with the number of transitions.

Deep vs wide: a single counter 0..N (N + 1 BFS levels of one state) against a binary tree of
the same states, transitions and commands (17 levels), with the graph explorer (the default)
and the level explorer (the previous one, `explore(..., levels=True)`) in the same run.
Target: the deep model within 2x of the wide one.

    python benchmarks/bench_mdp.py [--quick]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import prefc.mdp.build as build_module  # noqa: E402
from prefc.base.source import SourceFile  # noqa: E402
from prefc.lang.syntax import parse  # noqa: E402
from prefc.mdp.build import build_mdp  # noqa: E402
from prefc.mdp.explore import explore  # noqa: E402
from tests.garden_synth import garden_mdp  # noqa: E402

GARDEN = ROOT / "examples" / "garden.pref"

# The garden on a W x H grid (flowers in the same cells; the tulip in the far corner).
SCALED = """
const int BATTERY = 12; const int W = 5; const int H = 4; const bool slip = false;
prop t = x = W - 1 & y = H - 1 & !raining;
prop o = x = 1 & y = 1 & !raining;
prop d = x = 0 & y = 2 & !raining;
mdp {
  const double GO = slip ? 0.7 : 1.0;
  const double OFF = slip ? 0.1 : 0.0;
  formula raining = phase > 5;
  formula hiding = x = bx & y = by;
  formula flies = charge > 0 & !hiding;
  module bee {
    x : [0..W-1] init 0;
    y : [0..H-1] init 0;
    [N] flies -> GO:(y'=min(y+1,H-1)) + OFF:(x'=max(x-1,0)) + OFF:(x'=min(x+1,W-1)) + OFF:true;
    [S] flies -> GO:(y'=max(y-1,0)) + OFF:(x'=max(x-1,0)) + OFF:(x'=min(x+1,W-1)) + OFF:true;
    [E] flies -> GO:(x'=min(x+1,W-1)) + OFF:(y'=max(y-1,0)) + OFF:(y'=min(y+1,H-1)) + OFF:true;
    [W] flies -> GO:(x'=max(x-1,0)) + OFF:(y'=max(y-1,0)) + OFF:(y'=min(y+1,H-1)) + OFF:true;
    [stay] charge > 0 -> true;
    [stop] true -> end;
  }
  module battery { charge : [0..BATTERY] init BATTERY; [] charge > 0 -> (charge'=charge-1); }
  module bird {
    bx : [2..4] init 3;
    by : [0..1] init 1;
    [] bx = 3 -> 1/4:true + 1/4:(bx'=2) + 1/4:(bx'=4) + 1/4:(by'=1-by);
    [] bx != 3 -> 1/3:true + 1/3:(bx'=3) + 1/3:(by'=1-by);
  }
  module weather {
    phase : [1..10] init 1;
    [] phase <= 5 -> 0.2*phase:(phase'=6) + (1-0.2*phase):(phase'=phase+1);
    [] phase > 5 -> 0.2*(phase-5):(phase'=1) + (1-0.2*(phase-5)):(phase'=phase+1);
  }
}
"""


DEEP = """const int N = 100000;
mdp { module m { x : [0..N] init 0; [a] x < N -> (x'=x+1); [b] true -> end; } }"""
WIDE = """const int N = 100000;
mdp { module m { x : [0..N] init 0;
  [a] 2*x+2 <= N -> 0.5:(x'=2*x+1) + 0.5:(x'=2*x+2); [b] true -> end; } }"""


def build_with_levels(items, overrides):
    """build_mdp with the level explorer (the baseline)."""
    build_module.explore = lambda model, max_states: explore(model, max_states, levels=True)
    try:
        return build_mdp(items, overrides)
    finally:
        build_module.explore = explore


def deep_vs_wide(quick: bool) -> None:
    n = "20000" if quick else "100000"
    print(f"deep vs wide, {int(n) + 1:,} states each (build = explore + termination check):")
    head = f"{'model':<26} {'states':>8} {'transitions':>12} {'graph s':>8} {'levels s':>9}"
    print(head)
    print("-" * len(head))
    times = {}
    for name, text in (("counter 0..N (deep)", DEEP), ("binary tree (wide)", WIDE)):
        items = parse(SourceFile("dw.pref", text)).items
        g, m = best_of(lambda items=items: build_mdp(items, {"N": n}), 1 if quick else 7)
        lv, m2 = best_of(lambda items=items: build_with_levels(items, {"N": n}), 1)
        assert (m.transitions != m2.transitions).nnz == 0
        assert (m.valuations == m2.valuations).all()
        times[name] = (g, lv)
        print(f"{name:<26} {m.n_states:>8,} {m.n_transitions:>12,} {g:>8.3f} {lv:>9.3f}")
    (dg, dl), (wg, wl) = times.values()
    print(f"deep / wide: graph explorer {dg / wg:.2f}x, level explorer {dl / wl:.2f}x "
          "(target <= 2x)")
    print()


def best_of(fn, repeat: int):
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    quick = "--quick" in sys.argv
    repeat = 1 if quick else 3
    deep_vs_wide(quick)
    garden_items = parse(SourceFile.from_path(GARDEN)).items
    scaled_items = parse(SourceFile("scaled.pref", SCALED)).items
    rows: list[tuple[str, int, int, float]] = []

    def run(name: str, items, overrides: dict[str, str]) -> None:
        secs, m = best_of(lambda: build_mdp(items, overrides), repeat)
        rows.append((name, m.n_states, m.n_transitions, secs))

    naive = garden_mdp.__wrapped__  # the uncached hand-written per-state BFS
    t_naive1, m1 = best_of(lambda: naive(False), 1)
    t_naive2, m2 = best_of(lambda: naive(True), 1)
    parse_secs, _ = best_of(lambda: parse(SourceFile.from_path(GARDEN)), repeat)

    run("garden Case 1", garden_items, {})
    run("garden Case 2 (slip)", garden_items, {"slip": "true"})
    batteries = (16,) if quick else (16, 24, 36)
    for b in batteries:
        run(f"garden Case 1, battery {b}", garden_items, {"BATTERY": str(b)})
    grids = ((8, 6),) if quick else ((8, 6), (12, 10), (20, 16))
    for w, h in grids:
        run(f"garden Case 1, {w}x{h} grid", scaled_items, {"W": str(w), "H": str(h)})
        run(f"garden Case 2, {w}x{h} grid", scaled_items,
            {"W": str(w), "H": str(h), "slip": "true"})

    base_secs, base_nnz = rows[0][3], rows[0][2]
    print(f"parsing examples/garden.pref: {parse_secs * 1e3:.1f} ms (not included below)")
    print(f"naive per-state Python BFS (tests/garden_synth.py): Case 1 {t_naive1:.2f} s, "
          f"Case 2 {t_naive2:.2f} s")
    print()
    head = (f"{'model':<30} {'states':>10} {'transitions':>12} {'build s':>8} "
            f"{'x Case 1':>9} {'x trans':>8} {'ns/trans':>9} {'vs naive':>9}")
    print(head)
    print("-" * len(head))
    for name, n, nnz, secs in rows:
        vs_naive = ""
        if name == "garden Case 1":
            vs_naive = f"{t_naive1 / secs:.1f}x"
        elif name == "garden Case 2 (slip)":
            vs_naive = f"{t_naive2 / secs:.1f}x"
        print(f"{name:<30} {n:>10,} {nnz:>12,} {secs:>8.3f} {secs / base_secs:>9.2f} "
              f"{nnz / base_nnz:>8.2f} {secs / nnz * 1e9:>9.0f} {vs_naive:>9}")
    assert (m1.n_transitions, m2.n_transitions) == (rows[0][2], rows[1][2])
    print()
    print("x Case 1: build time relative to Case 1; x trans: transitions relative to Case 1.")
    print("Targets on the reference machine: Case 1 <= 1 s, Case 2 <= 2 s.")


if __name__ == "__main__":
    main()
