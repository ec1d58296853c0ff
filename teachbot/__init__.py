"""teachbot: teach a robot arm object-manipulation tasks by talking to it and showing it once."""

__version__ = "0.1.0"

import logging as _logging

# A library stays quiet unless its program asks: the command line adds a log file for a teaching
# session and, with --debug, tracebacks on stderr (teachbot.diagnostics).
_logging.getLogger("teachbot").addHandler(_logging.NullHandler())
