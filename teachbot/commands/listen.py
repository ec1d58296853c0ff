"""`teachbot listen FILE.wav [--stage STAGE] [--expect FAMILIES]`: recognize a clip through a stage's speech
grammar (and, when it refuses and ``--expect`` names what the dialogue waits for, through those families).

Line 1: the recognized words in lower case (empty when nothing was recognized);
line 2: the intent they parse to (``none`` when nothing was recognized).
"""

from __future__ import annotations

from pathlib import Path

from teachbot.errors import TeachbotError


def run(args) -> int:
    from teachbot.grammar import load_grammar
    from teachbot.hardware.audio import make_recognizer
    from teachbot.speech.evaluation import default_names
    from teachbot.hardware.audio.microphone import recognize_file
    from teachbot.speech.grammars import families_for
    from teachbot.speech.understanding import SpeechInput, describe_intent

    path = Path(args.wav)
    if not path.exists():
        raise TeachbotError(f"cannot find the file {path}.")
    from teachbot.stages.machine import accepted_families

    grammar = load_grammar()
    grammar.stage_families = accepted_families()  # what each stage takes, as in the dialogue
    stage = getattr(args, "stage", None) or "greeting"
    expected = _families(getattr(args, "expect", None))
    if expected and not expected & {rule[2:] for rule in families_for(grammar, stage)}:
        raise TeachbotError(f"the {stage} stage takes none of {', '.join(sorted(expected))}.")
    recognizer = make_recognizer(getattr(args, "vosk_model", None))
    speech = SpeechInput(grammar, recognizer, names=default_names())
    speech.set_stage(stage)
    speech.expect(expected)
    result = recognize_file(recognizer, path, grammar=speech.main_grammar)
    understood = speech.understand(result)  # a weak "yes" or "no" is refused here, as in the dialogue
    print(understood.recognition.text or "")
    print(describe_intent(understood.intent))
    return 0


def _families(text: str | None) -> frozenset[str]:
    from teachbot.grammar import FAMILY_RULES

    families = frozenset(f.strip() for f in (text or "").split(",") if f.strip())
    unknown = sorted(families - set(FAMILY_RULES))
    if unknown:
        raise TeachbotError(f"there is no intent family {', '.join(unknown)}; the families are "
                            f"{', '.join(sorted(FAMILY_RULES))}.")
    return families
