"""Output folders that are written whole or not at all, and held by one run at a time.

A run writes every file into a fresh temporary folder beside its target
(``.<name>.tmp-XXXXXX``), then swaps it into place in one step:

* on Linux the swap is ``renameat2(RENAME_EXCHANGE)``, which exchanges the
  two folders atomically, so a reader sees the previous run's complete files or
  the new run's, never a mixture; the old files are then deleted;
* elsewhere (or on a filesystem without the exchange) the old folder is first
  renamed aside, then the new one renamed in; an interruption between the two
  renames leaves the old results beside the target as ``.<name>.old-XXXXXX``.

A run that fails or is interrupted before the swap removes its temporary
folder and leaves the target as it was.  SIGINT is deferred during the swap:
it is raised once the new folder is in place.

While a run holds a folder it holds an exclusive ``flock`` on the lock file
``.<name>.lock`` beside it; a second run that targets the same folder fails at
once with :class:`OutputBusyError` instead of racing.  The lock file is left in
place (deleting it would let two runs hold "the" lock on different files).

Single files (``--html``) are written to a temporary file in the same folder
and moved into place with ``os.replace``.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import os
import shutil
import signal
import tempfile
from pathlib import Path

__all__ = [
    "OutputBusyError",
    "OutputDir",
    "OutputPathError",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_file",
]


class OutputPathError(ValueError):
    """An output path that cannot be written (reported before any work)."""


class OutputBusyError(OutputPathError):
    """The output folder is held by another run."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _describe(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two paths (Linux ``renameat2``); False if unsupported."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    rc = renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


@contextlib.contextmanager
def _sigint_deferred():
    """Hold off SIGINT during the swap; raise KeyboardInterrupt after it if one came.

    A Python handler records the signal instead of interrupting, so the swap
    (and the removal of the old files) completes; the interrupt is then raised
    as usual, after the folder is in place.
    """
    import threading

    if threading.current_thread() is not threading.main_thread():  # handlers live in the main thread
        yield
        return
    caught = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


class OutputDir:
    """An output folder written atomically and held under a lock.

    Use as a context manager: :meth:`open` (on entry) checks the target, takes
    the lock and creates the temporary folder, so a bad ``--output`` is
    reported before any simulation; files are written under :attr:`path`;
    :meth:`commit` swaps them into place; leaving the ``with`` block without
    a commit discards them.

    Parameters
    ----------
    target : path
        The folder the results belong in.  It may exist (its previous content
        is replaced as a whole) but must not be a file.
    flag : str
        The option name used in error messages, e.g. ``"--output"``.

    Examples
    --------
    >>> with OutputDir("out/fig4") as out:          # doctest: +SKIP
    ...     (out.path / "summary.json").write_text("{}")
    ...     out.commit()
    """

    def __init__(self, target, flag: str = "--output"):
        self.target = Path(target)
        self.flag = flag
        self.path: Path | None = None
        self._lock_fd: int | None = None
        self.committed = False

    # ------------------------------------------------------------------ #
    def open(self) -> "OutputDir":
        """Check the target, take its lock and create the temporary folder :attr:`path`.

        The target's parent folder is created if needed; the lock is the file
        ``.<name>.lock`` beside the target, held with ``flock`` until the
        ``with`` block is left.

        Returns
        -------
        OutputDir
            ``self``.

        Raises
        ------
        OutputPathError
            The target is a file, a file lies on the way to it, or its parent
            cannot be created or written in.
        OutputBusyError
            Another run holds the target's lock.
        """
        t = self.target
        if t.exists() and not t.is_dir():
            raise OutputPathError(f"{self.flag} {str(t)!r} exists and is not a folder; give a folder path")
        parent = t.absolute().parent
        _check_no_file_on_the_way(parent, self.flag, t)
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputPathError(f"{self.flag} {str(t)!r}: cannot create its parent folder ({_describe(exc)})") from None
        lock = parent / f".{t.name}.lock"
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise OutputPathError(f"{self.flag} {str(t)!r}: cannot write in {str(parent)!r} ({_describe(exc)})") from None
        try:
            import fcntl

            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise OutputBusyError(
                f"{self.flag} {str(t)!r} is in use by another run; wait for it to finish or choose another folder"
            ) from None
        except ImportError:  # pragma: no cover - non-POSIX: no lock
            pass
        self._lock_fd = fd
        try:
            self.path = Path(tempfile.mkdtemp(prefix=f".{t.name}.tmp-", dir=parent))
            os.chmod(self.path, 0o777 & ~_umask())  # mkdtemp makes it 0700
        except OSError as exc:
            self._release()
            raise OutputPathError(f"{self.flag} {str(t)!r}: cannot write in {str(parent)!r} ({_describe(exc)})") from None
        return self

    def commit(self) -> None:
        """Swap the written folder into place (atomically where the OS allows)."""
        if self.path is None or self.committed:
            raise RuntimeError("OutputDir.commit() needs an open, uncommitted folder")
        with _sigint_deferred():
            t = self.target
            if t.is_dir() and _exchange(self.path, t):
                shutil.rmtree(self.path, ignore_errors=True)  # now holds the previous results
            elif t.is_dir():
                aside = Path(tempfile.mkdtemp(prefix=f".{t.name}.old-", dir=t.absolute().parent))
                os.rename(t, aside / "old")
                os.rename(self.path, t)
                shutil.rmtree(aside, ignore_errors=True)
            else:
                os.rename(self.path, t)
            self.committed = True

    def discard(self) -> None:
        """Remove the temporary folder (no effect after :meth:`commit`)."""
        if self.path is not None and not self.committed:
            shutil.rmtree(self.path, ignore_errors=True)

    def _release(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # closing the descriptor drops the flock
            self._lock_fd = None

    def __enter__(self) -> "OutputDir":
        if self.path is None:
            self.open()
        return self

    def __exit__(self, *exc) -> None:
        try:
            self.discard()
        finally:
            self._release()


def _check_no_file_on_the_way(folder: Path, flag: str, given) -> None:
    for ancestor in [folder, *folder.parents]:
        if ancestor.exists():
            if not ancestor.is_dir():
                raise OutputPathError(f"{flag} {str(given)!r}: {str(ancestor)!r} is a file, not a folder")
            return


def check_output_file(path, flag: str) -> Path:
    """Check, before any work, that a single output file can be written at ``path``.

    The parent folder is created if needed, and a temporary file is created in
    it and removed, so that a read-only place or a path through a file is
    reported now rather than after a long run.

    Parameters
    ----------
    path : str or path-like
        The file to be written.
    flag : str
        The option name used in error messages, e.g. ``"--html"``.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    OutputPathError
        ``path`` is or names a folder, a file lies on the way to it, or its
        folder cannot be written in.
    """
    p = Path(path)
    if p.is_dir():
        raise OutputPathError(f"{flag} {str(p)!r} is a folder; give a file path")
    if str(path).endswith(os.sep):
        raise OutputPathError(f"{flag} {str(path)!r} names a folder; give a file path")
    _check_no_file_on_the_way(p.absolute().parent, flag, path)
    try:
        p.absolute().parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.absolute().parent)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise OutputPathError(f"{flag} {str(p)!r}: cannot write there ({_describe(exc)})") from None
    return p


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``.

    The temporary file is made in ``path``'s folder (which must exist), synced
    to disk, then renamed over ``path``; on any error it is removed and the
    error re-raised, and ``path`` is left as it was.

    Parameters
    ----------
    path : str or path-like
        The file to write.
    data : bytes
        Its new content.
    """
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.absolute().parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically; see :func:`atomic_write_bytes`.

    Parameters
    ----------
    path : str or path-like
        The file to write.
    text : str
        Its new content, encoded as UTF-8.
    """
    atomic_write_bytes(path, text.encode("utf-8"))
