"""Explorer benchmark: states/s of the reference BFS on the specs, and how much faster the
vectorised (numpy) evaluator checks the properties over all reachable states than the
reference interpreter. Prints ratios measured in this one run; asserts nothing."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import esm  # noqa: E402
from esm.expr import compile_expr, evaluate_many  # noqa: E402
from esm.explore import explore  # noqa: E402


def bench_spec(path: Path) -> None:
    system = esm.load(path).system()
    start = time.perf_counter()
    ex = explore(system, keep_graph=True, deadlock=True)
    seconds = time.perf_counter() - start
    print(f"{path.name:28} {ex.states:>9,} states {ex.transitions:>10,} transitions "
          f"{seconds:8.3f} s {ex.states / seconds:>12,.0f} states/s")
    if not system.properties or ex.graph is None:
        return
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
        ratio = (t1 - t0) / (t2 - t1) if t2 > t1 else float("inf")
        print(f"    {prop.name:24} scalar {1e6 * (t1 - t0):9.0f} µs  numpy {1e6 * (t2 - t1):9.0f} µs"
              f"  ratio {ratio:6.1f}x")


def main() -> None:
    for path in sorted((ROOT / "specs").glob("*.esm")):
        bench_spec(path)


if __name__ == "__main__":
    main()
