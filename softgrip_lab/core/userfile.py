"""The one reader of files a user hands to sglab: protocols, rigs, calibrations, run directories.

Every such file is checked before it is read: it must be a regular file (``/dev/zero``, a FIFO
or a folder are refused without opening them for long: the open is non-blocking), no larger
than a limit (checked on ``os.stat``, so a 3 GB sparse file is never read), and UTF-8 text; a
bad byte is reported with its line and column.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from softgrip_lab.core.errors import ConfigError, Problem, ValidationFailed

MAX_BYTES = 1_000_000
"""Largest protocol, rig or calibration file read (bytes)."""


def _check_stat(path: Path, what: str, max_bytes: int) -> None:
    """Refuse what is missing, not a regular file, or larger than ``max_bytes``."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such {what}") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read {what}: {exc.strerror or exc}") from exc
    if stat.S_ISDIR(info.st_mode):
        raise ConfigError(f"{path}: is a folder, not a {what}")
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(
            f"{path}: not a regular file (a device, FIFO or socket); give a {what} on disk"
        )
    if info.st_size > max_bytes:
        raise ValidationFailed(
            [
                Problem(
                    str(path), 1, 1, f"file is {info.st_size} bytes; the limit is {max_bytes} bytes"
                )
            ]
        )


def read_user_bytes(path: str | Path, what: str = "file", max_bytes: int = MAX_BYTES) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``; ConfigError/ValidationFailed else."""
    p = Path(path)
    _check_stat(p, what, max_bytes)
    try:
        # O_NONBLOCK: if the path was swapped for a FIFO after the stat, open does not hang.
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read {what}: {exc.strerror or exc}") from exc
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise ConfigError(f"{p}: not a regular file; give a {what} on disk")
        try:
            data = fh.read(max_bytes + 1)
        except OSError as exc:
            raise ConfigError(f"{p}: cannot read {what}: {exc.strerror or exc}") from exc
    if len(data) > max_bytes:  # it grew since the stat
        raise ValidationFailed(
            [
                Problem(
                    str(p),
                    1,
                    1,
                    f"file is more than {max_bytes} bytes; the limit is {max_bytes} bytes",
                )
            ]
        )
    return data


def decode_utf8(data: bytes, path: str | Path, what: str = "file") -> str:
    """``data`` as UTF-8 text; a bad byte is a located problem ``PATH:LINE:COL``."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        message = (
            f"not UTF-8 text: byte 0x{data[exc.start]:02x} cannot be decoded "
            f"(a {what} is a text file; is this a binary file?)"
        )
        raise ValidationFailed([Problem(str(path), line, col, message)]) from None


def read_user_text(path: str | Path, what: str = "file", max_bytes: int = MAX_BYTES) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes`` (see the module docstring)."""
    return decode_utf8(read_user_bytes(path, what, max_bytes), path, what)
