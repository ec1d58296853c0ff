"""Where teachbot writes down what went wrong: a log file for teaching sessions, stderr with ``--debug``.

A teacher never sees a traceback; an engineer finds it in the log (or on stderr with ``--debug``).
"""

from __future__ import annotations

import logging
import logging.handlers
from pathlib import Path

LOG_FILENAME = "teachbot.log"
_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


def configure(*, debug: bool = False, log_file: Path | None = None) -> Path | None:
    """Send the ``teachbot`` loggers to ``log_file`` (kept small by rotation) and, with ``debug``, to
    stderr with tracebacks. Returns the log file used (None if it could not be opened)."""
    root = logging.getLogger("teachbot")
    for old in [h for h in root.handlers if getattr(h, "teachbot_configured", False)]:
        root.removeHandler(old)  # configured again (tests call the command line many times)
        old.close()
    root.setLevel(logging.DEBUG if debug else logging.INFO)
    if debug:
        _add(root, logging.StreamHandler())
    if log_file is None:
        return None
    try:
        log_file.parent.mkdir(parents=True, exist_ok=True)
        handler = logging.handlers.RotatingFileHandler(log_file, maxBytes=1_000_000, backupCount=2,
                                                       encoding="utf-8")
    except OSError:
        return None
    _add(root, handler)
    return log_file


def _add(logger: logging.Logger, handler: logging.Handler) -> None:
    handler.setFormatter(logging.Formatter(_FORMAT))
    handler.teachbot_configured = True  # type: ignore[attr-defined]
    logger.addHandler(handler)


def default_log_file() -> Path:
    from platformdirs import user_log_dir

    return Path(user_log_dir("teachbot", appauthor=False)) / LOG_FILENAME
