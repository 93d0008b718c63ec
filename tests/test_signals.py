"""Stopping `esm` from outside, with real processes: SIGTERM and SIGHUP stop a command as Ctrl-C
does (exit 130, statistics printed, no partial file left), Ctrl-C during the `auto` engine's probe
stops the command, and a reader that goes away (`esm … | head`) ends it quietly."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from frontend_helpers import COUNTER

from esm.base.errors import is_interrupt
from esm.cli import main
from esm.cli.exits import EXIT_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_VIOLATION

ROOT = Path(__file__).resolve().parent.parent
ESM = [sys.executable, "-m", "esm"]
pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="POSIX signals")


def start(*argv: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([*ESM, *argv], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def signal_when(process: subprocess.Popen, marker: str, signum: int) -> tuple[str, str]:
    """Wait until the command's progress line contains `marker` (so the work has started), send
    `signum`, and return the rest of its stdout and all of its stderr."""
    seen = []
    for line in process.stderr:
        seen.append(line)
        if marker in line:
            break
    process.send_signal(signum)
    out, err = process.communicate(timeout=60)
    return out, "".join(seen) + err


def test_sigterm_during_check_prints_statistics_and_exits_130(tmp_path):
    spec = tmp_path / "counter.esm"
    spec.write_text(COUNTER.replace("1000000", "100000000"))
    process = start("check", str(spec), "--engine", "reference", "--max-states", "1000000000",
                    cwd=tmp_path)
    out, err = signal_when(process, "states/s", signal.SIGTERM)
    assert process.returncode == EXIT_INTERRUPTED, err
    assert "interrupted" in out and "states" in out  # the report of the partial search


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_signal_during_animate_leaves_no_temporary_file(tmp_path, signum):
    process = start("animate", str(ROOT / "specs/biped.esm"), "--gait", str(ROOT / "gaits/biped.toml"),
                    "-o", "walk.gif", "--duration", "30", cwd=tmp_path)
    _, err = signal_when(process, "animate [", signum)
    assert process.returncode == EXIT_INTERRUPTED, err
    assert "walk.gif was not written" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_ctrl_c_during_the_auto_probe_stops_the_command(tmp_path, capsys, monkeypatch):
    """The probe is a short reference search that catches KeyboardInterrupt itself; the command
    must stop instead of starting the full search."""
    import esm.check.reference as reference

    explore = reference.explore

    def interrupt(_):
        raise KeyboardInterrupt

    def probe_interrupted(system, **options):
        return explore(system, on_progress=interrupt, **options)

    monkeypatch.setattr(reference, "explore", probe_interrupted)
    spec = tmp_path / "counter.esm"
    spec.write_text(COUNTER)
    assert main(["check", str(spec), "--engine", "auto"]) == EXIT_INTERRUPTED
    out, err = capsys.readouterr()
    assert out == "" and "interrupted" in err


def run_into_closed_pipe(*argv: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run esm with stdout a pipe whose reader has already gone: every write fails (EPIPE)."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        return subprocess.run([*ESM, *argv], cwd=cwd, stdout=write_end, stderr=subprocess.PIPE,
                              text=True, timeout=120)
    finally:
        os.close(write_end)


@pytest.mark.parametrize("extra", [[], ["--json"]])
def test_check_into_a_closed_pipe_is_quiet_and_keeps_the_verdict(tmp_path, extra):
    done = run_into_closed_pipe("check", str(ROOT / "specs/philosophers.esm"), *extra, cwd=tmp_path)
    assert (done.returncode, done.stderr) == (EXIT_VIOLATION, "")


def test_diagram_into_a_closed_pipe_is_quiet(tmp_path):
    done = run_into_closed_pipe("diagram", str(ROOT / "specs/biped.esm"), "-o", "b.dot", cwd=tmp_path)
    assert (done.returncode, done.stderr) == (EXIT_OK, "")


def test_check_into_head_is_quiet(tmp_path):
    """Through a shell pipeline, as a user writes it."""
    done = subprocess.run(f"{sys.executable} -m esm check {ROOT / 'specs/philosophers.esm'} | head -c1",
                          shell=True, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.stderr == "" and len(done.stdout) == 1


@pytest.mark.parametrize("argv, code", [
    (["check", "no-such-spec.esm"], EXIT_INPUT),
    (["synthesize", str(ROOT / "specs/philosophers.esm")], EXIT_INPUT),
], ids=["missing file", "spec error"])
def test_an_error_into_a_closed_pipe_keeps_its_exit_code(tmp_path, argv, code):
    """`esm … 2>&1 | head -0`: the error cannot be printed, but the exit code stays the error's."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        done = subprocess.run([*ESM, *argv], cwd=tmp_path, stdout=write_end, stderr=write_end, timeout=120)
    finally:
        os.close(write_end)
    assert done.returncode == code


def test_ctrl_c_taken_inside_compiled_code_is_an_interrupt_not_a_bug(capsys, monkeypatch):
    """numba code that calls back into Python can take SIGINT there; its caller then sees a
    SystemError caused by the KeyboardInterrupt (found by a new user: exit 70, no statistics)."""
    from esm.check import vectorised

    def compiled_match(*args, **kwargs):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise SystemError("CPUDispatcher(<function match>) returned a result with an exception set") from exc

    monkeypatch.setattr(vectorised, "state_graph", lambda *a: compiled_match())
    assert main(["check", "--engine", "numpy", str(ROOT / "specs" / "philosophers-live.esm")]) == EXIT_INTERRUPTED
    assert "interrupted while checking linear-time properties" in capsys.readouterr().out
    assert is_interrupt(SystemError("x")) is False


# ---------------------------------------------------------------- a signal while esm loads

def _caught(pid: int, signum: int) -> bool:
    """Whether process `pid` has a handler for `signum` (its SigCgt mask in /proc)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = next((line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:")), "0")
    return bool(int(mask, 16) >> (signum - 1) & 1)


HEAVY = ("numpy", "lark", "esm.lang", "esm.check", "esm.api")
SPY = """
import signal, sys
set_handler = signal.signal
def spy(signum, handler):
    if signum == signal.SIGTERM:
        print(sorted(m for m in sys.modules if m.split(".")[0] in {heavy} or m in {heavy}))
        signal.signal = set_handler
    return set_handler(signum, handler)
signal.signal = spy
sys.argv = ["esm", "check", {spec!r}]
from esm.cli import console
console()
"""


def test_sigterm_is_taken_before_the_heavy_imports(tmp_path):
    """The entry point takes SIGTERM before it loads the language, the checker, numpy or lark
    (a third of a second): found by a new user, a SIGTERM in the first 0.3 s of a command
    killed it with 143 instead of stopping it with 130."""
    heavy = {m for m in HEAVY}
    code = SPY.format(heavy=heavy, spec=str(ROOT / "specs/biped.esm"))
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120)
    assert done.stdout.splitlines()[0] == "[]", done.stdout + done.stderr


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads /proc")
@pytest.mark.parametrize("after", [0.0, 0.02, 0.05, 0.1, 0.2, 0.3])
@pytest.mark.parametrize("command, done", [(["check", "specs/philosophers.esm"], EXIT_VIOLATION),
                                           (["diagram", "specs/biped.esm", "-o", "b.svg"], EXIT_OK),
                                           (["export", "--promela", "specs/biped.esm"], EXIT_OK)],
                         ids=["check", "diagram", "export"])
def test_sigterm_in_the_first_instants_is_an_interrupt(tmp_path, command, done, after):
    """Sent at several instants once the interpreter has started (Python's SIGINT handler is up):
    exit 130 and `interrupted`, at whatever point of the loading it lands (or the command's own
    exit code when it was already done)."""
    import time

    argv = [str(ROOT / a) if a.startswith("specs/") else a for a in command]
    process = subprocess.Popen([*ESM, *argv], cwd=tmp_path, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
    while not _caught(process.pid, signal.SIGINT) and process.poll() is None:
        pass
    while not _caught(process.pid, signal.SIGTERM) and process.poll() is None:
        pass  # the window before this is the interpreter's own start, which no program controls
    time.sleep(after)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode in (EXIT_INTERRUPTED, done), err
    if process.returncode == EXIT_INTERRUPTED:
        assert "interrupted" in err and "Traceback" not in err


def test_a_sigterm_once_the_exit_code_is_decided_does_not_change_it():
    # SIGTERM while the interpreter shuts down (it puts back the default action) killed a
    # finished `esm diagram` with 143: from the decided code on, the signals are held.
    code = ("import importlib, os, signal\n"
            "m = importlib.import_module('esm.cli.main')\n"
            "from esm.cli import signals\n"
            "m.main = lambda argv=None: 0\n"
            "hold = signals.hold\n"
            "def late():\n"
            "    hold()\n"
            "    os.kill(os.getpid(), signal.SIGTERM)\n"
            "signals.hold = late\n"
            "m.console()\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
