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


class KnowledgeBaseUnavailable(KnowledgeBaseError):
    """The PostgreSQL server of a shared knowledge base cannot be reached."""


class KnowledgeBaseConnectionLost(KnowledgeBaseError):
    """The connection to the server was lost during a change; ``ended``: it could not be restored, the
    session must end (everything committed before is on the server)."""

    def __init__(self, message: str, *, ended: bool) -> None:
        self.ended = ended
        super().__init__(message)


class TaskInUse(KnowledgeBaseError):
    """Another teacher is teaching this task right now (on a shared knowledge base)."""

    def __init__(self, task_id: int, task_name: str | None, holder) -> None:
        self.task_id, self.task_name, self.holder = task_id, task_name, holder  # holder: postgres.TaskHolder
        what = f"the task '{task_name}'" if task_name else "that task"
        super().__init__(f"{what} is being taught right now by {holder.describe()}; "
                         "two teachers cannot teach one task at once.")


class NoKnowledgeBaseYet(KnowledgeBaseError):
    """Reading a knowledge base that has not been created yet."""
