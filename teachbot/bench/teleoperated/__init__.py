"""The teleoperated source of demonstrations (issue 14): a scripted human operator drives
the simulated arm through the real teleoperation path, and the ground truth comes from
physics. It shares no code with :mod:`teachbot.bench.synthetic_demo` or the learner.

* :mod:`.names` — what each primitive's name covers (the brief's contract), own verb table.
* :mod:`.motion` — the hand: lognormal submovements, tremor, the hand tracker's stream.
* :mod:`.operator` — the operator: what it sees, decides, says; its parameters and sources.
* :mod:`.physics` — contacts and poses logged per control period; ground truth from them.
* :mod:`.record` — :func:`record_teleoperated` and :func:`teleoperated_corpus`.
"""

from teachbot.bench.teleoperated.operator import DemonstrationFailed, OperatorParams
from teachbot.bench.teleoperated.record import record_teleoperated, teleoperated_corpus

__all__ = ["DemonstrationFailed", "OperatorParams", "record_teleoperated", "teleoperated_corpus"]
