"""The benchmark's second, independent source of demonstrations (issue 14): a scripted
operator teleoperates the simulated arm; ground truth from physics.

The implementation lives in :mod:`teachbot.bench.teleoperated`; this module is the entry
point the segmentation benchmark calls::

    from teachbot.bench.teleoperated_demo import record_teleoperated, teleoperated_corpus
    for label, task, scene, seed in teleoperated_corpus(quick=args.quick):
        record = record_teleoperated(task, scene, seed)
        truth = record["ground_truth"]   # {"primitives", "zones", "source": "teleoperated", ...}
"""

from teachbot.bench.teleoperated import (
    DemonstrationFailed,
    OperatorParams,
    record_teleoperated,
    teleoperated_corpus,
)

__all__ = ["DemonstrationFailed", "OperatorParams", "record_teleoperated", "teleoperated_corpus"]
