"""Linear-time verdicts cross-checked with SPIN: `./pan -a` (acceptance cycles) and `./pan -a -f`
(SPIN's weak fairness, per process, which is esm's weak fairness of every machine) on Promela
translations with `ltl` claims (tests/promela/{idler,biped-live,philosophers-live}.pml); SPIN
must report an error (an accepting cycle) exactly when esm's verdict is FAILS.
Skipped when `spin` or `gcc` is missing."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

import esm

ROOT = Path(__file__).resolve().parent.parent
PROMELA = Path(__file__).resolve().parent / "promela"
SPIN, GCC = shutil.which("spin"), shutil.which("gcc")
pytestmark = pytest.mark.skipif(
    SPIN is None or GCC is None,
    reason="SPIN cross-check needs `spin` and `gcc` on PATH (Debian/Ubuntu: apt-get install spin gcc)")

IDLER = """
esm A {
  activity a : {S, S2, T} = S
  actions {
    S -> T
    S -> S2
    S2 -> S
    T -> S
  }
}
esm B {
  activity b : {Lo, Hi} = Lo
  actions {
    Lo -> Hi
    Hi -> Lo
  }
}
property b_flips : always eventually B@Hi
property a_lifts : always eventually A@T
property a_returns : always (A@T -> eventually (A@S or A@S2))
property a_idles_forever : eventually always not A@T
"""

# (Promela file, the esm spec's text, {claim name: esm property name})
CASES = {
    "idler": ("idler.pml", IDLER, {n: n for n in ("b_flips", "a_lifts", "a_returns", "a_idles_forever")}),
    "biped-live": ("biped-live.pml", (ROOT / "specs" / "biped-live.esm").read_text(),
                   {n: n for n in ("left_lifts", "right_lands", "left_lifts_if_legs_land", "alternate")}),
    "philosophers-live": ("philosophers-live.pml",
                          (ROOT / "specs" / "philosophers-live.esm").read_text()
                          + "property phil1_eats : always eventually Phil[1]@Eating\n"
                          + "property someone_eats : always eventually (Lefty@Eating or Phil[1]@Eating"
                            " or Phil[2]@Eating)\n",
                          {"lefty_eats": "lefty_eats", "phil1_eats": "phil1_eats",
                           "someone_eats": "someone_eats"}),
}


def _pan(pml: str, workdir: Path) -> Path:
    shutil.copy(PROMELA / pml, workdir / pml)
    for cmd in ([SPIN, "-a", pml], [GCC, "-O1", "-DNOREDUCE", "-DNFAIR=8", "-o", "pan", "pan.c"]):
        done = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, f"{' '.join(cmd)}:\n{done.stdout}\n{done.stderr}"
    return workdir / "pan"


def spin_fails(pan: Path, claim: str, fair: bool) -> bool:
    """Whether SPIN finds an accepting cycle of the claim's negation (the property fails)."""
    cmd = [str(pan), "-a", *(["-f"] if fair else []), "-N", claim, "-m1000000"]
    out = subprocess.run(cmd, cwd=pan.parent, capture_output=True, text=True, timeout=300).stdout
    errors = re.search(r"errors: (\d+)", out)
    assert errors, out
    return int(errors.group(1)) > 0


@pytest.mark.parametrize("case", sorted(CASES))
def test_spin_agrees_on_liveness(case, tmp_path):
    pml, text, claims = CASES[case]
    pan = _pan(pml, tmp_path)
    spec = esm.loads(text, f"{case}.esm")
    disagreements = []
    for fair, fairness in ((False, "none"), (True, "weak")):
        result = spec.check(fairness=fairness)
        for claim, prop in claims.items():
            esm_fails = result.verdict(prop).holds is False
            assert result.verdict(prop).holds is not None
            if spin_fails(pan, claim, fair) != esm_fails:
                disagreements.append((claim, fairness, "esm FAILS" if esm_fails else "esm holds"))
    assert not disagreements
