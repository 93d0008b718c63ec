"""esm against SPIN on the same models, measured in this run.

Each model is exported with `esm export --promela`; SPIN generates and compiles its verifier
(`spin -o1 -o2 -o3 -a`, `gcc -O2 -DNOREDUCE -DNOCLAIM`) and `pan -E` explores the whole state
space, as esm's engines do (invariants and deadlocks checked, no early stop). Printed per model:
the states (which must agree), the seconds of each engine and of pan's search alone and of
SPIN end to end (generation and C compilation included: what a user waits for), and the ratios.
Needs `spin` and `gcc`. Prints; asserts only that the state counts agree."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import esm  # noqa: E402
from esm.check.reference import explore  # noqa: E402
from esm.check.vectorised import explore_vectorised  # noqa: E402
from esm.export.promela import to_promela  # noqa: E402


def timed(fn, *args, **kwargs):
    start = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - start


def spin(system, workdir: Path, states: int) -> tuple[int, float, float]:
    """SPIN's stored states, pan's search seconds, and SPIN's seconds end to end. The hash
    table is sized for `states` (as a SPIN user tunes -w), not left at pan's 2^24 slots."""
    (workdir / "model.pml").write_text(to_promela(system))
    start = time.perf_counter()
    for cmd in (["spin", "-o1", "-o2", "-o3", "-a", "model.pml"],
                ["gcc", "-O2", "-DNOREDUCE", "-DNOCLAIM", "-DMEMLIM=8192", "-o", "pan", "pan.c"]):
        subprocess.run(cmd, cwd=workdir, check=True, capture_output=True)
    search_start = time.perf_counter()
    width = max(10, (2 * states).bit_length())
    out = subprocess.run(["./pan", "-E", "-m1000000", f"-w{width}"], cwd=workdir, check=True,
                         capture_output=True, text=True).stdout
    end = time.perf_counter()
    assert "max search depth too small" not in out
    stored = int(re.search(r"(\d+) states, stored", out).group(1))
    return stored, end - search_start, end - start


def bench(label: str, system) -> None:
    ref, t_ref = timed(explore, system, stop_early=False)
    vec, t_vec = timed(explore_vectorised, system, stop_early=False)
    with tempfile.TemporaryDirectory() as tmp:
        stored, t_pan, t_spin = spin(system, Path(tmp), ref.states)
    assert ref.states == vec.states == stored, (ref.states, vec.states, stored)
    print(f"{label:24} {stored:>9,} states  reference {t_ref:6.2f} s  numpy {t_vec:6.2f} s  "
          f"pan {t_pan:6.2f} s  SPIN end to end {t_spin:6.2f} s  "
          f"numpy/pan {t_pan / t_vec:5.2f}x  numpy/SPIN {t_spin / t_vec:5.2f}x  "
          f"reference/SPIN {t_spin / t_ref:5.2f}x")


def main() -> None:
    if not (shutil.which("spin") and shutil.which("gcc")):
        sys.exit("bench_spin: needs `spin` and `gcc` on PATH")
    print("ratios > 1: esm is faster")
    for name in ("biped.esm", "hexapod-tripod.esm"):
        bench(name, esm.load(ROOT / "specs" / name).system())
    text = (ROOT / "specs" / "philosophers.esm").read_text()
    for n in (7, 9, 11):
        system = esm.loads(re.sub(r"const N = \d+", f"const N = {n}", text)).system()
        bench(f"philosophers, N = {n}", system)


if __name__ == "__main__":
    main()
