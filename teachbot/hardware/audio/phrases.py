"""The strict speech grammar: the canonical wordings of every utterance family, as JSGF.

The speech grammar generated from the whole Lark grammar (``jsgf.lark_to_jsgf``)
accepts every variant typed input may use — optional "the", "step"/"steps",
single words like "right", "halt", "ok" — and each one is another way to mishear
or to take everyday speech for a command. Here every family has its canonical
wording from utterances.md (reference Appendix A) and the few common variants,
with no optional word that sounds like another, and utterances of two words or
more wherever the reference has one (§7.1.4). The recognized words still go
through the lenient Lark ``parse``; ``tests/test_audio_phrases.py`` checks that
every sentence here parses to its family.

Slots are rules the speech grammar fills in per stage (``build_jsgf``):
``<name>`` a task or subtask name (the known names, and where new ones are taught
a compact chain of §3.2.2's syntax), ``<task_name>`` a known task or subtask name only (what the
next subtask is, what a segment belongs to: names of the task being taught, never a bare object
word — "the next subtask is bottle" let "grasp knife" be heard as "drink", ``teachbot bench asr``),
``<known>`` a known name or object word (what is asked about or
performed), ``<object>`` an object word or known
object, ``<color>`` a colour word, ``<number>`` zero to ten, ``<ordinal>``.
"""

from __future__ import annotations

import re
from typing import Iterable, Mapping, Sequence

from teachbot.hardware.audio.jsgf import JsgfGrammar

_STAGE = ("(next | previous) teaching and learning stage | next teaching stage"
          " | check background knowledge stage | introduce overall task stage"
          " | teach task step by step stage | demonstrate task in whole stage | practice task stage")

CANONICAL: dict[str, str] = {
    "i_stop": "stop | stop the robot | emergency stop",
    "i_greeting": "(hello | hi) robot | good (morning | afternoon | evening) [robot]",
    "i_teach": "i (would like to | want to | am going to) teach you a task | teach you a task",
    "i_perform": "please perform the task <known> for me",
    "i_yes": "yes | yes it is | yes please | yes i do | yes i am | yes you are right",
    "i_no": "no | no it is not | no i do not | no i am not | no you are wrong | no you are not right",
    "i_ready": "it is ready",
    "i_follow": "teleoperation [system] follow me",
    "i_stop_following": "[teleoperation system] stop following me",
    "i_go_stage": f"go to the ({_STAGE})",
    "i_help": "what can i say",
    "i_show_structure": "show me the task structure",
    "i_quit": "that is all for today",
    # stage 1
    "i_focus": "switch to (objects | tasks)",
    "i_list_objects": "what objects do you know about | tell me what objects you know about",
    "i_list_tasks": "what tasks do you know about | tell me what tasks you know about",
    "i_ask_about": "(what do you know about | do you know anything about | tell me your knowledge about)"
                   " (<known> | the task | the subtask)",
    "i_ask_attribute": "(tell me | do you know) (the | its) (name | main color | docking pose | grasping pose"
                       " | typical staying places | functional role | involved actions | involved objects)"
                       " | (tell me | do you know) the number of subtasks"
                       " | how many subtasks does it have",
    "i_set_attribute": "(its | the) main color (is | should be) <color> | its color should be <color>",
    # stage 2 (and 1)
    "i_name_is": "the (task | subtask) name is <name> | its name is <name> | the <ordinal> subtask is <name>",
    "i_steps": "(the task | the subtask | it) has (<number> (steps | subtasks) | one (step | subtask))"
               " | (the subtask | it) is a primitive subtask",
    "i_hand_actions": "there is no hand action | it has no hand action"
                      " | the involved hand action is (open | close) hand"
                      " | the involved hand actions are (close hand and open hand | open hand and close hand)",
    "i_involved_objects": "the involved object is <object> | the involved objects are <object> and <object>",
    "i_tree_nav": "go to its (next | previous | child | parent) subtask | go to the parent subtask",
    # stages 3 to 6
    "i_next_subtask": "the next subtask is <task_name>",
    "i_cue": "first step | next step | first subtask | next subtask | then",
    "i_pour": "start to pour to (left | right)",
    "i_stop_pouring": "stop pouring",
    "i_pause": "pause here | stop here",
    "i_segmentation_move": "segmentation move (forward | backward)",
    "i_assign_segment": "the (last | next) segment (should belong to | belongs to) <task_name>"
                        " | the segment just shown belongs to <task_name>",
    "i_feedback": "move [more] (forward | backward | left | right | up | down) | turn [more] (up | down | left | right)"
                  " | tilt [more] (up | down) | roll [more] (left | right)",
    "i_speed": "move (faster | slower)",
}
"""Family (Lark rule name) → JSGF body. Families not here (``i_compound``, ``i_teach_word``) are typed only."""

GENERIC_OBJECT_WORDS = frozenset({"object", "target", "thing"})
"""Object-vocabulary words that are categories, not names: "its name is object" parses as teaching a word."""

NUMBERS = ("zero", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")
"""Counts said with a plural ("three steps"); "one step" is written out so "step"/"steps" never compete."""
ORDINALS = ("first", "second", "third", "fourth", "fifth", "last")


def _alts(items: Iterable[str]) -> str:
    seen = list(dict.fromkeys(" ".join(i.lower().split()) for i in items if i.strip()))
    return " | ".join(seen) or "<VOID>"


def name_chain(vocabulary) -> str:
    """§3.2.2 names as a compact chain: ACTION [DIR_PREP] OBJECT [DIR_PREP OBJECT] (no modifiers in speech)."""
    return ("<n_action> [<n_dir_prep>] <object_word> [<n_dir_prep> <object_word>]", {
        "n_action": _alts(vocabulary.phrases("action")),
        "n_dir_prep": _alts(vocabulary.phrases("dir_prep")),
    })


def build_jsgf(families: Sequence[str], vocabulary, *, names: Sequence[str] = (), open_names: bool = False,
               name: str = "teachbot", always: Sequence[str] = ("i_stop",)) -> JsgfGrammar:
    """A strict JSGF grammar for ``families`` (those in ``CANONICAL``; others are skipped).

    ``names``: known task/subtask/object names; ``open_names``: new names in §3.2.2's syntax may be said
    (background, introduction).
    """
    wanted = [f for f in dict.fromkeys([*families, *always]) if f in CANONICAL]
    if not wanted:
        from teachbot.hardware.audio.jsgf import JsgfError

        raise JsgfError(f"none of the families {', '.join(families)} has a spoken form.")
    objects = [o for o in vocabulary.phrases("object") if o not in GENERIC_OBJECT_WORDS]
    known = [n for n in dict.fromkeys(" ".join(n.lower().split()) for n in names) if n]
    rules: dict[str, str] = {
        "object_word": _alts(objects),
        "object": _alts(objects + [n for n in known if len(n.split()) == 1]),
        "color": _alts(vocabulary.phrases("color")),
        "number": _alts(NUMBERS),
        "ordinal": _alts(ORDINALS),
    }
    rules["known"] = " | ".join(["<object>", *[n for n in known if len(n.split()) > 1]])
    rules["task_name"] = _alts(known) if known else "<name>"
    if open_names:
        chain, extra = name_chain(vocabulary)
        rules.update(extra)
        rules["name"] = f"<known> | {chain}"
    else:
        rules["name"] = "<known>"
    bodies = {f: CANONICAL[f] for f in wanted}
    used = _referenced(bodies.values(), rules)
    lines = ["#JSGF V1.0;", f"grammar {re.sub(r'[^A-Za-z0-9_]', '_', name)};", "",
             "public <utterance> = " + " | ".join(f"<{f}>" for f in wanted) + ";"]
    lines += [f"<{f}> = {body};" for f, body in bodies.items()]
    lines += [f"<{r}> = {rules[r]};" for r in rules if r in used]
    text = "\n".join(lines) + "\n"
    words = frozenset(w for w in re.findall(r"[a-z0-9']+", re.sub(r"<[^>]*>", " ", "\n".join(lines[3:]))))
    return JsgfGrammar(text=text, words=words, families=tuple(wanted), name=name)


def _referenced(bodies: Iterable[str], rules: Mapping[str, str]) -> set[str]:
    todo = [r for b in bodies for r in re.findall(r"<([a-z_]+)>", b)]
    seen: set[str] = set()
    while todo:
        r = todo.pop()
        if r in seen or r not in rules:
            continue
        seen.add(r)
        todo.extend(re.findall(r"<([a-z_]+)>", rules[r]))
    return seen
