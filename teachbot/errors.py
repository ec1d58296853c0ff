"""Errors meant for the teacher: each carries a friendly, complete sentence."""

from __future__ import annotations


class TeachbotError(Exception):
    """An error whose message can be shown to the teacher as it is."""


class FormatError(TeachbotError):
    """A data file is missing a required key or has a malformed one."""

    def __init__(self, path, key: str, problem: str = "is missing") -> None:
        self.path = str(path)
        self.key = key
        super().__init__(f"{self.path}: the key '{key}' {problem}.")


class UnreadableFile(FormatError):
    """A data file that cannot be read at all (not text, not JSON, too big, nested too deeply)."""

    def __init__(self, path, problem: str) -> None:
        self.path = str(path)
        self.key = ""
        TeachbotError.__init__(self, problem)


class NotAvailableYet(TeachbotError):
    """A part of teachbot that has not been built yet."""


def describe(exc: BaseException) -> str:
    """One line for the teacher, never a traceback."""
    if isinstance(exc, TeachbotError):
        return str(exc)
    if isinstance(exc, FileNotFoundError):
        return f"cannot find the file {exc.filename}."
    if isinstance(exc, PermissionError):
        return f"not allowed to open {exc.filename}."
    if isinstance(exc, IsADirectoryError):
        return f"{exc.filename} is a folder, not a file."
    return f"something went wrong ({type(exc).__name__}: {exc})."
