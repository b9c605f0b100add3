"""prefc's build of PRISM models against Storm's sparse build, in the same run.

For each model: prefc's time from the file to the explicit MDP (parse, check, explore; no
PDFA or product) and Storm's (``stormpy.parse_prism_program`` + ``stormpy.build_model``,
the sparse engine), the best of ``--repeat`` runs each, their counts (which must be equal:
the run stops on a mismatch) and the ratios Storm/prefc (> 1: prefc is faster) of the wall
time and of the process CPU time (both run in this one process; on a loaded machine the CPU
ratio is the steadier one). Target: ratio ≥ 1 on the largest models. The load
(``os.getloadavg``) is printed before and after.

The default models are the vendored ones (tests/data/prism) at larger constants; ``--qvbs
DIR`` (a checkout of the Quantitative Verification Benchmark Set, ``ahartmanns/qcomp``)
adds its MDPs of 10^4 to 10^6 states; more can be given as ``PATH[:NAME=VALUE,...]``:

    python benchmarks/bench_prism.py [--repeat 3] [--qvbs qcomp] [csma.3-2.prism]

``--against DIR`` also times the prefc of another checkout (e.g. ``git worktree add --detach
/tmp/old COMMIT``) on each model, in a second process alternating with this one, and prints
its time and old/new (> 1: this checkout is faster).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from prism_util import prefc_counts, storm_program  # noqa: E402

import prefc.mdp.explore as explore_module  # noqa: E402
from prefc.base.diagnostics import Reporter  # noqa: E402
from prefc.lang.loader import load_items, read_source  # noqa: E402
from prefc.mdp.build import build_explicit_mdp  # noqa: E402
from prefc.spec.model import check_model  # noqa: E402
from prefc.spec.names import collect  # noqa: E402

DATA = ROOT / "tests" / "data" / "prism"
DEFAULT = [
    ("coin2.nm", {"K": "16"}),
    ("firewire_abst.nm", {"delay": "36", "fast": "0.5"}),
    ("wlan0.nm", {"TRANS_TIME_MAX": "315"}),
    ("zeroconf.nm", {"reset": "true", "N": "1000", "K": "4", "err": "0"}),
    ("leader3.nm", {}),
    ("mutual3.nm", {}),
    ("phil_lss3.nm", {"K": "3"}),
    ("rabin3.nm", {}),
]
# the largest MDPs of the QVBS that build here in seconds (file under benchmarks/mdp/)
QVBS = [
    ("consensus/consensus.4.prism", {"K": "4"}),
    ("csma/csma.3-2.prism", {}),
    ("wlan/wlan.3.prism", {"COL": "0"}),
    ("firewire/firewire.true.prism", {"delay": "3", "deadline": "200"}),
    ("firewire/firewire.false.prism", {"delay": "36", "deadline": "200"}),
    ("zeroconf/zeroconf.prism", {"N": "20", "K": "4", "reset": "false"}),
    ("eajs/eajs.3.prism", {"energy_capacity": "150"}),
]


def prefc_build(path: str, defines: dict[str, str]):
    items = load_items(read_source(path))
    reporter = Reporter()
    model = check_model(collect(items, reporter), defines)
    assert model is not None
    return build_explicit_mdp(model, 50_000_000, check_termination=False)


def storm_build(path: str, defines: dict[str, str]):
    import stormpy

    return stormpy.build_model(storm_program(path, defines))


OTHER = """import sys, time
sys.path[:0] = [sys.argv[1], sys.argv[1] + "/benchmarks", sys.argv[1] + "/tests"]
from bench_prism import prefc_build, parse_arg
for line in sys.stdin:
    path, defines = parse_arg(line.strip())
    t = time.perf_counter()
    prefc_build(path, defines)
    print(time.perf_counter() - t, flush=True)
"""


class Other:
    """The prefc of another checkout, in a process of its own (its modules, not ours)."""

    def __init__(self, root: str):
        env = dict(os.environ, PYTHONPATH=root)
        self.proc = subprocess.Popen([sys.executable, "-c", OTHER, root], env=env, text=True,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE)

    def build(self, arg: str) -> float:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(arg + "\n")
        self.proc.stdin.flush()
        return float(self.proc.stdout.readline())


def best(fn, repeat: int):
    """The best wall time, the best CPU time (seconds) and the result of ``fn``."""
    walls, cpus, out = [], [], None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    return min(walls), min(cpus), out


def load() -> str:
    return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg())


def parse_arg(text: str) -> tuple[str, dict[str, str]]:
    path, _, consts = text.partition(":")
    defines = dict(kv.split("=", 1) for kv in consts.split(",") if kv)
    return path, defines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="*", help="PATH[:NAME=VALUE,...]")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--qvbs", help="a checkout of ahartmanns/qcomp: add its large MDPs")
    ap.add_argument("--no-default", action="store_true", help="skip the vendored models")
    ap.add_argument("--baseline", action="store_true",
                    help="also time prefc without full-space expansion (the old explorer): "
                    "the column old/new")
    ap.add_argument("--against", metavar="DIR",
                    help="also time the prefc of the checkout DIR: the columns old s, old/new")
    args = ap.parse_args()
    other = Other(args.against) if args.against else None
    models = [parse_arg(m) for m in args.models]
    if not args.no_default and not args.models:
        models += [(str(DATA / n), d) for n, d in DEFAULT]
    if args.qvbs:
        models += [(str(Path(args.qvbs) / "benchmarks" / "mdp" / f), d) for f, d in QVBS]
    print(load())
    print(f"{'model':<34} {'states':>9} {'choices':>9} {'transitions':>11} "
          f"{'prefc s':>8} {'Storm s':>8} {'Storm/prefc':>11} {'CPU ratio':>9}"
          + (f" {'old s':>8} {'old/new':>7}" if args.baseline or other else ""))
    for path, defines in models:
        extra = ""
        if other is None:
            tp, cp, mdp = best(lambda p=path, d=defines: prefc_build(p, d), args.repeat)
        else:  # both warmed up, then alternating run by run
            arg = path + ":" + ",".join(f"{k}={v}" for k, v in defines.items())
            other.build(arg)
            prefc_build(path, defines)
            old, runs = [], []
            for _ in range(args.repeat):
                old.append(other.build(arg))
                *wall_cpu, mdp = best(lambda p=path, d=defines: prefc_build(p, d), 1)
                runs.append(wall_cpu)
            tp, cp = min(w for w, _ in runs), min(c for _, c in runs)
            extra = f" {min(old):>8.3f} {min(old) / tp:>7.2f}"
        if args.baseline:
            limit, explore_module.FULL_SPACE_LIMIT = explore_module.FULL_SPACE_LIMIT, 0
            to, _, _ = best(lambda p=path, d=defines: prefc_build(p, d), args.repeat)
            explore_module.FULL_SPACE_LIMIT = limit
            extra = f" {to:>8.3f} {to / tp:>7.2f}"
        try:
            ts, cs, sm = best(lambda p=path, d=defines: storm_build(p, d), args.repeat)
        except RuntimeError as exc:
            print(f"{Path(path).name}: Storm rejects it: {str(exc).splitlines()[0][:80]}")
            continue
        ours = prefc_counts(mdp)
        storm = (sm.nr_states, sm.nr_choices, sm.nr_transitions)
        if ours != storm:
            raise SystemExit(f"{path}: prefc {ours} != Storm {storm}")
        name = Path(path).name + (" " + ",".join(f"{k}={v}" for k, v in defines.items())
                                  if defines else "")
        print(f"{name[:34]:<34} {storm[0]:>9} {storm[1]:>9} {storm[2]:>11} "
              f"{tp:>8.3f} {ts:>8.3f} {ts / tp:>11.2f} {cs / cp:>9.2f}{extra}", flush=True)
    print("counts: prefc's states, choices and transitions equal Storm's on every row "
          "(the run stops at a mismatch)")
    print(load())


if __name__ == "__main__":
    main()
