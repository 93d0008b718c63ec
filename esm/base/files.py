"""Reading inputs and writing outputs safely.

Inputs are read to at most MAX_INPUT_BYTES, whatever they are (a file, a pipe, a device). Outputs
are checked before any work (`check_outputs`) and written to a temporary file renamed into place;
an output that exists and is not a regular file (/dev/null, a FIFO, a terminal) is written
directly, since renaming over it would replace the device node with a file."""
from __future__ import annotations

import contextlib
import errno
import os
import shutil
import stat
import tempfile
from pathlib import Path
from typing import IO, Iterator, Sequence

from .errors import InputError, output_error

MAX_INPUT_BYTES = 16 * 1024 * 1024
# A trace file given on the command line (`--trace`) may be larger: a simulator's full history is
# bounded to fit (docs/simulate.md), and a trace is read a step at a time, never as one whole tree.
MAX_TRACE_BYTES = 256 * 1024 * 1024

PathLike = str | os.PathLike


def read_text(path: PathLike, limit: int | None = None) -> str:
    """Read a UTF-8 text file of at most `limit` bytes (MAX_INPUT_BYTES by default), turning
    every failure into an InputError that names the file."""
    p = Path(path)
    try:
        data = _read_capped(p, MAX_INPUT_BYTES if limit is None else limit)
    except FileNotFoundError:
        raise InputError(f"{p}: no such file") from None
    except PermissionError:
        raise InputError(f"{p}: permission denied") from None
    except IsADirectoryError:
        raise InputError(f"{p}: is a directory, not a file") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise InputError(f"{p}:{line}:{col}: file is not UTF-8 text (byte 0x{data[exc.start]:02x})") from None
    return text.lstrip("\ufeff")


def _read_capped(p: Path, limit: int) -> bytes:
    """The bytes of `p`, at most `limit` of them: a regular file by its size, anything else
    (a pipe, /dev/stdin, a device such as /dev/zero) by reading one byte past the limit. A FIFO is
    opened without waiting for a writer, so one that has none is refused instead of hanging."""
    if p.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a directory")
    fifo = stat.S_ISFIFO(os.stat(p).st_mode)
    fd = os.open(p, os.O_RDONLY | (os.O_NONBLOCK if fifo else 0))
    with os.fdopen(fd, "rb") as handle:
        info = os.fstat(fd)
        if stat.S_ISREG(info.st_mode) and info.st_size > limit:
            raise InputError(f"{p}: file is {info.st_size} bytes; the limit is {limit}")
        if fifo:  # with no writer, a blocking read now returns end-of-file at once
            os.set_blocking(fd, True)
        data = handle.read(limit + 1)
    if fifo and not data:
        raise InputError(f"{p}: a FIFO or pipe with nothing to read (no program writes it); start "
                         "the writer first, or pass a regular file")
    if len(data) > limit:
        raise InputError(f"{p}: more than {limit} bytes; the limit is {limit}")
    return data


# ---------------------------------------------------------------- outputs


def _is_special(path: PathLike) -> bool:
    """Whether `path` exists and is neither a regular file nor a directory (a device, a FIFO)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # at least one does not exist yet: compare where they would be
        return os.path.realpath(a) == os.path.realpath(b)


def check_outputs(outputs: Sequence[tuple[str, PathLike]], inputs: Sequence[tuple[str, PathLike]]) -> None:
    """Refuse, before any work, an output that cannot be written (a directory, a missing or
    read-only directory), that is one of the inputs, or that another output also names. Each
    entry is (what it is, e.g. "--trace-out", path); None paths are skipped."""
    seen: list[tuple[str, Path]] = []
    for label, raw in outputs:
        if raw is None:
            continue
        path = Path(raw)
        _check_writable(label, path)
        if _is_special(path):  # /dev/null may be every output at once, and is never an input
            continue
        for other_label, other in [(lb, Path(p)) for lb, p in inputs if p is not None] + seen:
            if _same_file(path, other):
                raise InputError(f"{label} {path}: is also {other_label}; writing it would overwrite "
                                 "that file. Choose another output name")
        seen.append((label, path))


def _check_writable(label: str, path: Path) -> None:
    if path.is_dir():
        raise InputError(f"{label} {path}: is a directory; give a file name")
    if _is_special(path):
        if not os.access(path, os.W_OK):
            raise InputError(f"{label} {path}: permission denied")
        return
    directory = path.parent
    if not directory.is_dir():
        raise InputError(f"{label} {path}: directory {directory} does not exist")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise InputError(f"{label} {path}: cannot write in directory {directory} (permission denied)")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def writing(path: PathLike) -> Iterator[None]:
    """Turn a failure to write `path` (a full disk, a quota, a device that refuses: an OSError
    from the writes inside) into an OutputError that names it: an environment fault, never "a
    bug in esm"."""
    try:
        yield
    except BrokenPipeError:  # a FIFO's reader gone: the command line handles it (quietly)
        raise
    except OSError as exc:
        raise output_error(str(path), exc) from None


def publish(tmp: PathLike, target: PathLike) -> None:
    """Put a finished temporary file into place, with the permissions a new file would get
    (mkstemp makes its files owner-only): renamed over a regular file, copied into anything else
    (a device such as /dev/null, a FIFO), which renaming would replace."""
    if _is_special(target):
        try:
            with writing(target), open(tmp, "rb") as source, open(target, "wb") as out:
                shutil.copyfileobj(source, out)
        finally:
            os.unlink(tmp)
        return
    os.chmod(tmp, 0o666 & ~_umask())
    try:
        os.replace(tmp, target)
    except IsADirectoryError:
        raise InputError(f"{target}: is a directory; give a file name") from None


@contextlib.contextmanager
def atomic_output(path: PathLike, mode: str = "w") -> Iterator[IO]:
    """Open a temporary file beside `path`; on success rename it into place, on failure remove it.
    An existing non-regular `path` (/dev/null, a FIFO) is opened and written directly."""
    encoding = {} if "b" in mode else {"encoding": "utf-8"}
    if _is_special(path):
        with writing(path), open(path, mode, **encoding) as handle:
            yield handle
        return
    fd, tmp = tempfile.mkstemp(prefix=f".{Path(path).name}.", suffix=".part", dir=_directory_of(path))
    try:
        with writing(path), os.fdopen(fd, mode, **encoding) as handle:
            yield handle
        publish(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _directory_of(path: PathLike) -> Path:
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise InputError(f"{target}: directory {directory} does not exist")
    return directory


def temporary_sibling(path: PathLike) -> Path:
    """A fresh temporary path beside `path` with the same suffix, for writers that need a file name
    (e.g. video encoders); put it into place with `publish` when done. For a non-regular `path`
    (/dev/null) it is in the temporary directory instead, whence `publish` copies it."""
    target = Path(path)
    directory = None if _is_special(target) else _directory_of(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix, dir=directory)
    os.close(fd)
    return Path(tmp)


@contextlib.contextmanager
def atomic_path(path: PathLike) -> Iterator[Path]:
    """A temporary path beside `path` (same suffix) for writers that need a file name, such as
    image and video encoders; published into place on success, removed on failure."""
    tmp = temporary_sibling(path)
    try:
        with writing(path):
            yield tmp
        publish(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


# ---------------------------------------------------------------- the user's private cache


def user_cache_dir() -> Path | None:
    """$XDG_CACHE_HOME/esm, or ~/.cache/esm: created owner-only if missing. A relative
    XDG_CACHE_HOME is ignored, as the XDG spec asks (it would name a different place in every
    working directory). None when there is no home to put it in."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    try:
        root = Path(base) if os.path.isabs(base) else Path.home() / ".cache"
        directory = root / "esm"
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
    except (OSError, RuntimeError):
        return None
    return directory


def _private(info: os.stat_result) -> bool:
    """Owned by this user and writable by no one else: nobody else can have put its content."""
    return info.st_uid == os.geteuid() and not info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


@contextlib.contextmanager
def _private_directory(directory: Path) -> Iterator[int | None]:
    """A descriptor of `directory` if it is private (checked on the descriptor itself, so a
    directory swapped in after the check is never used), else None."""
    try:
        fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        yield None
        return
    try:
        yield fd if _private(os.fstat(fd)) else None
    finally:
        os.close(fd)


def read_private(directory: Path, name: str) -> bytes | None:
    """The bytes of `directory/name` if both it and the directory are private to this user (a
    cache whose content decides what code runs must not be writable by anyone else); else None."""
    with _private_directory(directory) as dir_fd:
        if dir_fd is None:
            return None
        try:
            fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW, dir_fd=dir_fd)
        except OSError:
            return None
        with os.fdopen(fd, "rb") as handle:
            info = os.fstat(fd)
            if not (stat.S_ISREG(info.st_mode) and _private(info)) or info.st_size > MAX_INPUT_BYTES:
                return None
            return handle.read()


def write_private(directory: Path, name: str, data: bytes) -> None:
    """Store `data` as `directory/name`, owner-only, if the directory is private; a cache that
    cannot be written is no error, so every failure is ignored."""
    with _private_directory(directory) as dir_fd:
        if dir_fd is None:
            return
        tmp = f".{name}.{os.getpid()}.part"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600, dir_fd=dir_fd)
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
            os.replace(tmp, name, src_dir_fd=dir_fd, dst_dir_fd=dir_fd)
        except OSError:
            with contextlib.suppress(OSError):
                os.unlink(tmp, dir_fd=dir_fd)
