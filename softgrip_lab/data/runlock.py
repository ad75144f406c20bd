"""The lock of a run directory: one writer at a time (a run or a resume), and a space reserve.

The lock is an exclusive ``flock`` on ``<run dir>/.sglab.lock``, a file that also holds the
writer's pid. A new run creates that file exclusively (``O_EXCL``), so creating it is the claim
on the folder: two runs into one ``--out`` cannot both pass the emptiness check. The kernel drops
the lock when its holder dies, even by ``kill -9``, so a stale pid never blocks a resume.

While a writer holds the lock it also keeps ``.sglab.reserve``, a few hundred kB of ballast. When
the disk fills up, the reserve is deleted, which leaves room to record the run as ``failed``.
"""

from __future__ import annotations

import contextlib
import errno
import os
from pathlib import Path

from softgrip_lab.core.errors import ConfigError, DiskFull

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: the exclusive creation still claims new runs
    fcntl = None  # type: ignore[assignment]

LOCK_NAME = ".sglab.lock"
RESERVE_NAME = ".sglab.reserve"
RESERVE_BYTES = 256 * 1024
_FULL = (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC))


def disk_full(exc: OSError, path: Path | str, run_dir: Path | str) -> OSError | DiskFull:
    """``exc`` as a :class:`DiskFull` when the disk or quota is full (the reserve is freed)."""
    if exc.errno not in _FULL:
        return exc
    release_reserve(run_dir)
    return DiskFull(
        f"no space left on device while writing {path}; the run stopped. Free some "
        f"space, then continue it with: sglab run --resume {run_dir}"
    )


def release_reserve(run_dir: Path | str) -> None:
    """Delete the run's space reserve (once the disk is full, or when the writer is done)."""
    with contextlib.suppress(OSError):
        (Path(run_dir) / RESERVE_NAME).unlink()


def _in_use(run_dir: Path, fd: int) -> ConfigError:
    """The refusal of a second writer, naming the holder's pid when it has written it."""
    pid = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    who = f"process {pid}" if pid.isdigit() else "another process"
    return ConfigError(
        f"run directory {run_dir} is in use by {who}; wait for it to end (or stop it) and try again"
    )


class RunLock:
    """An exclusive lock on a run directory, held by the one process that writes it."""

    def __init__(self, run_dir: Path, fd: int) -> None:
        self.dir = Path(run_dir)
        self._fd: int | None = fd

    @classmethod
    def create(cls, run_dir: Path | str) -> RunLock:
        """Claim a new run directory: its lock file is created exclusively (FileExistsError)."""
        run = Path(run_dir)
        fd = os.open(run / LOCK_NAME, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o666)
        return cls._locked(run, fd)

    @classmethod
    def acquire(cls, run_dir: Path | str) -> RunLock:
        """Lock an existing run directory; ConfigError when another process holds it."""
        run = Path(run_dir)
        try:
            fd = os.open(run / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as exc:
            raise ConfigError(f"cannot lock run directory {run}: {exc.strerror or exc}") from exc
        return cls._locked(run, fd)

    @classmethod
    def _locked(cls, run: Path, fd: int) -> RunLock:
        try:
            if fcntl is not None:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    raise _in_use(run, fd) from None
            pid = f"{os.getpid()}\n".encode()
            os.lseek(fd, 0, os.SEEK_SET)
            os.write(fd, pid)  # then cut: a reader never sees the file empty
            os.ftruncate(fd, len(pid))
        except OSError as exc:
            os.close(fd)
            raise disk_full(exc, run / LOCK_NAME, run) from exc
        except BaseException:
            os.close(fd)
            raise
        return cls(run, fd)

    @property
    def held(self) -> bool:
        """True until :meth:`release`."""
        return self._fd is not None

    def reserve(self) -> None:
        """Write the space reserve that lets a full disk still record the run as failed."""
        path = self.dir / RESERVE_NAME
        try:
            path.write_bytes(bytes(RESERVE_BYTES))
        except OSError as exc:
            path.unlink(missing_ok=True)
            raise disk_full(exc, path, self.dir) from exc

    def release(self) -> None:
        """Drop the reserve and the lock (for forked workers too); safe to call twice."""
        if self._fd is None:
            return
        release_reserve(self.dir)
        fd, self._fd = self._fd, None
        try:
            if fcntl is not None:  # explicit: a forked worker's copy of the fd would keep it
                fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)

    def __del__(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._fd)


def lock_holder(run_dir: Path | str) -> str | None:
    """The pid (text) of the process writing ``run_dir``, "?" if unknown; None when nobody is."""
    try:
        fd = os.open(Path(run_dir) / LOCK_NAME, os.O_RDONLY)
    except OSError:
        return None
    try:
        if fcntl is None:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
            return pid if pid.isdigit() else "?"
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)
