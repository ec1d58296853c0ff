"""The knowledge base's file on disk: checked before it is written, built whole, one teacher at a time.

Everything here works on paths and bytes, never on a database's contents, so a file
that is not a teachbot knowledge base is refused without one byte of it changed.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import secrets
import shutil
import sqlite3
import tempfile
from pathlib import Path
from urllib.parse import quote

from teachbot.knowledge.errors import KnowledgeBaseError

SQLITE_HEADER = b"SQLite format 3\x00"
_BUILD_MARK = ".building-"


def check_sqlite_header(path: Path) -> None:
    """Refuse a file that is not an SQLite database at all (read 16 bytes, write none)."""
    try:
        with open(path, "rb") as f:
            head = f.read(len(SQLITE_HEADER))
    except OSError as exc:
        raise KnowledgeBaseError(f"cannot read the knowledge base {path} ({exc.strerror}).") from None
    if head != SQLITE_HEADER:
        raise KnowledgeBaseError(f"{path} is not a teachbot knowledge base (it is not an SQLite database); "
                                 "it was left untouched. Use --db to choose another file.")


def uri_path(path: Path) -> str:
    """``path`` as the path part of an SQLite ``file:`` URI."""
    return quote(str(Path(path).resolve()), safe="/")


def read_only_uri(path: Path) -> str:
    """An SQLite URI that reads ``path`` without creating or changing any file. A database in
    write-ahead-log mode would get a shared-memory file beside it even when read, so unless its log
    is already there (a writer is at work) it is read as immutable; any other is read with SQLite's
    ordinary shared locks, so a teacher writing meanwhile is never read half-way."""
    with open(path, "rb") as f:
        header = f.read(20)
    wal_mode = header[18:20] == b"\x02\x02"
    wal = path.with_name(path.name + "-wal")
    return f"file:{uri_path(path)}?" + ("immutable=1" if wal_mode and not wal.exists() else "mode=ro")


def _read_only_mount(folder: Path) -> bool:
    try:
        return bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except OSError:
        return False


def unwritable(path: Path) -> str | None:
    """Why the knowledge base at ``path`` cannot be written to, or None. SQLite in WAL mode also
    writes two files beside it, so the folder must be writable too."""
    folder = path.resolve().parent
    if _read_only_mount(folder):
        return "it is on a read-only disk"
    if not os.access(path, os.W_OK):
        return "the file is read-only"
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"its folder {folder} is read-only"
    return None


def uncreatable(path: Path) -> str | None:
    """Why no knowledge base can be created at ``path``, or None (creating missing folders on the way)."""
    folder = path.resolve().parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"its folder cannot be made: {exc.strerror}"
    if _read_only_mount(folder):
        return "it is on a read-only disk"
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"the folder {folder} is read-only"
    return None


def build_path(path: Path) -> Path:
    """A private name beside ``path`` to build a new knowledge base in."""
    return path.with_name(f".{path.name}{_BUILD_MARK}{os.getpid()}-{secrets.token_hex(4)}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_abandoned_builds(path: Path) -> None:
    """Builds (and their journals) left by a teachbot that was killed while creating ``path``."""
    prefix = f".{path.name}{_BUILD_MARK}"
    for leftover in path.parent.glob(prefix + "*"):
        pid_text = leftover.name[len(prefix):].split("-", 1)[0]
        if pid_text.isdigit() and not _alive(int(pid_text)):
            leftover.unlink(missing_ok=True)


def publish(built: Path, path: Path) -> None:
    """Make the finished build appear at ``path`` in one step, unless another process got there first."""
    try:
        os.link(built, path)  # fails if the name exists: two creators agree on the first one's base
        return
    except FileExistsError:
        if path.stat().st_size != 0:
            return  # someone else's finished base: use theirs
    except OSError as exc:  # a file system without hard links
        if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV):
            raise
        if path.exists() and path.stat().st_size != 0:
            return
    os.replace(built, path)  # over an empty file (it held nothing to keep), or without hard links


def private_folder() -> Path:
    """A new private temporary folder for a knowledge base that is not saved."""
    return Path(tempfile.mkdtemp(prefix="teachbot-scratch-"))


def private_copy(path: Path) -> Path:
    """A consistent copy of the base at ``path`` in a private temporary folder (read through SQLite)."""
    copy = private_folder() / "knowledge.sqlite"
    source = sqlite3.connect(read_only_uri(path), uri=True)
    target = sqlite3.connect(copy)
    try:
        source.backup(target)
    finally:
        target.close()
        source.close()
    return copy


def remove_private_copy(copy: Path) -> None:
    shutil.rmtree(copy.parent, ignore_errors=True)


class WriterLock:
    """The one-teacher lock of a knowledge base: an OS file lock on ``<base>.lock`` holding the pid.

    The OS releases it when the process ends, however it ends, so a killed teachbot never
    leaves a base locked.
    """

    def __init__(self, lock_path: Path, fd: int) -> None:
        self.lock_path, self._fd = lock_path, fd

    @staticmethod
    def lock_path_of(path: Path) -> Path:
        return path.with_name(path.name + ".lock")

    @classmethod
    def acquire(cls, path: Path) -> "WriterLock | None":
        """The lock, or None when another process holds it."""
        lock_path = cls.lock_path_of(path)
        while True:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                return None
            try:  # the holder before us may have removed the file as we opened it: lock the current one
                same = os.fstat(fd).st_ino == os.stat(lock_path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        return cls(lock_path, fd)

    @classmethod
    def holder(cls, path: Path) -> int | None:
        """The pid written by the process that holds the lock, if it can be read."""
        with contextlib.suppress(OSError, ValueError):
            return int(cls.lock_path_of(path).read_text(encoding="ascii").strip())
        return None

    def release(self) -> None:
        if self._fd < 0:
            return
        with contextlib.suppress(OSError):
            self.lock_path.unlink()
        with contextlib.suppress(OSError):
            fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)
        self._fd = -1
