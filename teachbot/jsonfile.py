"""Reading the JSON files a teacher hands to teachbot (scenes, hand-pose streams, demonstrations,
task structures), with one clear sentence for every way a file can be unusable.

What the file must hold is checked by its own reader; this module only makes sure that
it is a JSON value at all, of a sane size and depth.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from teachbot.errors import UnreadableFile

MAX_BYTES = 100 * 1024 * 1024  # far above an hour of demonstration at 50 Hz


def _refuse_constant(name: str) -> Any:
    raise ValueError(name)


def read_json_file(path: str | Path, what: str = "file") -> Any:
    """The JSON value in ``path``; :class:`UnreadableFile` naming the file (and the ``what``) otherwise."""
    path = Path(path)
    try:
        if path.is_dir():
            raise UnreadableFile(path, f"{path} is a folder, not a {what}.")
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise UnreadableFile(path, f"{path} is too big for a {what} ({size / 1e6:.0f} MB; at most "
                                       f"{MAX_BYTES / 1e6:.0f} MB).")
        raw = path.read_bytes()
    except FileNotFoundError:
        raise UnreadableFile(path, f"cannot find the {what} {path}.") from None
    except PermissionError:
        raise UnreadableFile(path, f"not allowed to read the {what} {path}.") from None
    except OSError as exc:
        raise UnreadableFile(path, f"cannot read the {what} {path} ({exc.strerror}).") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise UnreadableFile(path, f"{path} is not UTF-8 text, so it cannot be a {what}.") from None
    return parse_json_text(text, str(path), what)


def parse_json_text(text: str, where: str, what: str = "file") -> Any:
    """``text`` parsed as JSON, refusing NaN and Infinity (not JSON numbers) and runaway nesting."""
    try:
        return json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise UnreadableFile(where, f"{where} is not valid JSON (line {exc.lineno}, column {exc.colno}: "
                                    f"{exc.msg}), so it cannot be a {what}.") from None
    except RecursionError:
        raise UnreadableFile(where, f"{where} is nested too deeply to be a {what}.") from None
    except ValueError as exc:  # NaN, Infinity, -Infinity
        raise UnreadableFile(where, f"{where} holds {exc}, which is not a number a {what} may hold.") from None
