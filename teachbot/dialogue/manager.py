"""The dialogue manager: text → intent → the current stage → robot utterances.

One manager per running session; everything it knows persistently is in the
knowledge base, so dropping the manager (a killed process, ``@restart``) and
making a new one on the same knowledge base loses no confirmed answer.
"""

from __future__ import annotations

import logging
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from teachbot import intents as I
from teachbot.dialogue.confirmation import ConfirmationPolicy
from teachbot.dialogue.tree_view import task_tree
from teachbot.dialogue.wording import STAGE_TITLES, Wording
from teachbot.execution.learned import has_learned_motion
from teachbot.execution.subtasks import find_learned_subtask
from teachbot.stages.editing import EDIT_FAMILIES, EDITING_STAGES, change_in_stage, delete_step, insert_step
from teachbot.errors import describe
from teachbot.grammar import Grammar, Vocabulary, normalize
from teachbot.knowledge.base import KnowledgeBase
from teachbot.knowledge.errors import KnowledgeBaseConnectionLost
from teachbot.stages.base import Options, StageContext, StageMemory
from teachbot.stages.machine import FINISHED, build_stages, resolve, stage_families

log = logging.getLogger("teachbot.dialogue")


@dataclass
class Reply:
    """What the robot does in answer to one teacher turn."""

    utterances: list[str] = field(default_factory=list)  # spoken and printed
    displays: list[Any] = field(default_factory=list)  # printed only (rich renderables)
    intent: I.Intent | None = None
    quit: bool = False


class DialogueManager:
    def __init__(self, kb: KnowledgeBase, *, options: Options | None = None, vocab_dir: Path | None = None,
                 robot: Any = None, wording: Wording | None = None,
                 robot_factory: Any = None, voice: Any = None, grammar: Grammar | None = None) -> None:
        """``grammar``: a grammar already built for the bundled vocabulary, shared by managers made one after
        another (the dialogue benchmark); used only while the knowledge base has learned no word of its own."""
        self.kb = kb
        self.options = options or Options()
        self.base_vocabulary = Vocabulary.load(vocab_dir)
        self.stages = build_stages()
        self.grammar = self._build_grammar(grammar)
        self.wording = wording or Wording()
        self.current = "greeting"
        self._reply = Reply()
        self.robot_factory = robot_factory  # makes the simulated robot (teachbot.robot_side.RobotSide) for a scene
        self.robot = robot
        self.voice = voice  # speech recognition (teachbot.voice_side.VoiceSide), for @audio and --voice
        self.ctx = StageContext(
            kb=kb, options=self.options, say=self._say, show=self._reply_show,
            name_slots=self._name_slots, unknown_name_words=self.grammar_name_problems,
            name_advice=lambda name: self.grammar.name_advice(name),
            meant_name=lambda name, said: self.grammar.meant_name(name, said),
            learn_word=self._learn_word,
            robot_side=(lambda: self.robot) if robot is not None else None,
            confirmation=ConfirmationPolicy(mode=self.options.confirm, streak=self.options.confirm_streak),
        )

    # ------------------------------------------------------------------ context callbacks
    def _say(self, key: str, **params: Any) -> None:
        self._reply.utterances.append(self.wording.render(key, **params))

    def _reply_show(self, renderable: Any) -> None:
        self._reply.displays.append(renderable)

    def _name_slots(self, name: str) -> dict | None:
        if name not in self._slot_cache:  # a name is checked several times per answer
            slots = self.grammar.parse_name(name)
            self._slot_cache[name] = slots.as_dict() if slots else None
        cached = self._slot_cache[name]
        return dict(cached) if cached is not None else None

    def grammar_name_problems(self, name: str) -> tuple[str, ...]:
        return self.grammar.name_problem_words(name)

    def _build_grammar(self, prebuilt: Grammar | None = None) -> Grammar:
        self._slot_cache: dict[str, dict | None] = {}
        learned = self.kb.learned_words()
        grammar = prebuilt if prebuilt is not None and not learned else \
            Grammar(self.base_vocabulary.with_words(learned))
        grammar.stage_families = stage_families(self.stages)
        return grammar

    def _learn_word(self, word: str, category: str) -> None:
        self.kb.add_word(word, category)
        self.grammar = self._build_grammar()

    def set_option(self, key: str, value: str) -> None:
        """A run-time option by its text; ValueError (nothing changed) for a bad one."""
        self.options.set(key, value)
        value = value.strip()
        if key == "confirm":
            self.ctx.confirmation = ConfirmationPolicy(mode=self.options.confirm, streak=self.options.confirm_streak)
        elif key == "vision_noise" and self.robot is not None:
            self.robot.set_vision_noise(self.options.vision_noise)
        elif key == "scene":
            if self.robot is None:
                if self.robot_factory is None:
                    raise ValueError("this session has no simulated workcell")
                self.robot = self.robot_factory(value, self.options)
                self.ctx.robot_side = lambda: self.robot
            else:
                self.robot.set_scene(value)

    # ------------------------------------------------------------------ simulated time (transcripts)
    def teleop(self, path) -> list[str]:
        """``@teleop path``: stream a hand-pose file into the teleoperation agent."""
        if self.robot is None:
            return ["There is no workcell to teleoperate; lay one out with @scene first."]
        return self.robot.attach_stream(path)

    def speech_names(self) -> list[str]:
        """Object, task and subtask names the speech grammar should know."""
        names = [o.name for o in self.kb.objects()]
        for task in self.kb.tasks(named_only=False):
            names.extend(n.name for n in task.root.walk() if n.name)
        return sorted(set(names))

    def audio(self, path) -> list[str]:
        """``@audio clip.wav``: the next teacher turn, recognized through the active stage's grammar."""
        if self.voice is None:
            return ["Speech input is not available in this session."]
        intent, hearing = self.voice.recognize_file_heard(path, self.grammar, self.current, self.speech_names(),
                                                          expecting=self.expecting())
        return self.handle_heard(intent, hearing).utterances

    def handle_heard(self, intent: I.Intent | None, hearing: I.Hearing | None = None) -> Reply:
        """A recognized utterance: rejected or out-of-grammar speech is not acted upon. ``hearing`` carries the
        recognizer's confidence to the stages (spoken with an unknown score when not given)."""
        if intent is None or isinstance(intent, I.Unparsed):
            self._reply = Reply(intent=intent)
            self._say("not_caught")
            return self._reply
        return self.handle_intent(intent, hearing if hearing is not None else I.Hearing(spoken=True))

    def wait(self, what: str) -> list[str]:
        """``@wait``: simulated time passes; what the robot says meanwhile is returned in order."""
        if self.robot is None:
            return []
        self.robot.wait(what)
        return self.poll().utterances

    def expect(self, expectation) -> tuple[bool, str]:
        """``@expect``: a physical outcome judged on the workcell's ground truth (passed, measured)."""
        if self.robot is None:
            return False, "there is no workcell in this replay (lay one out with @scene)"
        return expectation.judge(self.robot)

    def advance_teleop_to(self, t: float) -> None:
        if self.robot is not None:
            self.robot.advance_stream_to(t)

    def close(self) -> None:
        if self.robot is not None:
            self.robot.close()
        self.kb.close()

    # ------------------------------------------------------------------ turns
    @property
    def stage(self):
        return self.stages[self.current]

    def expecting(self) -> I.Expecting | None:
        """What the current stage waits for next (the speech input listens for it first); ``None`` when nothing
        is, or when the stage cannot tell (then everything the stage takes is heard alike)."""
        try:
            return self.stage.expecting(self.ctx)
        except Exception as exc:  # a hint for the recognizer is never worth a lost turn
            log.warning("the %s stage could not say what it expects (%s)", self.current, exc)
            return None

    def start(self) -> Reply:
        """Nothing is said until the teacher speaks; kept for symmetry with speech front ends."""
        return Reply()

    def handle_text(self, text: str) -> Reply:
        """One typed (or transcript) turn; whatever goes wrong, the teacher gets an answer."""
        self._reply = Reply()
        with self._turn_boundary(text):
            intent = self.grammar.parse(text, self.current)
        if self._reply.utterances:  # the parse itself failed
            return self._reply
        return self.handle_intent(intent, I.TYPED)

    def handle_intent(self, intent: I.Intent, hearing: I.Hearing = I.TYPED) -> Reply:
        """One understood turn; ``hearing`` says how it came (typed input counts as certain)."""
        self._reply = Reply(intent=intent)
        self.ctx.show = self._reply_show
        self.ctx.hearing = hearing
        with self._turn_boundary(getattr(intent, "text", "")):
            self._route(intent)
            self._stage_events()
        return self._reply

    @contextmanager
    def _turn_boundary(self, text: str) -> Iterator[None]:
        """Every turn is answered: an unexpected error becomes one polite line and a log entry (with its
        traceback, which ``--debug`` also prints), and the session goes on. Each answer the teacher
        confirmed was committed when it was confirmed, so nothing confirmed is lost."""
        reconnections = self.kb.reconnections
        try:
            yield
        except KnowledgeBaseConnectionLost as lost:  # a shared knowledge base's server went away
            log.warning("the knowledge base connection was lost (stage %s): %s", self.current, lost)
            self._reply.utterances.append(describe(lost)[:1].upper() + describe(lost)[1:])
            if lost.ended:
                self._reply.quit = True
                return
            try:
                self._resync()
            except Exception as exc:  # lost again at once: the session cannot go on
                log.exception("the dialogue could not follow the saved progress again")
                self._reply.utterances.append(describe(exc)[:1].upper() + describe(exc)[1:])
                self._reply.quit = True
            return
        except Exception as exc:
            log.exception("a turn failed (stage %s, utterance %r)", self.current, str(text)[:200])
            self._reply.utterances.append(self.wording.render("internal_error", problem=describe(exc).rstrip(".")))
        if self.kb.reconnections != reconnections:  # said first: the robot's question stays the last line
            self._reply.utterances.insert(0, self.wording.render("connection_restored"))

    def _resync(self) -> None:
        """After a change that the server lost: the dialogue goes on from what is saved (as after a
        restart and 'continue'), so what the robot believes and what is stored agree again."""
        session = self.ctx.session
        self.ctx.memory = StageMemory()
        self.current = "greeting"
        if session is None:
            return
        self.ctx.session = self.kb.session(session.id)
        self._say("connection_resync", stage=self.ctx.session.stage)
        self._transition(self.ctx.session.stage)

    def _stage_events(self) -> None:
        """What the stage says by itself right now (e.g. the subtask a run has just started) joins the reply."""
        target = self.stage.poll(self.ctx)
        if target is not None:
            self._transition(target)

    def _route(self, intent: I.Intent) -> None:
        stage = self.stage
        spelling, self.ctx.memory.spelling_offer = self.ctx.memory.spelling_offer, None
        if spelling is not None and isinstance(intent, I.Yes):  # "did you mean …?" — yes
            meant = self.grammar.parse(spelling, self.current)
            if not isinstance(meant, I.Unparsed):
                self._route(meant)
                return
        offer, self.ctx.memory.perform_offer = self.ctx.memory.perform_offer, None
        if offer is not None and isinstance(intent, (I.Yes, I.No)):  # "perform X" asked in a teaching
            if isinstance(intent, I.Yes):
                self._start_perform(*offer)
            else:
                self._say("teaching_goes_on")
            return
        if isinstance(intent, I.Stop):
            if self.robot is not None:
                self.robot.stop()
            self._say("stopped")
            stage.on_stop(self.ctx)
            return
        if isinstance(intent, I.Quit):
            self._say("goodbye" if self.kb.saves else "goodbye_unsaved")
            self._reply.quit = True
            return
        if isinstance(intent, I.Help):
            examples = list(stage.examples_for(self.ctx)) or ["go to the next teaching and learning stage"]
            self._say("help", title=STAGE_TITLES.get(self.current, self.current), examples=examples)
            return
        if isinstance(intent, I.ShowStructure):
            self._show_structure()
            return
        if isinstance(intent, I.GoToStage):
            self._navigate(intent.target)
            return
        if (isinstance(intent, I.Feedback) and normalize(intent.text) == "go back"
                and "feedback" not in stage.accepts and "no" in stage.accepts):
            intent = I.No(text=intent.text, redo=True)  # "go back" where nothing moves: take the answer back
        if isinstance(intent, (I.InsertStep, I.DeleteStep)):
            self._edit(intent)
            return
        if intent.family in stage.accepts:
            target = stage.handle(intent, self.ctx)
            if target is not None:
                self._transition(target)
            return
        if intent.family in EDIT_FAMILIES and self.current in EDITING_STAGES and self.ctx.session is not None:
            self._change(intent)
            return
        if isinstance(intent, I.RobotDoes):  # "you do X" outside the demonstration of the whole task
            found = find_learned_subtask(self.kb, intent.name, self.ctx.task_id)
            self._say("you_do_outside_demonstration", name=intent.name,
                      learned=found is not None and found.span is not None)
            return
        if isinstance(intent, I.Greeting) and self.current != "greeting" and self.ctx.session is not None:
            # a hello in the middle of a teaching is answered; it does not end the teaching
            self._say("greeting_during_teaching", title=STAGE_TITLES.get(self.current, self.current))
            return
        if isinstance(intent, (I.Greeting, I.TeachTask)):
            greeting = self.stages["greeting"]
            if self.current != "greeting":
                self._leave_to("greeting", announce=False)
            target = greeting.handle(intent, self.ctx)
            if target is not None:
                self._transition(target)
            return
        if isinstance(intent, I.PerformTask):
            self._perform(intent.name, intent.kind)
            return
        if isinstance(intent, I.Unparsed):
            meant = self._spelling_offer(intent)
            if meant is not None:
                self.ctx.memory.spelling_offer = meant[0]
                self._say("did_you_mean", word=meant[1], meant=meant[2])
            elif intent.unknown_words:
                self._say("not_understood_words", words=list(intent.unknown_words))
            else:
                self._say("not_understood")
            return
        self._say("cant_now", examples=list(stage.examples_for(self.ctx)))

    def _spelling_offer(self, intent: I.Unparsed) -> tuple[str, str, str] | None:
        """(the utterance as probably meant, the unknown word, the word meant) when replacing each
        unknown word by the one known word near it (two letters at most) gives an utterance this
        stage understands; None otherwise."""
        text = getattr(intent, "text", "") or ""
        unknown = list(intent.unknown_words or ())
        if not text or not unknown:
            return None
        fixes = {w: self.grammar.nearest_word(w) for w in unknown}
        if any(v is None for v in fixes.values()):
            return None
        meant = " ".join(fixes.get(w, w) for w in normalize(text).split())
        if isinstance(self.grammar.parse(meant, self.current), I.Unparsed):
            return None
        first = unknown[0]
        return meant, first, fixes[first]

    def _perform(self, name: str, kind: str | None = None) -> None:
        """"please perform the task X for me" (§4.2.6): a learned task on the current setup, outside teaching;
        "please perform SUBTASK": a learned subtask on its own, in any stage (the teaching goes on after it)."""
        task = self.kb.find_task(name) if kind != "subtask" else None
        if task is None or (not has_learned_motion(self.kb, task.id)
                            and find_learned_subtask(self.kb, name, self.ctx.task_id) is not None):
            self._perform_subtask(name)
            return
        if not has_learned_motion(self.kb, task.id):
            self._say("perform_not_learned", name=name)
            return
        if self.robot is None:
            self._say("no_workcell")
            return
        teaching = self.ctx.session is not None and self.current not in ("greeting", "perform")
        if teaching:  # leaving a teaching is the teacher's choice, not a side effect
            self.ctx.memory.perform_offer = (task.id, name)
            taught = self.kb.task(self.ctx.session.task_id).name
            self._say("perform_leaves_teaching", name=name, teaching=taught or "this task")
            return
        self._start_perform(task.id, name)

    def _perform_subtask(self, name: str) -> None:
        found = find_learned_subtask(self.kb, name, self.ctx.task_id)
        if found is None:
            self._say("unknown_task", name=name)
            return
        if found.span is None:
            self._say("subtask_not_learned", name=name, task=found.task.name or "this task")
            return
        if found.needs_first:
            self._say("subtask_needs_first", name=name, first=found.needs_first)
            return
        if self.robot is None:
            self._say("no_workcell")
            return
        back = self.current if self.ctx.session is not None and self.current not in ("greeting", "perform") else None
        self._start_perform(found.task.id, name, span=found.span, back=back)

    def _start_perform(self, task_id: int, name: str, span=None, back: str | None = None) -> None:
        if self.current != "perform" and not self.stage.may_leave(self.ctx):
            return
        memory = self.ctx.memory
        memory.perform_task_id, memory.perform_task_name = task_id, name
        memory.perform_span = span
        if self.current != "perform":
            memory.perform_return = back
        self._say("perform_set_up", name=name)
        self._leave_to("perform")

    def _edit(self, intent: I.InsertStep | I.DeleteStep) -> None:
        """"insert a step after X" / "delete the step X" in any teaching stage (issue 20): the structure
        changes, a learned part it touches is marked as needing a new demonstration; an inserted step is
        asked about in the introduction."""
        if self.ctx.session is None:
            self._say("no_teaching_yet")
            return
        moving = self.robot is not None and (self.robot.following() or self.robot.task_follower() is not None)
        if self.current == "perform" or moving:
            self._say("edit_while_moving")
            return
        if isinstance(intent, I.InsertStep):
            if insert_step(self.ctx, intent.anchor, intent.where):
                self._transition("introduction")
        elif delete_step(self.ctx, intent.name) and self.current == "introduction":
            self._transition("introduction")  # asked again from what the tree holds now

    def _change(self, intent: I.Intent) -> None:
        """The introduction's answers (a node's name, hand actions, objects) and "tell me about X" in
        the stages after it (issue 20); not while the arm moves."""
        if not isinstance(intent, I.AskAbout) and self.robot is not None and (
                self.robot.following() or self.robot.task_follower() is not None):
            self._say("edit_while_moving")
            return
        change_in_stage(self.ctx, intent)

    def poll(self) -> Reply:
        """What the robot says by itself since the last turn (announcements, the end of a run)."""
        self._reply = Reply()
        with self._turn_boundary("(robot events)"):
            self._stage_events()
        return self._reply

    # ------------------------------------------------------------------ stages
    def _navigate(self, target: str) -> None:
        if self.ctx.session is None:
            self._say("no_teaching_yet")
            return
        destination = resolve(self.current, target)
        if destination is None:
            self._say("no_stage_there", direction=target)
            return
        self._transition(destination)

    def _leave_to(self, name: str, announce: bool = True) -> None:
        self.stage.leave(self.ctx)
        self.current = name
        if announce:
            self.stage.enter(self.ctx)

    def _transition(self, target: str) -> None:
        destination = resolve(self.current, target) if target in ("next", "previous") else target
        if destination is None:
            self._say("no_stage_there", direction=target)
            return
        if destination == FINISHED:
            self.ctx.save_progress(finished=True)
            self.kb.release_task(self.ctx.session.task_id)
            self.ctx.session = None
            self._say("teaching_finished")
            self._leave_to("greeting")
            return
        if destination != self.current and not self.stage.may_leave(self.ctx):
            return
        if destination != "greeting":
            self.ctx.save_progress(stage=destination)
        self._leave_to(destination)

    def _show_structure(self) -> None:
        task_id = self.ctx.task_id
        if task_id is None:
            tasks = self.kb.tasks()
            if not tasks:
                self._say("no_structure")
                return
            task = tasks[-1]
        else:
            task = self.kb.task(task_id)
        if task.root.name is None and not task.root.children:
            self._say("no_structure")
            return
        self._say("structure_caption", name=task.root.name or "this task")
        self._reply.displays.append(task_tree(task.root))

    def status(self) -> dict[str, str]:
        """What the REPL's toolbar shows."""
        return {"stage": STAGE_TITLES.get(self.current, self.current),
                "focus": self.ctx.memory.focus if self.current == "background" else "",
                "node": self.stage.status(self.ctx)}
