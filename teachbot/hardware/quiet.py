"""Keep PyBullet's C-level printing off teachbot's stdout (brief: "Notes measured").

``loadURDF`` warnings are written by C code to file descriptor 1 and the import
banner to descriptor 2; Python's ``redirect_stdout`` cannot catch either, so the
descriptors themselves are pointed at /dev/null for the duration of the call.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator


def _flush_c_streams() -> None:
    """``fflush(NULL)``: what C code has buffered (a GUI's renderer banner) is written now, while the
    descriptors still point at /dev/null, instead of reaching the terminal after they are restored."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


@contextlib.contextmanager
def silenced_fds(fds: tuple[int, ...] = (1, 2)) -> Iterator[None]:
    """Redirect the given OS file descriptors to /dev/null inside the block."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, ValueError):
            pass
    saved: list[tuple[int, int]] = []
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in fds:
            try:
                saved.append((fd, os.dup(fd)))
                os.dup2(devnull, fd)
            except OSError:
                continue
        yield
    finally:
        _flush_c_streams()
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


def divert_c_output() -> None:
    """For a session with the PyBullet window: its C threads print (the renderer's name when the window
    first draws, their shutdown) at moments no block around a call can catch. Descriptors 1 and 2 are
    pointed at /dev/null for the rest of the process, and Python's ``sys.stdout`` and ``sys.stderr``
    move to copies of the terminal's descriptors, so everything Python prints still arrives."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, ValueError):
            pass
    streams = []
    for fd, stream in ((1, sys.stdout), (2, sys.stderr)):
        copy = os.dup(fd)
        streams.append(os.fdopen(copy, "w", buffering=1, encoding=getattr(stream, "encoding", None) or "utf-8",
                                 errors=getattr(stream, "errors", None) or "strict"))
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    os.close(devnull)
    sys.stdout, sys.stderr = streams


def import_pybullet():
    """``import pybullet`` without its banner."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    with silenced_fds():
        import pybullet

    return pybullet
