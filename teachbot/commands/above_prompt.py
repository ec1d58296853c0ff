"""Text the robot prints at any moment, placed above the teacher's prompt and never inside it.

prompt-toolkit's ``patch_stdout`` decides in one thread whether a prompt is on the screen and
writes in another; when a prompt starts between the two, the text lands after "you> " and the
terminal wraps it mid-word. :class:`AbovePrompt` makes the decision and a direct write one step,
under a lock that the prompt also takes (its ``pre_run`` hook, :meth:`AbovePrompt.prompt_starts`)
after it counts as running and before it draws itself: a write either finishes before the prompt
is drawn, or goes through the prompt's event loop, which erases the prompt, writes and draws it
again below (``run_in_terminal``).
"""

from __future__ import annotations

import io
import threading
from typing import Callable


class AbovePrompt(io.TextIOBase):
    """A text stream for the session's Rich console.

    ``application`` returns the prompt's ``Application`` (it exists before the first prompt and is
    reused for every prompt); its ``output`` is the terminal written to.
    """

    def __init__(self, application: Callable[[], object]) -> None:
        super().__init__()
        self._application = application
        self._lock = threading.Lock()  # deciding and writing directly, against a prompt starting
        self._writing = threading.Lock()  # one write at a time into the terminal's buffer

    # -- the stream Rich writes to -------------------------------------------------------------
    def writable(self) -> bool:
        return True

    def isatty(self) -> bool:
        return True

    @property
    def encoding(self) -> str:
        return self._application().output.encoding()

    def write(self, text: str) -> int:
        if not text:
            return 0
        with self._lock:
            app = self._application()
            loop = app.loop if app.is_running else None
            if loop is not None:
                try:
                    loop.call_soon_threadsafe(self._in_loop, text)
                    return len(text)
                except RuntimeError:  # the prompt's loop closed in between: nothing is drawn now
                    pass
            self._write(text)
        return len(text)

    def flush(self) -> None:  # every write is flushed as it is made
        return None

    # -- the prompt's side --------------------------------------------------------------------
    def prompt_starts(self) -> None:
        """The prompt's ``pre_run``: wait for a direct write in progress to end before it draws."""
        with self._lock:
            pass

    # -- internals ------------------------------------------------------------------------------
    def _in_loop(self, text: str) -> None:
        """In the prompt's event loop: above the prompt while it runs, straight out once it ended."""
        from prompt_toolkit.application import run_in_terminal

        app = self._application()
        if not app.is_running:
            self._write(text)
            return
        written = run_in_terminal(lambda: self._write(text), in_executor=False)
        # a loop closing before the task ran cancels it: the text is written all the same
        written.add_done_callback(lambda task: self._write(text) if task.cancelled() else None)

    def _write(self, text: str) -> None:
        output = self._application().output
        with self._writing:
            output.enable_autowrap()
            output.write_raw(text)
            output.flush()
