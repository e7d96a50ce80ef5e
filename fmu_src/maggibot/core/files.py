"""Writing output files safely: only over regular files we own, atomically, under a lock.

Every writer of the package (logs, CSV, figures, FMUs) goes through these, so that no command
replaces a device, a FIFO, a directory or a symlink given as its output, no failure leaves a
0-byte or truncated file under the final name, and two runs on one output do not interleave:

* :func:`check_replaceable` refuses a path that exists and is not a regular file owned by us;
* :func:`atomic_output` writes a private temporary beside the target and renames it over the
  target only when the block finished without an exception;
* :func:`output_lock` takes an exclusive ``fcntl`` lock on ``<target>.lock`` (holding the pid of
  the run) and refuses at once, naming the other run's pid, when another process holds it.

Every refusal is an :class:`OutputError` (a :class:`MaggibotError`) whose one-line message
names the path.  Standard library only: the FMUs bundle the core package.
"""

from __future__ import annotations

import errno
import os
import stat
import sys
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import IO, Any

from .errors import MaggibotError


class OutputError(MaggibotError):
    """An output path that cannot or must not be written; the message names the path."""


class InputFileError(MaggibotError):
    """An input file that cannot be read as text; the message starts with the path."""


def read_text_file(path: Path | str, limit: int) -> str:
    """The UTF-8 text of regular file ``path`` of at most ``limit`` bytes (a FIFO or /dev/zero
    would never end); InputFileError naming the path otherwise."""
    try:
        # non-blocking open: opening a FIFO without a writer would wait for ever
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as fh:
            st = os.fstat(fh.fileno())
            if not stat.S_ISREG(st.st_mode):
                raise InputFileError(f"{str(path)!r}: is {_kind(st.st_mode)}, not a regular text file")
            if st.st_size > limit:
                raise InputFileError(
                    f"{str(path)!r}: {st.st_size} bytes; the limit is {limit} bytes for this kind of file"
                )
            raw = fh.read(limit + 1)
    except OSError as exc:
        raise InputFileError(f"{str(path)!r}: cannot read: {exc.strerror}") from None
    if len(raw) > limit:
        raise InputFileError(f"{str(path)!r}: more than {limit} bytes; the limit for this kind of file")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(
            f"{str(path)!r}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})"
        ) from None


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def describe_os_error(path: Path | str, exc: OSError) -> str:
    """One line for an OSError on ``path`` (``path: reason``)."""
    reason = exc.strerror or type(exc).__name__
    if exc.errno == errno.ENOSPC:
        reason = "no space left on the device"
    return f"{path}: cannot write: {reason}"


def check_replaceable(path: Path | str, what: str = "output") -> bool:
    """Whether ``path`` exists; raise OutputError if it exists and is not ours to replace.

    Ours: a regular file (not a symlink, device, FIFO, socket or directory) owned by this user.
    """
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return False
    except NotADirectoryError:
        raise OutputError(f"{what} {path}: a parent of it is not a directory") from None
    except OSError as exc:
        raise OutputError(describe_os_error(path, exc)) from None
    if not stat.S_ISREG(st.st_mode):
        raise OutputError(f"{what} {path}: exists and is {_kind(st.st_mode)}; refusing to replace it")
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        raise OutputError(
            f"{what} {path}: exists and belongs to another user (uid {st.st_uid}); refusing to replace it"
        )
    return True


def ensure_parent(path: Path | str, what: str = "output") -> None:
    """Create the folder of ``path`` if needed; one-line OutputError if that is impossible."""
    parent = Path(path).parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{what} {path}: {parent} exists and is not a directory") from None
    except NotADirectoryError:
        raise OutputError(f"{what} {path}: a parent of it is not a directory") from None
    except OSError as exc:
        raise OutputError(f"{what} {path}: cannot create the folder {parent}: {exc.strerror}") from None


@contextmanager
def _removed_on_failure(tmp: Path | str, path: Path | str) -> Iterator[None]:
    """Remove the temporary ``tmp`` if the block fails; an OSError becomes an OutputError on ``path``."""
    try:
        yield
    except OSError as exc:
        with suppress(OSError):
            os.unlink(tmp)
        raise OutputError(describe_os_error(path, exc)) from None
    except BaseException:
        with suppress(OSError):
            os.unlink(tmp)
        raise


def replace_checked(tmp: Path | str, path: Path | str, what: str = "output") -> None:
    """``os.replace(tmp, path)`` after :func:`check_replaceable` (``tmp`` is removed on refusal)."""
    with _removed_on_failure(tmp, path):
        check_replaceable(path, what)
        os.replace(tmp, path)


@contextmanager
def atomic_output(
    path: Path | str, mode: str = "wb", what: str = "output", **open_kw: Any
) -> Iterator[IO[Any]]:
    """A file object on a private temporary beside ``path``, renamed over it on success.

    On an exception in the block the temporary is removed and ``path`` is left as it was.
    """
    path = Path(path)
    check_replaceable(path, what)
    ensure_parent(path, what)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise OutputError(describe_os_error(path, exc)) from None
    with _removed_on_failure(tmp, path), os.fdopen(fd, mode, **open_kw) as fh:
        yield fh
        fh.flush()
        os.fsync(fh.fileno())
    replace_checked(tmp, path, what)


def atomic_write(path: Path | str, data: bytes | str, what: str = "output") -> None:
    """Write ``data`` (str as UTF-8) to ``path`` atomically (see :func:`atomic_output`)."""
    raw = data.encode("utf-8") if isinstance(data, str) else data
    with atomic_output(path, "wb", what) as fh:
        fh.write(raw)


def atomic_save(path: Path | str, save: Callable[[Path], object], what: str = "output") -> None:
    """Have ``save(tmp)`` write a temporary beside ``path`` (e.g. ``savefig``), then rename it."""
    path = Path(path)
    check_replaceable(path, what)
    ensure_parent(path, what)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp{path.suffix}")
    with _removed_on_failure(tmp, path):
        save(tmp)
    replace_checked(tmp, path, what)


def lock_path(path: Path | str) -> Path:
    """The lock file of output ``path``: ``<path>.lock``."""
    p = Path(path)
    return p.with_name(p.name + ".lock")


@contextmanager
def output_lock(path: Path | str, what: str = "output") -> Iterator[Path]:
    """Hold an exclusive lock on ``<path>.lock`` for the block; refuse at once if another run has it.

    The lock file holds the pid and command line of its holder and is removed on release.  Where
    ``fcntl`` does not exist (Windows) the block runs without a lock.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield lock_path(path)
        return
    lp = lock_path(path)
    ensure_parent(Path(path), what)  # the lock lies beside the output: name the output
    for _ in range(100):  # retried only when the holder removed the file between our open and lock
        try:
            flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
            fd = os.open(lp, flags, 0o644)
        except OSError as exc:
            raise OutputError(f"{what} {path}: cannot create the lock file {lp}: {exc.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = b""
            with suppress(OSError):
                holder = os.pread(fd, 200, 0)
            os.close(fd)
            who = holder.decode("utf-8", "replace").strip() or "pid unknown"
            raise OutputError(
                f"{what} {path}: another run is writing it ({who}; lock {lp}); "
                "wait for it to end or choose another output"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lp).st_ino
        except OSError:
            same = False
        if same:
            break
        os.close(fd)
    else:  # pragma: no cover - a lock file replaced 100 times in a row
        raise OutputError(f"{what} {path}: the lock file {lp} keeps changing")
    try:
        os.ftruncate(fd, 0)
        cmd = " ".join(os.path.basename(a) if i == 0 else a for i, a in enumerate(sys.argv))[:150]
        os.pwrite(fd, f"pid {os.getpid()}: {cmd}\n".encode(), 0)
        yield lp
    finally:
        with suppress(OSError):
            os.unlink(lp)
        os.close(fd)
