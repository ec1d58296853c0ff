"""`teachbot listen FILE.wav [--stage STAGE]`: recognize a clip through a stage's speech grammar.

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
    from teachbot.speech.understanding import SpeechInput, describe_intent

    path = Path(args.wav)
    if not path.exists():
        raise TeachbotError(f"cannot find the file {path}.")
    from teachbot.stages.machine import accepted_families

    grammar = load_grammar()
    grammar.stage_families = accepted_families()  # what each stage takes, as in the dialogue
    recognizer = make_recognizer(getattr(args, "vosk_model", None), voice_profile=getattr(args, "voice_profile", None))
    speech = SpeechInput(grammar, recognizer, names=default_names())
    stage = getattr(args, "stage", None) or "greeting"
    speech.set_stage(stage)
    result = recognize_file(recognizer, path, grammar=speech.main_grammar)
    understood = speech.understand(result)  # a weak "yes" or "no" is refused here, as in the dialogue
    print(understood.recognition.text or "")
    print(describe_intent(understood.intent))
    return 0
