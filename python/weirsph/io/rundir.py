"""A run directory claimed for one run at a time, and the space its failure needs.

A run (or a resume) claims its directory before it touches anything in it: it creates
``DIR/run.lock`` atomically (``O_CREAT | O_EXCL``) holding its pid and host.  A second run
into the same directory finds the lock and is refused ("a run is in progress in DIR (pid
N)"); a lock whose process is gone (killed with SIGKILL, a crashed machine) is stale and
taken over.  A directory that holds a run already (a finished one, or the remains of a
killed one) is refused unless the caller says ``overwrite``; only then, and only once the
new run has been built, are the old files removed.

The claim also sets aside ``DIR/run.reserve``, a file of a few MiB written at the start.
A write that fails for want of space (disk full, quota) frees it, so that the run file can
still be closed with status ``failed`` and the last good state checkpointed.
"""

from __future__ import annotations

import errno
import os
import socket
from pathlib import Path

LOCK = "run.lock"
RESERVE = "run.reserve"
#: files of a run in its directory, removed by an overwrite (the XDMF index's temporary too)
RUN_FILES = ("run.h5", "run.xdmf", "run.xdmf.tmp", "checkpoint.h5", "checkpoint.h5.tmp")
#: errno values of a write that failed for want of space
NO_SPACE = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})


class RunDirectoryError(ValueError):
    """A run directory that cannot be claimed: in use, holding a run, or not a directory."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def _read_lock(path: Path) -> tuple[int, str]:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return 0, ""
    fields = dict(line.split("=", 1) for line in text.splitlines() if "=" in line)
    try:
        pid = int(fields.get("pid", "0"))
    except ValueError:
        pid = 0
    return pid, fields.get("host", "")


class RunDirectory:
    """A directory claimed by this process for one run (``claim``); ``release`` gives it back.

    Attributes
    ----------
    path : the directory
    existing : names of the run files already there when it was claimed (kept until
        :meth:`clear_previous`)
    """

    def __init__(self, path: Path, existing: list[str]):
        self.path = path
        self.existing = existing
        self.lock_path = path / LOCK
        self.reserve_path = path / RESERVE
        self.released = False

    @classmethod
    def claim(cls, directory: str | os.PathLike, overwrite: bool = False, resume: bool = False,
              reserve_bytes: int = 4 << 20) -> "RunDirectory":
        """Claim ``directory`` (created if needed) for a new run, or with ``resume`` for
        continuing the run in it.  Raises :class:`RunDirectoryError`, having changed nothing
        on disk but creating the directory, if a live run holds it, or (a new run without
        ``overwrite``) if it holds a run already."""
        text = os.fspath(directory)
        if not text.strip():
            raise RunDirectoryError("--out '': give an output directory (it is created if needed)")
        path = Path(directory)
        if path.exists() and not path.is_dir():
            raise RunDirectoryError(f"{path}: exists and is not a directory")
        path.mkdir(parents=True, exist_ok=True)
        for name in RUN_FILES:   # a run file's name taken by a directory or a device: not a run, not ours to replace
            p = path / name
            if (p.exists() or p.is_symlink()) and not p.is_file():
                what = "a directory" if p.is_dir() else "not a regular file"
                raise RunDirectoryError(f"{p} is {what}, not a run's file: weirsph neither reads nor replaces it "
                                        f"(not even with --overwrite); move it away or give another --out")
        lock = path / LOCK
        me = f"pid={os.getpid()}\nhost={socket.gethostname()}\n"
        for attempt in range(2):
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                pid, host = _read_lock(lock)
                if attempt == 0 and pid and host == socket.gethostname() and not _pid_alive(pid):
                    # stale: its run was killed; take it over (one of two racing claims wins the retry)
                    try:
                        lock.unlink()
                    except FileNotFoundError:
                        pass
                    continue
                where = f"pid {pid}" + (f" on {host}" if host and host != socket.gethostname() else "")
                raise RunDirectoryError(
                    f"a run is in progress in {path} ({where}); wait for it to end or give another --out "
                    f"(if no run is going, remove {lock})"
                ) from None
            with os.fdopen(fd, "w") as f:
                f.write(me)
            break
        self = cls(path, [name for name in RUN_FILES if (path / name).exists()])
        try:
            if not resume and "run.h5" in self.existing and not overwrite:
                raise RunDirectoryError(f"{path} holds a run already ({_describe(path / 'run.h5')}); give "
                                        f"--overwrite to replace it, or another --out")
            self._write_reserve(reserve_bytes)
        except BaseException:
            self.release()
            raise
        return self

    def _write_reserve(self, size: int) -> None:
        """Set aside ``size`` bytes (really written: a sparse file would free nothing)."""
        try:
            with open(self.reserve_path, "wb") as f:
                block = b"\0" * (1 << 20)
                left = size
                while left > 0:
                    f.write(block[: min(left, len(block))])
                    left -= len(block)
                f.flush()
                os.fsync(f.fileno())
        except OSError as e:
            self._unlink(self.reserve_path)
            if e.errno in NO_SPACE:
                raise RunDirectoryError(f"{self.path}: no space to start a run ({e.strerror}: not even the "
                                        f"{size / 2**20:.0f} MiB a failed run needs to close its files)") from None
            raise

    def free_reserve(self) -> bool:
        """Give the reserved space back (a write failed for want of space); whether there was any."""
        return self._unlink(self.reserve_path)

    def fill_reserve(self, data: bytes, path: Path) -> bool:
        """Put ``data`` at ``path`` through the reserve file: written over its blocks (allocated
        when the run started, so no other process can have taken them), cut to its length,
        fsync'ed, then renamed to ``path``. False, with nothing done, without a reserve large
        enough."""
        reserve = self.reserve_path
        if not reserve.is_file() or reserve.stat().st_size < len(data):
            return False
        fd = os.open(reserve, os.O_WRONLY)
        try:
            os.pwrite(fd, data, 0)
            os.ftruncate(fd, len(data))
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(reserve, path)
        return True

    def clear_previous(self) -> None:
        """Remove the files of the run the directory held (an overwrite, once the new run is built)."""
        for name in self.existing:
            self._unlink(self.path / name)
        self.existing = []

    def release(self) -> None:
        """Remove the reserve and the lock (if still ours)."""
        if self.released:
            return
        self.released = True
        self._unlink(self.reserve_path)
        pid, _ = _read_lock(self.lock_path)
        if pid == os.getpid():
            self._unlink(self.lock_path)

    @staticmethod
    def _unlink(path: Path) -> bool:
        try:
            path.unlink()
            return True
        except FileNotFoundError:
            return False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def _describe(run_file: Path) -> str:
    """'status complete, scene X' of a run file, or what it is if not readable."""
    try:
        import h5py

        with h5py.File(run_file, "r", locking=False) as f:
            if f.attrs.get("format") != "weirsph-run":
                return "run.h5 is not a weirsph run file"
            return f"status {f.attrs.get('status', '?')}, scene {f.attrs.get('scene_name', '?')}"
    except (OSError, ValueError):
        return "run.h5 is unreadable"
