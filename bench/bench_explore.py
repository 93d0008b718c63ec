"""Explorer benchmark, measured in one run: states/s of the reference BFS and of the numpy engine
on every spec and on an unbounded counter (one state per level, the compiled narrow search);
then esm against SPIN (when `spin` and `gcc` are on PATH), side by side, on safety (the dining
philosophers, N = 10…13; 14 and 15 with --big), on the states stored with and without
partial-order reduction (specs/kofn.esm: esm's --por, SPIN's own), and on liveness (the
philosophers-live family, N = 8…12, `lefty_eats` and `either` without fairness and under weak
fairness: SPIN's `pan -a` and `pan -a -f` on the exported `ltl` claim; with --big, esm alone on
`either` at N = 14 and 15, 4.8 and 14.3 million states); and the numpy evaluator against the
reference interpreter on properties.

Each esm row runs in a child process of its own, so that its peak memory is its own: bytes per
state is (peak resident memory − resident memory before the search) / states; SPIN's is the
memory pan reports / its stored states. A row first checks a small ring (N = 11 for safety,
3 for liveness), so that imports and compiled kernels are loaded before the clock starts, as
pan is compiled before (loading them takes 0.3–1 s, varying from run to run). A failing
liveness property may be found by a first partial search: its states are that search's.
Seconds are the search's (SPIN's generation and C compilation are left out); esm's CPU seconds
beside them tell a loaded machine (other jobs on the cores) from a slower search. Ratios > 1:
esm is faster / smaller. SPIN's safety search uses its
partial-order reduction (it stores fewer states); liveness counts its product with the claim.
Prints; asserts nothing but that both of esm's engines agree."""
from __future__ import annotations

import argparse
import json
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import esm  # noqa: E402
import pan  # noqa: E402  (bench/pan.py)
from esm.check.reference import explore  # noqa: E402
from esm.check.vector_eval import evaluate_many  # noqa: E402
from esm.check.vectorised import explore_vectorised  # noqa: E402
from esm.check.verdicts import NO_COUNT, check  # noqa: E402
from esm.lang.evaluate import compile_expr  # noqa: E402


def timed(fn, system):
    start = time.perf_counter()
    ex = fn(system, deadlock=False, properties=[])
    return ex, time.perf_counter() - start


def bench_system(label: str, system) -> None:
    ref, t_ref = timed(explore, system)
    vec, t_vec = timed(explore_vectorised, system)
    assert (ref.states, ref.transitions) == (vec.states, vec.transitions)
    print(f"{label:30} {ref.states:>9,} states  reference {ref.states / t_ref:>10,.0f}/s  "
          f"numpy {vec.states / t_vec:>10,.0f}/s  ratio {t_ref / t_vec:5.1f}x")


def bench_properties(label: str, system) -> None:
    ex = explore(system, keep_graph=True, deadlock=False, stop_early=False)
    states = ex.graph.states
    packed = np.array(states, dtype=np.int64)
    for prop in system.properties:
        fn = compile_expr(prop.formula)
        t0 = time.perf_counter()
        scalar = [fn(s) for s in states]
        t1 = time.perf_counter()
        vector = evaluate_many(prop.formula, packed)
        t2 = time.perf_counter()
        assert list(vector) == scalar
        print(f"    {label}: {prop.name:22} over {len(states):,} states: scalar "
              f"{1e3 * (t1 - t0):7.2f} ms  numpy {1e3 * (t2 - t1):7.2f} ms  ratio {(t1 - t0) / (t2 - t1):5.1f}x")


COUNTER = ("esm Counter {\n  activity a : {A} = A\n  data n : 0..1000000000000 = 0\n"
           "  actions { A -> A : tick[n : n + 1] }\n  events tick\n}\n")


def bench_counter(states: int = 10_000_000) -> None:
    """One state per level (an unbounded counter): the reference's Python loop against the
    numpy engine's compiled narrow search (its compiling, a second or two, left out by a first
    short search); states/s, CPU seconds and bytes per stored state of each."""
    system = esm.loads(COUNTER).system()
    explore_vectorised(system, deadlock=False, properties=[], max_states=1000)  # compiles
    for name, fn, n in (("reference", explore, states // 20), ("numpy", explore_vectorised, states)):
        cpu = time.process_time()
        ex = fn(system, deadlock=False, properties=[], max_states=n)
        cpu = time.process_time() - cpu
        print(f"counter, one state a level      {ex.states:>11,} states  {name:9} {ex.states / ex.seconds:>12,.0f}/s "
              f"(CPU {cpu:5.2f} s)  {ex.bytes_per_state:5.0f} bytes/state")


# ---------------------------------------------------------------- esm against SPIN


# A property that holds whatever the fairness, so that both tools search the whole product.
EITHER = "property either : (always eventually Lefty@Eating) or (eventually always not Lefty@Eating)\n"
LIVE = ("lefty_eats", "either")


def family(name: str, n: int):
    text = (ROOT / "specs" / name).read_text() + (EITHER if name == "philosophers-live.esm" else "")
    return esm.loads(re.sub(r"const N = \d+", f"const N = {n}", text)).system()


def resident() -> int:
    """Bytes resident now (Linux)."""
    return int(Path("/proc/self/statm").read_text().split()[1]) * resource.getpagesize()


def esm_row(kind: str, n: int, fairness: str, prop: str = "") -> dict:
    """In the child: one esm search, its states, seconds and memory."""
    system = family("philosophers.esm" if kind == "safety" else "philosophers-live.esm", n)
    # imports and compiled kernels loaded first, as pan is compiled first
    if kind == "safety":  # the compiled loops are taken from 131,072 states on
        explore_vectorised(family("philosophers.esm", 11), stop_early=False, max_states=NO_COUNT)
    else:
        check(family("philosophers-live.esm", 3), properties=[prop], fairness=fairness,
              engine="numpy", deadlock=False)
    before = resident()
    start, cpu = time.perf_counter(), time.process_time()
    if kind == "safety":
        ex = explore_vectorised(system, stop_early=False, max_states=NO_COUNT, max_memory=16 << 30)
        verdict = "deadlock" if ex.deadlock else "no deadlock"
    else:
        result = check(system, properties=[prop], fairness=fairness, engine="numpy",
                       deadlock=False, max_memory=16 << 30)
        ex, verdict = result.exploration, {True: "holds", False: "fails", None: "unknown"}[
            result.verdict(prop).holds]
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    assert not ex.limit_reached, f"{kind} N = {n}: the search stopped at a limit"
    assert ex.complete or verdict == "fails", f"{kind} N = {n}: incomplete"  # found early
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return {"states": ex.states, "seconds": seconds, "cpu": cpu, "memory": peak - before, "verdict": verdict,
            "engine_bytes": ex.bytes_per_state}


def in_child(kind: str, n: int, fairness: str = "none", prop: str = "-") -> dict:
    out = subprocess.run([sys.executable, __file__, "--row", kind, str(n), fairness, prop],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def row(label: str, mine: dict, theirs: pan.PanRun | None) -> None:
    line = (f"{label:26} esm {mine['states']:>10,} st {mine['seconds']:7.2f} s ({mine['cpu']:.2f} s CPU) "
            f"{mine['states'] / mine['seconds']:>10,.0f} st/s {mine['memory'] / mine['states']:6.0f} B/st "
            f"({mine['engine_bytes']:.0f} in arrays) {mine['verdict']:>11}")
    if theirs is not None:
        line += (f" | SPIN {theirs.states:>10,} st {theirs.seconds:7.2f} s "
                 f"{theirs.states / max(theirs.seconds, 1e-3):>10,.0f} st/s {theirs.bytes_per_state:6.0f} B/st "
                 f"{('fails' if theirs.errors else 'holds') if label.startswith('N') else 'errors: %d' % theirs.errors:>9}"
                 f" | time SPIN/esm {theirs.seconds / mine['seconds']:5.2f}x"
                 f" memory SPIN/esm {theirs.memory / max(mine['memory'], 1):5.2f}x")
    print(line, flush=True)


def kofn(n: int):
    text = (ROOT / "specs" / "kofn.esm").read_text().replace("const N = 4", f"const N = {n}")
    return esm.loads(text.replace("const K = 2", f"const K = {n // 2}")).system()


def bench_reduction(spin: bool) -> None:
    """States stored with and without partial-order reduction, esm and SPIN, on k-of-n."""
    print("partial-order reduction: specs/kofn.esm, K = N / 2, states stored without / with it")
    for n in (6, 8, 10):
        system = kofn(n)
        full = explore_vectorised(system, stop_early=False, max_states=NO_COUNT, max_memory=16 << 30)
        start = time.perf_counter()
        reduced = explore(system, stop_early=False, max_states=NO_COUNT, max_memory=16 << 30, por=True)
        seconds = time.perf_counter() - start
        line = (f"kofn N = {n:2} K = {n // 2}        esm {full.states:>9,} / {reduced.states:>9,} st "
                f"(--por {seconds:6.2f} s, {full.states / reduced.states:5.1f}x fewer)")
        if spin:
            theirs_full = pan.safety(system, full.states, reduce=False)
            theirs = pan.safety(system, full.states)
            line += (f" | SPIN {theirs_full.states:>9,} / {theirs.states:>9,} st"
                     f" | reduced states SPIN/esm {theirs.states / reduced.states:5.2f}x")
        print(line, flush=True)


def bench_against_spin(big: bool, first: int = 10, safety_only: bool = False,
                       liveness_only: bool = False) -> None:
    spin = pan.available()
    if not spin:
        print("(spin or gcc not on PATH: esm alone)")
    if not liveness_only:
        print("safety: full exploration of the dining philosophers, deadlocks and invariants checked")
        for n in range(first, 16 if big else 14):
            mine = in_child("safety", n)
            row(f"philosophers N = {n}", mine, pan.safety(family("philosophers.esm", n), mine["states"])
                if spin else None)
        bench_reduction(spin)
    if safety_only:
        return
    print("liveness: philosophers-live, `lefty_eats` (always eventually Lefty@Eating: fails, SPIN"
          " stops at its first cycle) and `either` (holds: both search the whole product)")
    for n in range(8, 13):
        verifier = pan.liveness(family("philosophers-live.esm", n)) if spin else None
        for prop in LIVE:
            for fairness, fair in (("none", False), ("weak", True)):
                mine = in_child("live", n, fairness, prop)
                theirs = None if verifier is None else verifier.run(
                    ["-a", *(["-f"] if fair else []), "-N", prop], 4 * 3**n)  # sized for the whole product
                row(f"N = {n} {prop} {fairness}", mine, theirs)
        if verifier is not None:
            verifier.__exit__()
    if big:  # issue 9's target: liveness on a product of 10 million states within 16 GB
        print("liveness on big products, esm alone: `either` without fairness (SPIN's pan -a stores "
              "about 630 bytes per product state: some 18 GB at N = 15)")
        for n in (14, 15):
            row(f"N = {n} either none", in_child("live", n, "none", "either"), None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--big", action="store_true", help="safety up to N = 15 (about 3.2 GB for SPIN), liveness at N = 14 and 15 (esm alone, about 5 GB)")
    parser.add_argument("--spin-only", action="store_true", help="only the comparison with SPIN")
    parser.add_argument("--from", dest="first", type=int, default=10, help="the first N of the safety rows")
    parser.add_argument("--safety-only", action="store_true", help="no liveness rows")
    parser.add_argument("--liveness-only", action="store_true", help="only the liveness rows")
    parser.add_argument("--row", nargs=4, help=argparse.SUPPRESS)  # the child's job
    args = parser.parse_args()
    if args.row:
        kind, n, fairness, prop = args.row
        print(json.dumps(esm_row(kind, int(n), fairness, prop)))
        return
    if not args.spin_only:
        for path in sorted((ROOT / "specs").glob("*.esm")):
            bench_system(path.name, esm.load(path).system())
        for n in (7, 9, 11):
            bench_system(f"philosophers, N = {n}", family("philosophers.esm", n))
        bench_counter()
        bench_properties("hexapod-tripod", esm.load(ROOT / "specs" / "hexapod-tripod.esm").system())
    bench_against_spin(args.big, args.first, args.safety_only, args.liveness_only)


if __name__ == "__main__":
    main()
