"""One owner per campaign directory: an exclusive lock held for the whole run.

``DIR/campaign.lock`` holds the owner's pid, host, start time and command (JSON),
and the process holds an OS-level exclusive ``fcntl.flock`` on it for as long as it
runs. A second process on the same directory finds the ``flock`` taken and is
refused with the owner named; the kernel releases the ``flock`` when its process
dies however it dies (``kill -9`` included), so a lock file left by a killed
process is recognised as stale (its ``flock`` is free) and taken over, with the old
owner reported. The file is never deleted (deleting it would let two processes lock
two different files of the same name); a clean release empties it.

>>> import tempfile
>>> from pathlib import Path
>>> d = Path(tempfile.mkdtemp())
>>> with CampaignLock(d) as lock:
...     lock_owner(d)["pid"] == os.getpid()
True
>>> lock_owner(d) is None
True
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import stat
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from .._errors import ConfigError
from .._paths import describe_os_error, show_path
from .._validate import clip

__all__ = ["LOCK_FILE", "CampaignLock", "lock_owner", "check_unlocked"]

#: Name of the lock file in a campaign directory.
LOCK_FILE = "campaign.lock"
_BUSY = (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES)


def _read_record(fd: int) -> dict[str, Any] | None:
    try:
        raw = os.pread(fd, 4096, 0)
        if not raw.strip():
            return None  # released cleanly
        rec = json.loads(raw.decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return {"pid": "?", "host": "?"}  # unreadable: an owner of unknown identity
    return rec if isinstance(rec, dict) else {"pid": "?", "host": "?"}


#: The keys of the record a lock holds while its campaign runs.
_RECORD_KEYS = frozenset({"pid", "host", "command", "started"})


def _not_ours(fd: int) -> str:
    """Why the open file ``fd`` is not a lock file vsme wrote (``''`` if it is one: a
    regular file, empty (released) or holding one owner's record)."""
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file"
    if st.st_size == 0:
        return ""
    if st.st_size > 4096:
        return f"holds {st.st_size} bytes"
    try:
        rec = json.loads(os.pread(fd, 4096, 0).decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return "holds something other than a lock record"
    if not isinstance(rec, dict) or set(rec) != _RECORD_KEYS:
        return "holds something other than a lock record"
    return ""


def _describe(rec: dict[str, Any] | None) -> str:
    if not rec:
        return "an unknown process"
    since = f", since {clip(str(rec['started']), 40)}" if "started" in rec else ""
    return f"pid {clip(str(rec.get('pid')), 20)} on host {clip(str(rec.get('host')), 60)}{since}"


def lock_owner(out: Path) -> dict[str, Any] | None:
    """The record of the process holding the lock of ``out``, ``None`` if nobody holds it."""
    path = Path(out) / LOCK_FILE
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except FileNotFoundError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno in _BUSY:
                return _read_record(fd) or {"pid": "?", "host": "?"}
            raise
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def check_unlocked(out: Path, name: str) -> None:
    """Refuse (``ConfigError`` naming ``name``) if a running campaign owns ``out``."""
    try:
        owner = lock_owner(out)
    except OSError as exc:
        raise ConfigError(name, f"cannot read the lock of {show_path(out)} ({describe_os_error(exc)})") from None
    if owner is not None:
        raise ConfigError(name, f"{show_path(out)} is in use by a running vsme campaign ({_describe(owner)}); "
                                "wait for it to finish")


class CampaignLock:
    """Exclusive ownership of a campaign directory (a context manager).

    Parameters
    ----------
    out : Path
        The campaign directory (must exist).
    name : str
        The option that named it (for messages).
    command : str
        What the owner does (recorded in the lock file).

    Attributes
    ----------
    stale : dict or None
        After :meth:`acquire`: the record of a previous owner whose process is gone
        (its lock was taken over), else ``None``.
    """

    def __init__(self, out: Path, name: str = "--out", command: str = "vsme campaign") -> None:
        self.path = Path(out) / LOCK_FILE
        self.name = name
        self.command = command
        self.stale: dict[str, Any] | None = None
        self._fd: int | None = None

    def acquire(self) -> CampaignLock:
        """Take the lock or raise ``ConfigError`` naming the owner (never waits)."""
        for _ in range(8):
            try:
                # never through a link: the lock is written (and emptied) in place
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW, 0o644)
            except OSError as exc:
                if exc.errno == errno.ELOOP:
                    raise ConfigError(self.name, f"{show_path(self.path)} is a symbolic link; vsme writes its lock "
                                                 "only into a file of its own: remove the link, or choose another "
                                                 "--out") from None
                raise ConfigError(self.name, f"cannot create the lock file {show_path(self.path)} "
                                             f"({describe_os_error(exc)})") from None
            why = _not_ours(fd)
            if why:
                os.close(fd)
                raise ConfigError(self.name, f"{show_path(self.path)} {why}, so it is not a lock vsme wrote; nothing "
                                             "was changed: move it away, or choose another --out")
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                owner = _read_record(fd)
                os.close(fd)
                if exc.errno in _BUSY:
                    raise ConfigError(self.name, f"{show_path(self.path.parent)} is in use by another vsme "
                                                 f"campaign ({_describe(owner)}); wait for it to finish or stop it, "
                                                 "or choose another --out") from None
                raise ConfigError(self.name, f"cannot lock {show_path(self.path)} ({describe_os_error(exc)})") from None
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # the file was replaced between open and flock: lock the new one
                os.close(fd)
                continue
            self._fd = fd
            self.stale = _read_record(fd)
            record = {"pid": os.getpid(), "host": socket.gethostname(), "command": self.command,
                      "started": datetime.now(timezone.utc).isoformat(timespec="seconds")}
            try:
                os.ftruncate(fd, 0)
                os.pwrite(fd, (json.dumps(record) + "\n").encode(), 0)
                os.fsync(fd)
            except OSError as exc:
                self.release()
                raise ConfigError(self.name, f"cannot write the lock file {show_path(self.path)} "
                                             f"({describe_os_error(exc)})") from None
            return self
        raise ConfigError(self.name, f"the lock file {show_path(self.path)} keeps being replaced")  # pragma: no cover

    def release(self) -> None:
        """Empty the lock file and release the lock (idempotent)."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            os.ftruncate(fd, 0)
        except OSError:  # pragma: no cover - a full or read-only disk: the flock is released anyway
            pass
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)

    @property
    def held(self) -> bool:
        """True while this object holds the lock."""
        return self._fd is not None

    def describe_stale(self) -> str:
        """``'pid 123 on host h, since ...'`` of the stale owner taken over (``''`` if none)."""
        return _describe(self.stale) if self.stale else ""

    def __enter__(self) -> CampaignLock:
        return self.acquire()

    def __exit__(self, *exc: Any) -> None:
        self.release()
