"""SPIN's verifier on an esm model, for the benchmarks: the model exported with
`esm.export.promela.to_promela`, `spin -a`, `gcc -O2`, then `./pan`; the stored states, the
seconds of the search alone (generation and compilation timed apart) and the memory pan reports."""
from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from esm.export.promela import to_promela


def available() -> bool:
    return bool(shutil.which("spin") and shutil.which("gcc"))


@dataclass
class PanRun:
    states: int  # stored
    seconds: float  # pan's search
    build_seconds: float  # spin -a and gcc
    memory: int  # bytes, pan's "total actual memory usage"
    errors: int

    @property
    def bytes_per_state(self) -> float:
        return self.memory / self.states if self.states else 0.0


class Pan:
    """A pan built for `system` in a temporary directory (use as a context manager)."""

    def __init__(self, system, cflags: list[str]):
        self.dir = tempfile.TemporaryDirectory()
        work = Path(self.dir.name)
        (work / "model.pml").write_text(to_promela(system))
        start = time.perf_counter()
        for cmd in (["spin", "-o1", "-o2", "-o3", "-a", "model.pml"],
                    ["gcc", "-O2", "-DMEMLIM=16384", "-DVECTORSZ=8192", *cflags, "-o", "pan", "pan.c"]):
            subprocess.run(cmd, cwd=work, check=True, capture_output=True)
        self.build_seconds = time.perf_counter() - start

    def __enter__(self) -> "Pan":
        return self

    def __exit__(self, *exc) -> None:
        self.dir.cleanup()

    def run(self, pan_args: list[str], states_hint: int) -> PanRun:
        """The hash table (-w) and the depth (-m) are sized for `states_hint` states, as a SPIN
        user tunes them, rather than left at pan's 2^24 slots and 10,000 steps."""
        width = max(10, (2 * states_hint).bit_length())
        start = time.perf_counter()
        depth = 4 * states_hint + 1000  # rendezvous and reduction make it deeper than the states
        out = subprocess.run(["./pan", f"-m{depth}", f"-w{width}", *pan_args], cwd=self.dir.name,
                             capture_output=True, text=True).stdout
        seconds = time.perf_counter() - start
        assert "max search depth too small" not in out and "recompile" not in out, out
        stored = int(re.search(r"(\d+) states, stored", out).group(1))
        memory = float(re.search(r"([\d.]+)\s+total actual memory usage", out).group(1))
        errors = int(re.search(r"errors: (\d+)", out).group(1))
        return PanRun(stored, seconds, self.build_seconds, int(memory * (1 << 20)), errors)


def safety(system, states_hint: int, reduce: bool = True) -> PanRun:
    """Every reachable state, deadlocks not reported (`-E`): what esm explores for safety."""
    with Pan(system, ["-DSAFETY"] + ([] if reduce else ["-DNOREDUCE", "-DNOCLAIM"])) as p:
        return p.run(["-E"], states_hint)


def liveness(system) -> Pan:
    """A pan for acceptance cycles of the `ltl` claims: run it with `-a [-f] -N claim`. No
    partial-order reduction: SPIN's is not compatible with fairness and rendezvous."""
    return Pan(system, ["-DNFAIR=8", "-DNOREDUCE"])
