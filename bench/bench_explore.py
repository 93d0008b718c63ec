"""Explorer benchmark: states/s of the reference BFS and of the numpy engine on every spec, and
on larger instances of the philosophers (the spec's N raised), with the ratio of the two
measured in this run; and the numpy evaluator against the reference interpreter on properties.
Prints; asserts nothing but that both engines agree."""
from __future__ import annotations

import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import esm  # noqa: E402
from esm.check.reference import explore  # noqa: E402
from esm.check.vector_eval import evaluate_many  # noqa: E402
from esm.check.vectorised import explore_vectorised  # noqa: E402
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


def main() -> None:
    for path in sorted((ROOT / "specs").glob("*.esm")):
        bench_system(path.name, esm.load(path).system())
    text = (ROOT / "specs" / "philosophers.esm").read_text()
    for n in (7, 9, 11):
        system = esm.loads(re.sub(r"const N = \d+", f"const N = {n}", text)).system()
        bench_system(f"philosophers, N = {n}", system)
    bench_properties("hexapod-tripod", esm.load(ROOT / "specs" / "hexapod-tripod.esm").system())


if __name__ == "__main__":
    main()
