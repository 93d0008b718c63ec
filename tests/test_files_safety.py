"""What esm reads and writes, as an attacker or a careless user would try it: the parser cache
runs no planted pickle, inputs are capped whatever they are, outputs never overwrite an input,
never replace a device or FIFO by a file, and are checked before any work."""
from __future__ import annotations

import os
import pickle
import stat
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from esm.base import files
from esm.base.files import MAX_INPUT_BYTES
from esm.cli import main
from esm.cli.exits import EXIT_INPUT, EXIT_OK, EXIT_VIOLATION
from esm.lang import parse

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs/biped.esm"
VIOLATED = ROOT / "specs/philosophers.esm"
GAIT = ROOT / "gaits/biped.toml"


# ---------------------------------------------------------------- the parser cache


class Planted:
    """A pickle that, when loaded, makes the directory `marker`: proof that its code ran."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (os.mkdir, (self.marker,))


@pytest.fixture
def cache_home(tmp_path, monkeypatch):
    """XDG_CACHE_HOME and HOME in tmp_path; returns a function planting a pickle in a cache dir."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    marker = tmp_path / "planted-code-ran"
    grammar = Path(parse.__file__).with_name("grammar.lark").read_text(encoding="utf-8")

    def plant(directory: Path, dir_mode: int = 0o700, file_mode: int = 0o600) -> Path:
        directory.mkdir(parents=True, exist_ok=True)
        directory.chmod(dir_mode)
        cache = directory / parse._cache_name(grammar)
        cache.write_bytes(pickle.dumps(Planted(marker)))
        cache.chmod(file_mode)
        return cache

    plant.marker = marker
    return plant


def build_parser():
    parser = parse._parser.__wrapped__()  # not the process's memoised one
    assert parser.parse("esm A {\n  activity x : {S} = S\n}\n") is not None
    return parser


def test_a_private_cache_is_loaded(cache_home, tmp_path):
    """The premise of the other tests: the cache is a pickle, and a private one is loaded."""
    cache_home(tmp_path / "cache/esm")
    build_parser()
    assert cache_home.marker.exists()


@pytest.mark.parametrize("dir_mode, file_mode", [(0o777, 0o600), (0o770, 0o600), (0o700, 0o666),
                                                 (0o700, 0o620)])
def test_cache_writable_by_others_is_not_loaded(cache_home, tmp_path, dir_mode, file_mode):
    cache_home(tmp_path / "cache/esm", dir_mode, file_mode)
    build_parser()
    assert not cache_home.marker.exists()


def test_cache_file_owned_by_someone_else_is_not_loaded(cache_home, tmp_path):
    cache = cache_home(tmp_path / "cache/esm")
    try:
        os.chown(cache, os.geteuid() + 1000, -1)
    except PermissionError:
        pytest.skip("only root can give a file away")
    build_parser()
    assert not cache_home.marker.exists()


def test_relative_xdg_cache_home_is_ignored(cache_home, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("XDG_CACHE_HOME", "relative")
    cache_home(tmp_path / "relative/esm")
    build_parser()
    assert not cache_home.marker.exists()
    written = list((tmp_path / "home/.cache/esm").iterdir())  # the default place instead
    assert len(written) == 1 and stat.S_IMODE(written[0].stat().st_mode) == 0o600


def test_cache_is_written_owner_only_and_reused(cache_home, tmp_path):
    build_parser()
    directory = tmp_path / "cache/esm"
    (cache,) = directory.iterdir()
    assert stat.S_IMODE(directory.stat().st_mode) == 0o700
    assert stat.S_IMODE(cache.stat().st_mode) == 0o600
    before = cache.stat().st_mtime_ns
    build_parser()
    assert cache.stat().st_mtime_ns == before


def test_a_damaged_cache_is_rebuilt(cache_home, tmp_path):
    build_parser()
    (cache,) = (tmp_path / "cache/esm").iterdir()
    cache.write_bytes(b"not a pickle")
    build_parser()
    assert cache.read_bytes() != b"not a pickle"


# ---------------------------------------------------------------- inputs


def check(capsys, *argv) -> tuple[int, str, str]:
    code = main(["check", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="needs /dev/zero")
def test_an_endless_device_is_capped(capsys):
    code, out, err = check(capsys, "/dev/zero")
    assert code == EXIT_INPUT and out == ""
    assert err.strip() == f"esm: error: /dev/zero: more than {MAX_INPUT_BYTES} bytes; the limit is {MAX_INPUT_BYTES}"


def test_a_pipe_is_read_and_capped(tmp_path):
    esm = [sys.executable, "-m", "esm", "check", "/dev/stdin", "-q"]
    done = subprocess.run(esm, input=SPEC.read_bytes(), capture_output=True, timeout=60)
    assert done.returncode == EXIT_OK, done.stderr
    big = subprocess.Popen(["head", "-c", str(MAX_INPUT_BYTES + 10), "/dev/zero"], stdout=subprocess.PIPE)
    done = subprocess.run(esm, stdin=big.stdout, capture_output=True, text=True, timeout=60)
    big.stdout.close()
    big.wait()
    assert done.returncode == EXIT_INPUT and "more than 16777216 bytes" in done.stderr


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_without_writer_is_refused_not_waited_for(tmp_path):
    fifo = tmp_path / "spec.esm"
    os.mkfifo(fifo)
    done = subprocess.run([sys.executable, "-m", "esm", "check", str(fifo)], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == EXIT_INPUT
    assert done.stderr.strip().startswith(f"esm: error: {fifo}: a FIFO or pipe with nothing to read")


# ---------------------------------------------------------------- outputs


def test_trace_out_naming_the_spec_is_refused(capsys, tmp_path):
    spec = tmp_path / "spec.esm"
    spec.write_bytes(VIOLATED.read_bytes())
    (tmp_path / "link.json").symlink_to(spec)
    for name in ("spec.esm", "./spec.esm", "link.json"):
        code, out, err = check(capsys, spec, "--trace-out", tmp_path / name)
        assert code == EXIT_INPUT and out == "" and "is also the spec" in err
    assert spec.read_bytes() == VIOLATED.read_bytes()


def test_output_that_is_a_directory_is_refused_before_the_search(capsys, tmp_path):
    code, out, err = check(capsys, VIOLATED, "--trace-out", tmp_path)
    assert code == EXIT_INPUT and out == ""
    assert err.strip() == f"esm: error: --trace-out {tmp_path}: is a directory; give a file name"


def test_output_in_a_missing_directory_is_refused(capsys, tmp_path):
    code, _, err = check(capsys, VIOLATED, "--trace-out", tmp_path / "no" / "t.json")
    assert code == EXIT_INPUT and f"directory {tmp_path / 'no'} does not exist" in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_output_in_a_read_only_directory_is_refused(capsys, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    code, _, err = check(capsys, VIOLATED, "--trace-out", locked / "t.json")
    assert code == EXIT_INPUT and "permission denied" in err


class FifoReader(threading.Thread):
    """Reads `fifo` in the background; `data` is everything read once the writer closes."""

    def __init__(self, fifo: Path):
        super().__init__(daemon=True)
        self.fifo, self.data = fifo, b""
        self.start()

    def run(self) -> None:
        with open(self.fifo, "rb") as handle:
            self.data = handle.read()


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_output_is_written_into_not_replaced(capsys, tmp_path):
    """The same path as /dev/null (a device renaming would replace) without touching /dev."""
    fifo = tmp_path / "trace.json"
    os.mkfifo(fifo)
    reader = FifoReader(fifo)
    code, _, _ = check(capsys, VIOLATED, "--trace-out", fifo)
    reader.join(30)
    assert code == EXIT_VIOLATION and stat.S_ISFIFO(fifo.stat().st_mode)
    assert b'"format": "esm-trace/1"' in reader.data
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trace.json"]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_an_animation_into_a_fifo_is_copied_into_it(tmp_path, capsys):
    fifo = tmp_path / "walk.gif"
    os.mkfifo(fifo)
    reader = FifoReader(fifo)
    code = main(["animate", str(SPEC), "--gait", str(GAIT), "-o", str(fifo), "--duration", "0.5",
                 "--fps", "4", "--size", "64x64", "-q"])
    reader.join(30)
    assert code == EXIT_OK and stat.S_ISFIFO(fifo.stat().st_mode) and reader.data.startswith(b"GIF89a")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.gif"]


@pytest.mark.parametrize("outputs, message", [
    (["-o", "{tmp}/w.gif", "--footfall", "{tmp}/w.gif"], "--footfall {tmp}/w.gif: is also -o"),
    (["-o", "{tmp}/w.gif", "--trace-out", "{gait}"], "--trace-out {gait}: is also --gait"),
    (["-o", "{spec}.gif", "--trace-out", "{spec}"], "--trace-out {spec}: is also the spec"),
    (["-o", "{tmp}"], "-o {tmp}: is a directory"),
    (["-o", "{tmp}/w.gif", "--trace", "{tmp}/t.json", "--trace-out", "{tmp}/t.json"],
     "--trace-out {tmp}/t.json: is also --trace"),
])
def test_animate_outputs_are_checked_before_the_walk(tmp_path, capsys, outputs, message):
    spec, gait = tmp_path / "biped.esm", tmp_path / "biped.toml"
    spec.write_bytes(SPEC.read_bytes())
    gait.write_bytes(GAIT.read_bytes())
    (tmp_path / "t.json").write_text("{}")
    names = {"tmp": tmp_path, "spec": spec, "gait": gait}
    argv = [a.format(**names) for a in outputs]
    if argv[1] == str(tmp_path):  # -o a directory: give it a suffix esm accepts
        argv[1] = str(tmp_path / "d.gif")
        (tmp_path / "d.gif").mkdir()
        message = message.replace("{tmp}", "{tmp}/d.gif")
    code = main(["animate", str(spec), "--gait", str(gait), *argv, "--duration", "0.5", "--fps", "4",
                 "--size", "64x64"])
    err = capsys.readouterr().err
    assert code == EXIT_INPUT and f"esm: error: {message.format(**names)}" in err
    assert spec.read_bytes() == SPEC.read_bytes() and gait.read_bytes() == GAIT.read_bytes()


@pytest.mark.parametrize("output", ["x.dot", "x.svg"])
def test_diagram_never_overwrites_its_spec(tmp_path, capsys, output):
    """`-o x.dot` is the spec; `-o x.svg` would write its source as x.dot beside it."""
    spec = tmp_path / "x.dot"
    spec.write_bytes(SPEC.read_bytes())
    code = main(["diagram", str(spec), "-o", str(tmp_path / output)])
    assert code == EXIT_INPUT and "is also the spec" in capsys.readouterr().err
    assert spec.read_bytes() == SPEC.read_bytes()


@pytest.mark.parametrize("argv", [["-o", "{spec}"], []], ids=["-o the spec", "default name"])
def test_export_never_overwrites_its_spec(tmp_path, capsys, monkeypatch, argv):
    """`-o same.esm`, or a spec named same.pml whose default output is itself."""
    spec = tmp_path / ("same.esm" if argv else "same.pml")
    spec.write_bytes(SPEC.read_bytes())
    monkeypatch.chdir(tmp_path)
    code = main(["export", str(spec), "--promela", *[a.format(spec=spec) for a in argv]])
    assert code == EXIT_INPUT and "is also the spec" in capsys.readouterr().err
    assert spec.read_bytes() == SPEC.read_bytes()


def test_same_device_may_be_every_output(tmp_path, capsys):
    if not Path(os.devnull).exists():
        pytest.skip("no /dev/null")
    files.check_outputs([("-o", os.devnull), ("--footfall", os.devnull)], [("the spec", SPEC)])


# ---------------------------------------------------------------- the GIF is streamed


def test_gif_frames_are_written_as_they_come(tmp_path):
    """Each frame reaches the file before the next one is drawn (one frame behind, to merge
    repeats), so memory holds one frame however long the animation."""
    import imageio.v3 as iio

    from esm.drawing.render import _gif_palette, _palette_indices, write_animation

    noise = np.random.default_rng(7).integers(0, 256, (40, 96, 96, 4), dtype=np.uint8)
    written = []

    def frame(i: int) -> np.ndarray:
        (part,) = tmp_path.glob(".walk.*.gif")
        written.append(part.stat().st_size)
        return noise[i]

    write_animation(tmp_path / "walk.gif", frame, len(noise), 10.0)
    assert written[-1] > (tmp_path / "walk.gif").stat().st_size * 0.8
    frames = iio.imread(tmp_path / "walk.gif", index=None)
    palette, _ = _gif_palette()
    assert frames.shape == (40, 96, 96, 3)
    assert all((f == palette[_palette_indices(n)]).all() for f, n in zip(frames, noise))


# ---------------------------------------------------------------- a full disk

FULL = Path("/dev/full")
needs_dev_full = pytest.mark.skipif(not FULL.exists(), reason="needs /dev/full")
PLANT = ROOT / "specs/biped-plant.esm"


def esm_run(*argv: str, cwd: Path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            prelude: str = "") -> subprocess.CompletedProcess:
    """`esm ARGV` in a fresh process (after `prelude`, Python run first in that process)."""
    code = f"{prelude}\nimport sys\nsys.argv = ['esm', *{list(argv)!r}]\nfrom esm.cli import console\nconsole()\n"
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, stdout=stdout, stderr=stderr,
                          text=True, timeout=300)


FULL_MESSAGE = "cannot write: no space left on device"


def _verdict_then_error(err: str) -> str:
    """stderr of a check whose stdout was refused: the report, then the error line."""
    *report, last = err.rstrip("\n").split("\n")
    assert last.startswith("esm: error: stdout: " + FULL_MESSAGE), err
    return "\n".join(report)


@needs_dev_full
@pytest.mark.parametrize("spec, code", [(VIOLATED, EXIT_VIOLATION), (SPEC, EXIT_INPUT)],
                         ids=["violated", "holds"])
def test_check_into_a_full_stdout_prints_the_verdict_on_stderr(tmp_path, spec, code):
    """Found by a new user: `esm check … > /dev/full` was exit 70, "a bug in esm", and the
    violation found was lost. Now the report goes to stderr, exit 1 with a violation, else 2."""
    with FULL.open("w") as full:
        done = esm_run("check", str(spec), cwd=tmp_path, stdout=full)
    assert done.returncode == code, done.stderr
    report = _verdict_then_error(done.stderr)
    assert ("deadlock" in report and "Phil[0]" in report) if code == EXIT_VIOLATION else "holds" in report
    assert "internal error" not in done.stderr


@needs_dev_full
def test_check_json_into_a_full_stdout_prints_the_json_on_stderr(tmp_path):
    import json

    with FULL.open("w") as full:
        done = esm_run("check", "--json", str(VIOLATED), cwd=tmp_path, stdout=full)
    assert done.returncode == EXIT_VIOLATION, done.stderr
    assert json.loads(_verdict_then_error(done.stderr))["deadlock"] is not None


@needs_dev_full
def test_check_with_a_full_stderr_still_reports_on_stdout(tmp_path):
    """The reverse: notes and progress cannot be shown; the report and the exit code stand."""
    with FULL.open("w") as full:
        done = esm_run("check", str(VIOLATED), cwd=tmp_path, stderr=full)
    assert done.returncode == EXIT_VIOLATION and "deadlock" in done.stdout
    with FULL.open("w") as full:  # an error that cannot be printed keeps its exit code
        assert esm_run("check", "no-such.esm", cwd=tmp_path, stderr=full).returncode == EXIT_INPUT


@needs_dev_full
def test_trace_out_to_a_full_device_keeps_the_verdict(tmp_path):
    done = esm_run("check", str(VIOLATED), "--trace-out", str(FULL), cwd=tmp_path)
    assert done.returncode == EXIT_VIOLATION and "deadlock" in done.stdout
    assert done.stderr.strip() == f"esm: error: {FULL}: {FULL_MESSAGE}; free some space or write it elsewhere"


# Every command's outputs: (argv, the output refused first). On a full device, each output named
# is a link to /dev/full (with the .dot source a diagram writes beside its picture).
OUTPUTS = [
    (["export", "--promela", str(SPEC), "-o", "full.pml"], "full.pml"),
    (["diagram", str(SPEC), "-o", "full.dot"], "full.dot"),
    (["diagram", str(SPEC), "--product", "-o", "full.svg"], "full.dot"),
    (["animate", str(SPEC), "--gait", str(GAIT), "--duration", "0.3", "--fps", "5", "-o", "full.gif"],
     "full.gif"),
    (["synthesize", str(PLANT), "-o", "full.esm"], "full.esm"),
]
OUTPUT_IDS = ["export", "diagram", "diagram-product", "animate", "synthesize"]


@needs_dev_full
@pytest.mark.parametrize("argv, refused", OUTPUTS, ids=OUTPUT_IDS)
def test_every_output_onto_a_full_device_is_an_output_error(tmp_path, argv, refused):
    for name in {argv[-1], refused}:
        (tmp_path / name).symlink_to(FULL)
    done = esm_run(*argv, cwd=tmp_path)
    assert done.returncode == EXIT_INPUT, done.stderr
    assert f"esm: error: {refused}: {FULL_MESSAGE}" in done.stderr and "internal error" not in done.stderr


@needs_dev_full
def test_export_to_a_full_stdout_is_an_output_error(tmp_path):
    with FULL.open("w") as full:
        done = esm_run("export", "--promela", str(SPEC), "-o", "-", cwd=tmp_path, stdout=full)
    assert done.returncode == EXIT_INPUT and f"esm: error: stdout: {FULL_MESSAGE}" in done.stderr


# A full disk faked: every file opened for writing in the working directory refuses its writes
# with ENOSPC, as a real full disk does (whatever writes it: esm, the GIF encoder, imageio).
FAKE_FULL_DISK = """
import builtins, errno, os
HERE = os.getcwd()
real_open, real_fdopen = builtins.open, os.fdopen


class Full:
    def __init__(self, handle):
        self._handle = handle

    def write(self, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._handle.close()

    def __getattr__(self, name):
        return getattr(self._handle, name)


def here(name):
    return os.path.abspath(os.fsdecode(name)).startswith(HERE + os.sep)


def fake_open(file, mode="r", *args, **kwargs):
    handle = real_open(file, mode, *args, **kwargs)
    return Full(handle) if set(mode) & set("wax+") and not isinstance(file, int) and here(file) else handle


def fake_fdopen(fd, mode="r", *args, **kwargs):
    handle = real_fdopen(fd, mode, *args, **kwargs)
    return Full(handle) if set(mode) & set("wax+") and here(os.readlink(f"/proc/self/fd/{fd}")) else handle


builtins.open, os.fdopen = fake_open, fake_fdopen
"""

needs_proc = pytest.mark.skipif(not Path("/proc/self/fd").exists(), reason="reads /proc")


@needs_proc
def test_trace_out_onto_a_full_disk_keeps_the_verdict_and_leaves_no_file(tmp_path):
    done = esm_run("check", str(VIOLATED), "--trace-out", "t.json", cwd=tmp_path, prelude=FAKE_FULL_DISK)
    assert done.returncode == EXIT_VIOLATION and "deadlock" in done.stdout
    assert f"esm: error: t.json: {FULL_MESSAGE}" in done.stderr
    assert list(tmp_path.iterdir()) == []  # no partial file, no temporary left


@needs_proc
@pytest.mark.parametrize("argv, refused", OUTPUTS, ids=OUTPUT_IDS)
def test_every_output_onto_a_full_disk_is_an_output_error(tmp_path, argv, refused):
    done = esm_run(*argv, cwd=tmp_path, prelude=FAKE_FULL_DISK)
    assert done.returncode == EXIT_INPUT, done.stderr
    assert f"esm: error: {refused}: {FULL_MESSAGE}" in done.stderr and "internal error" not in done.stderr
    assert list(tmp_path.iterdir()) == []
