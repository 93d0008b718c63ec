"""State counts cross-checked independently of esm.

1. SPIN on Promela translations (tests/promela/*.pml) of the specs: SPIN's "states, stored"
   must equal the number of reachable states of esm's product, and SPIN's transitions
   ("= stored+matched", which counts the arrival in the initial state) esm's transitions + 1.
   The translations keep SPIN's state vector in one-to-one correspondence with the ESM product
   state: one process per machine, its activity as the control location (a label), its data
   variables as locals, rendezvous channels (`[0]`) for handshakes, and exactly one SPIN
   transition per ESM step (each action is one option of an `if` whose only statement is the
   action, followed by a `goto`; a guarded send `[g] c!m` sends `NONE`, which nobody receives,
   when g is false, so there is no intermediate state between guard and handshake).
   SPIN is run with -o1 -o2 -o3 (no dataflow optimisation, no dead-variable hiding, no statement
   merging: each could merge states that esm keeps apart) and -DNOREDUCE (no partial-order
   reduction). Skipped when `spin` or `gcc` is missing.

2. Hand-written enumerations of the biped (written from the paper's ESMs) and of the dining
   philosophers, in plain Python, with no use of esm except to compare the results.
"""
from __future__ import annotations

import re
import shutil
import subprocess
from collections import deque
from pathlib import Path

import pytest

import esm
from esm.check.reference import explore

ROOT = Path(__file__).resolve().parent.parent
SPECS = ROOT / "specs"
PROMELA = Path(__file__).resolve().parent / "promela"

SPIN = shutil.which("spin")
GCC = shutil.which("gcc")
needs_spin = pytest.mark.skipif(
    SPIN is None or GCC is None,
    reason="SPIN cross-check needs `spin` and `gcc` on PATH (Debian/Ubuntu: apt-get install spin gcc)")


def esm_counts(system) -> tuple[int, int, bool]:
    """esm's full exploration: states, transitions, whether a deadlock exists."""
    r = explore(system, stop_early=False)
    assert r.complete
    return r.states, r.transitions, r.deadlock is not None


def philosophers(n: int):
    text = (SPECS / "philosophers.esm").read_text()
    text, k = re.subn(r"^const N = \d+$", f"const N = {n}", text, flags=re.M)
    assert k == 1
    return esm.loads(text, f"philosophers-{n}.esm").system()


def spec(name: str):
    return esm.load(SPECS / name).system()


# ---------------------------------------------------------------- SPIN


def run_spin(pml: str, defines: list[str], workdir: Path) -> dict[str, int]:
    """Generate, compile and run pan on tests/promela/`pml`; SPIN's statistics as a dict."""
    src = workdir / pml
    shutil.copy(PROMELA / pml, src)

    def run(cmd):
        done = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, f"{' '.join(cmd)} failed:\n{done.stdout}\n{done.stderr}"
        return done.stdout

    run([SPIN, *defines, "-o1", "-o2", "-o3", "-a", pml])
    run([GCC, "-O1", "-DNOREDUCE", "-o", "pan", "pan.c"])
    stats = {}
    # -E: do not stop at invalid end states (deadlocks), so that the whole state space is stored.
    full = run(["./pan", "-E", "-m1000000"])
    assert "max search depth too small" not in full
    stats["stored"] = int(re.search(r"(\d+) states, stored", full).group(1))
    stats["transitions"] = int(re.search(r"(\d+) transitions \(= stored\+matched\)", full).group(1))
    stats["atomic"] = int(re.search(r"(\d+) atomic steps", full).group(1))
    # Without -E, a deadlock is an error ("invalid end state").
    plain = run(["./pan", "-m1000000"])
    stats["deadlock"] = re.search(r"pan:\d+: invalid end state", plain) is not None
    return stats


SPIN_CASES = [
    # (id, Promela file, spin -D options, the esm system, SPIN's expected "states, stored")
    ("biped", "biped.pml", [], lambda: spec("biped.esm"), 14),
    ("philosophers-3", "philosophers.pml", ["-DN=3"], lambda: philosophers(3), 26),
    ("philosophers-5", "philosophers.pml", ["-DN=5"], lambda: philosophers(5), 242),
    ("quadruped-wave", "wave.pml", ["-DN=4"], lambda: spec("quadruped-wave.esm"), 28),
    ("hexapod-wave", "wave.pml", ["-DN=6"], lambda: spec("hexapod-wave.esm"), 42),
    ("hexapod-tripod", "hexapod-tripod.pml", [], lambda: spec("hexapod-tripod.esm"), 112),
]


@needs_spin
@pytest.mark.parametrize("pml,defines,system,expected",
                         [c[1:] for c in SPIN_CASES], ids=[c[0] for c in SPIN_CASES])
def test_spin_counts_the_same_states(pml, defines, system, expected, tmp_path):
    stats = run_spin(pml, defines, tmp_path)
    states, transitions, deadlock = esm_counts(system())
    assert stats["atomic"] == 0
    assert stats["stored"] == expected
    assert states == stats["stored"], f"esm {states} states, SPIN {stats['stored']}"
    assert transitions == stats["transitions"] - 1, (
        f"esm {transitions} transitions, SPIN {stats['transitions']} (stored+matched)")
    assert deadlock == stats["deadlock"]


# ---------------------------------------------------------------- by hand


def bfs(initial, successors):
    """Plain breadth-first enumeration: (set of reachable states, number of transitions)."""
    seen = {initial}
    queue = deque([initial])
    transitions = 0
    while queue:
        s = queue.popleft()
        for t in successors(s):
            transitions += 1
            if t not in seen:
                seen.add(t)
                queue.append(t)
    return seen, transitions


def biped_successors(state):
    """The product of the seed's biped (chapter 8.2), written directly from the paper's three
    ESMs. A state is (x_E, x_D, x_C, y_E, y_D); legs are 'S' or 'T', the controller L1..L4."""
    xE, xD, xC, yE, yD = state
    out = []
    # local steps of the legs: beta (end of the descent)
    if xE == "T":
        out.append(("S", xD, xC, yE, yD))
    if xD == "T":
        out.append((xE, "S", xC, yE, yD))
    # the controller's steps
    if xC == "L1":                        # m_E!x_E / m_E?y_E: the left leg reports, any activity
        out.append((xE, xD, "L2", xE, yD))
    if xC == "L2" and yE == "T":          # left leg in the air: ask again
        out.append((xE, xD, "L1", yE, yD))
    if xC == "L2" and yE == "S" and xD == "S":   # c_D!alpha_D / c_D?alpha_D: the right leg lifts
        out.append((xE, "T", "L3", yE, yD))
    if xC == "L3":                        # m_D!x_D / m_D?y_D
        out.append((xE, xD, "L4", yE, xD))
    if xC == "L4" and yD == "T":
        out.append((xE, xD, "L3", yE, yD))
    if xC == "L4" and yD == "S" and xE == "S":   # c_E!alpha_E / c_E?alpha_E: the left leg lifts
        out.append(("T", xD, "L1", yE, yD))
    return out


def test_biped_by_hand_has_14_states():
    states, transitions = bfs(("S", "S", "L1", "S", "S"), biped_successors)
    assert len(states) == 14
    assert transitions == 20
    assert not any(xE == "T" and xD == "T" for xE, xD, *_ in states)
    assert all(biped_successors(s) for s in states)  # no deadlock


def test_biped_by_hand_is_esms_product():
    system = spec("biped.esm")
    r = explore(system, stop_early=False, keep_graph=True)
    names = ["P_E.x_E", "P_D.x_D", "CONTROLADOR.x_C", "CONTROLADOR.y_E", "CONTROLADOR.y_D"]

    def short(state):  # esm's state as the hand enumeration writes it: S_E -> S, L1 -> L1
        d = system.decode(state)
        return tuple(str(d[n]).split("_")[0] for n in names)

    esm_states = {short(s) for s in r.graph.states}
    hand, transitions = bfs(("S", "S", "L1", "S", "S"), biped_successors)
    assert esm_states == hand
    assert r.transitions == transitions
    esm_edges = sorted((short(r.graph.states[i]), short(r.graph.states[j])) for i, _, j in r.graph.edges)
    hand_edges = sorted((s, t) for s in hand for t in biped_successors(s))
    assert esm_edges == hand_edges


def philosophers_successors(n):
    """Dining philosophers by hand: a state is (activities of the philosophers, holders of the
    forks); phil i takes fork i (left) then fork (i+1)%n (right), puts down left then right."""
    def successors(state):
        phil, fork = state
        out = []
        for i in range(n):
            left, right = i, (i + 1) % n
            p, f = list(phil), list(fork)
            if phil[i] == "Thinking" and fork[left] is None:
                p[i], f[left] = "HasLeft", i
            elif phil[i] == "HasLeft" and fork[right] is None:
                p[i], f[right] = "Eating", i
            elif phil[i] == "Eating":
                p[i], f[left] = "HasRight", None
            elif phil[i] == "HasRight":
                p[i], f[right] = "Thinking", None
            else:
                continue
            out.append((tuple(p), tuple(f)))
        return out
    return successors


@pytest.mark.parametrize("n,expected", [(3, 26), (5, 242)])
def test_philosophers_by_hand(n, expected):
    initial = (("Thinking",) * n, (None,) * n)
    succ = philosophers_successors(n)
    states, transitions = bfs(initial, succ)
    dead = [s for s in states if not succ(s)]
    assert dead == [(("HasLeft",) * n, tuple(range(n)))]   # the one deadlock: all hold their left fork
    esm_states, esm_transitions, esm_deadlock = esm_counts(philosophers(n))
    assert len(states) == expected == esm_states
    assert transitions == esm_transitions
    assert esm_deadlock
