"""Why a knowledge base file cannot be used: each error is a sentence for the teacher."""

from __future__ import annotations

from pathlib import Path

from teachbot.errors import TeachbotError


class KnowledgeBaseError(TeachbotError):
    """The knowledge base file cannot be used; the message says why and that nothing was changed."""


class KnowledgeBaseReadOnly(KnowledgeBaseError):
    """The file (or its folder) cannot be written: it can be read, or copied and taught on without saving."""


class KnowledgeBaseInUse(KnowledgeBaseError):
    """Another teachbot process is teaching on this knowledge base."""

    def __init__(self, path: Path, pid: int | None) -> None:
        self.pid = pid
        who = f"another teachbot (pid {pid})" if pid else "another teachbot"
        super().__init__(f"the knowledge base {path} is in use by {who}. Finish that session first, "
                         "or use --db to teach on another file; `teachbot knowledge` can still read it.")
