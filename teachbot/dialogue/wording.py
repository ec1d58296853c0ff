"""Everything the robot says, in one catalogue: ``render(key, **params) -> str``.

Stages name what to say (a key and its facts); the sentences live here so the
robot's voice stays consistent and can be reworded in one place.
"""

from __future__ import annotations

from typing import Any, Callable

_NUMBERS = ["zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven",
            "twelve", "thirteen", "fourteen", "fifteen", "sixteen", "seventeen", "eighteen", "nineteen", "twenty"]
_ORDINALS = ["zeroth", "first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth", "ninth", "tenth",
             "eleventh", "twelfth"]
STAGE_TITLES = {
    "greeting": "greeting", "exploration": "workspace exploration",
    "background": "check background knowledge", "introduction": "introduce overall task",
    "stepwise": "teach task step by step", "demonstration": "demonstrate task in whole",
    "learning": "robot learning", "practice": "practice task", "perform": "perform task",
}


def number(n: int) -> str:
    return _NUMBERS[n] if 0 <= n < len(_NUMBERS) else str(n)


def ordinal(n: int) -> str:
    return _ORDINALS[n] if 0 <= n < len(_ORDINALS) else f"{n}th"


def listing(items: list[str], conj: str = "and") -> str:
    items = [str(i) for i in items]
    if not items:
        return "nothing"
    if len(items) == 1:
        return items[0]
    if len(items) == 2:
        return f"{items[0]} {conj} {items[1]}"
    return ", ".join(items[:-1]) + f", {conj} {items[-1]}"


def hand_phrase(actions) -> str:
    actions = list(actions or [])
    if not actions:
        return "no hand action"
    return listing([f"{a} gripper" for a in actions])


def plural(n: int, word: str) -> str:
    return f"{number(n)} {word}{'' if n == 1 else 's'}"


def _answer_phrase(answers, kind: str) -> str:
    parts = []
    for f, value in answers:
        if f == "name":
            parts.append(f"the {kind} name is {value}")
        elif f == "steps":
            parts.append(f"the {kind} has {plural(int(value), 'step')}" if value else f"the {kind} has zero steps")
        elif f == "hand":
            if not value:
                parts.append("there is no hand action")
            else:
                parts.append(f"the involved robot hand action is {hand_phrase(value)}" if len(value) < 2
                             else f"the involved robot hand actions are {hand_phrase(value)}")
    text = ", and ".join(parts)
    return text[:1].upper() + text[1:]


def _object_summary(name, roles, places, docking, grasping, identifiable) -> str:
    out = [f"The name of the object is {name}."]
    out.append(f"Its task-related functional role is {roles}." if roles else "Its functional role is not specified yet.")
    if places:
        out.append(f"Its typical staying places are {listing(places)}.")
    if docking or grasping:
        out.append(f"It has {number(docking)} docking pose and {number(grasping)} grasping pose."
                   if docking == grasping == 1 else
                   f"It has {plural(docking, 'docking pose')} and {plural(grasping, 'grasping pose')}.")
    if not identifiable:
        out.append("I know its name but cannot identify it by sight yet.")
    return " ".join(out)


def _task_summary(name, goal, children, hand_count, object_count, primitive, hand_actions) -> str:
    out = [f"Its name is {name}."]
    if goal:
        out.append(f"Its goal is {goal}.")
    if primitive:
        out.append(f"It is a primitive subtask with {hand_phrase(hand_actions)}.")
    else:
        out.append(f"It has {plural(len(children), 'subtask')}: {listing(children)}.")
        out.append(f"{plural(hand_count, 'robot gripper action').capitalize()} "
                   f"{'is' if hand_count == 1 else 'are'} involved.")
    out.append(f"{plural(object_count, 'object').capitalize()} {'is' if object_count == 1 else 'are'} involved.")
    return " ".join(out)


def _changed(attribute, old, new) -> str:
    label = {"color": "main color", "roles": "functional role", "places": "typical staying places",
             "name": "name"}.get(attribute, attribute)
    fmt = lambda v: listing(v) if isinstance(v, list) else v  # noqa: E731
    verb = "are" if attribute == "places" else "is"
    if old in (None, "", []):
        return f"Its {label} {verb} now {fmt(new)}."
    return f"Its {label} {'have' if attribute == 'places' else 'has'} changed from {fmt(old)} to {fmt(new)}."


def _name_help(name: str, advice) -> str:
    why = {"no_action": (f": {advice.word} is not an action I know, and a name starts with one"
                         if advice is not None and advice.word else ""),
           "no_object": ": it does not name an object I know",
           "order": ": its words are not in the order a name takes (an action, then the object)"}
    text = f"I cannot use {name} as a name" + (why.get(advice.problem, "") if advice is not None else "") + "."
    if advice is not None and advice.suggestion:
        return text + f" Did you mean '{advice.suggestion}'?"
    return text + " A name starts with an action and names the object, for example 'pick up knife' or " \
                  "'place knife onto placemat'."


def _review(name, steps, hand, kind) -> str:
    if steps == 0:
        detail = f"a primitive subtask with {hand_phrase(hand)}" if hand is not None else "a primitive subtask"
    elif steps is None:
        detail = "its number of steps is not known yet"
    else:
        detail = f"it has {plural(steps, 'step')}"
    return f"This {kind} is {name}; {detail}. Is this right?"


def _a(name: str) -> str:
    return f"{'an' if name[:1].lower() in 'aeiou' else 'a'} {name}"


def _times(n: int) -> str:
    return {0: "never", 1: "once", 2: "twice"}.get(n, f"{number(n)} times")


def _failure_reason(failure) -> str:
    """Why the learning failed (``teachbot.learning.failure.LearningFailure``), in the teacher's words."""
    cause = getattr(failure.cause, "value", failure.cause)
    obj, prim, hand = failure.object, failure.primitive, failure.hand_action
    verb = {"close": "closes", "open": "opens"}.get(hand or "", "acts")
    if cause == "object not seen":
        return (f"I could not see {_a(obj)} when I explored my workspace, so the demonstration cannot show "
                f"{prim}. Please put the {obj} in my workspace, say 'it is ready' and demonstrate the task again.")
    if cause == "object not engaged":
        return (f"In the demonstration the gripper never closes near the {obj}, so it does not show {prim}. "
                f"Please demonstrate again and grasp the {obj}.")
    if cause == "hand action not shown":
        return (f"You told me that {prim} needs the hand action {hand} gripper, but in the demonstration the "
                f"gripper {verb} {_times(failure.shown)}, and the task needs it {_times(failure.introduced)}.")
    if cause == "hand action against verb":
        meant = "close" if hand == "open" else "open"
        return (f"You told me that {prim} needs the hand action {hand} gripper, but {prim} sounds as if it "
                f"should {meant} the gripper, and the demonstration does not show the hand actions you gave. "
                f"Perhaps its hand action should be {meant} gripper; you can change it in the overall task "
                "introduction stage.")
    if cause == "hand action not introduced":
        return (f"In the demonstration the gripper {verb} {_times(failure.shown)}, but the subtasks you introduced "
                f"{hand} it {_times(failure.introduced)}.")
    if cause == "too few segments":
        return f"I could not find a segment of the demonstration of its own for {prim}."
    return f"I am least sure where {prim} happens in the demonstration." if prim else \
        "The demonstration does not match the subtasks well enough."


TEMPLATES: dict[str, str | Callable[..., str]] = {
    # greeting and start
    "greeting": "Hi, what can I do for you?",
    "greeting_during_teaching": lambda title: f"Hello again. We are still in the {title} stage; let us go on.",
    "greeting_daytime": lambda daytime: f"Good {daytime}, what can I do for you?",
    "teaching_finished": "This teaching is finished. What else can I do for you?",
    "what_can_i_do": "What can I do for you? You can say 'I would like to teach you a task'.",
    "lets_start": "That is great. Let's start.",
    "resume_offer": lambda task: (f"The last task, {task}, has not been completely taught and learned yet. "
                                  "Do you want to continue this teaching?"),
    "task_in_use": lambda task, holder: (f"The task {task} is being taught right now by {holder}, so I cannot "
                                         "continue it here: two teachers cannot teach one task at once."),
    "resuming": lambda stage: f"Good, we continue where we stopped, in the {STAGE_TITLES.get(stage, stage)} stage.",
    "exploration_prompt": ("Please put the objects involved in the task in place, then say 'it is ready' to me, "
                           "and I will explore my workspace to find them."),
    "no_vision_exploration": ("Thank you. No workcell is laid out in this session, so there is nothing for me to "
                              "explore; I will work with what I already know."),
    "needs_workcell": lambda title: (f"The {title} stage needs the robot's workcell, and none is laid out in this "
                                     "session."),
    "stopped_following": "I have stopped following you.",
    "hand_poses_dropped": lambda count: (f"While I followed you, {plural(count, 'message')} from the tracker "
                                         f"{'was' if count == 1 else 'were'} not a hand pose; I ignored "
                                         f"{'it' if count == 1 else 'them'}."),
    "exploration_done": lambda count: f"Exploration is finished. {plural(count, 'object').capitalize()} "
                                      f"{'is' if count == 1 else 'are'} detected.",
    "say_ready": "When the objects are in place, please say 'it is ready'.",
    "stage_entered": lambda title: f"We are now in the {title} stage.",
    # stage 1
    "background_offer": ("We are now in the stage of checking my background knowledge. "
                         "Do you want to test my background knowledge needed for the new task?"),
    "background_instructions": ("You can ask me about the objects and tasks I know: an object's name, colour, "
                                "typical places and functional roles; a task's name, goal and subtasks. "
                                "When you are done, say 'go to the next teaching stage'."),
    "focus_now": lambda focus, other: (f"We are now focusing on {focus}. To ask about {other}, "
                                       f"say 'switch to {other}'."),
    "background_what_next": "Ask me about an object or a task, or say 'go to the next teaching stage'.",
    "no_teleoperation_yet": "No workcell is laid out in this session, so there is no arm to teleoperate.",
    "already_explored": "I have already explored the workspace for this teaching.",
    "word_learned": lambda word, category: f"Thank you. I have learned that {word} is "
                                           f"{'a direction' if category == 'dir_prep' else 'an ' + category if category[0] in 'aeiou' else 'a ' + category}.",
    "which_word": "Which word do you mean? You can say, for example, 'wipe is an action'.",
    "which_object": "Which object do you mean? Please name it, for example 'tell me your knowledge about knife'.",
    "unknown_object": lambda name: f"I do not know an object called {name}.",
    "which_task": "Which task do you mean? Please name it, for example 'tell me your knowledge about pour juice'.",
    "unknown_task": lambda name: f"I do not know a task or subtask called {name}.",
    "objects_known": lambda count, names, other_count, others: (
        f"There {'is' if count == 1 else 'are'} {plural(count, 'object')} I can identify: {listing(names)}. "
        f"There {'is' if other_count == 1 else 'are'} also {plural(other_count, 'object')} I know only by name: "
        f"{listing(others)}."),
    "object_summary": _object_summary,
    "cannot_see_yet": "No workcell is laid out in this session, so I cannot see which object this is.",
    "nothing_under_gripper": "I do not see any object under my gripper.",
    "object_name": lambda name: f"The name of the object is {name}.",
    "cannot_recognize": "I cannot recognise this object. Please tell me its name.",
    "object_color": lambda color: f"Its main color is {color}." if color else "Its main color is not specified yet.",
    "object_roles": lambda roles: (f"Its task-related functional role is {roles}." if roles
                                   else "Its functional role is not specified yet."),
    "object_places": lambda places: (f"Its typical staying places are {listing(places)}." if places
                                     else "Its typical staying places are not specified yet."),
    "object_pose": lambda pose, count: (f"It has {plural(count, pose)}." if count
                                        else f"I do not have a {pose} for it yet."),
    "object_attribute_changed": _changed,
    "object_learned": lambda name, existed: (f"Thank you. I will recognise this object as {name} from now on."),
    "name_taken": lambda name: f"I already know an object called {name}.",
    "tasks_known": lambda count, names, unfinished: (
        (f"I have learned {plural(count, 'task')}: {listing(names)}." if count else "I have not learned any task yet.")
        + (f" I also know the structure of {listing(unfinished)}, but I have not learned how to do "
           f"{'it' if len(unfinished) == 1 else 'them'} yet." if unfinished else "")),
    "task_summary": _task_summary,
    "task_steps": lambda count, children: (f"It has {plural(count, 'subtask')}: {listing(children)}." if count
                                           else "It is a primitive subtask; it has no steps."),
    "task_name": lambda name: f"Its name is {name}.",
    "task_goal": lambda goal: f"Its goal is {goal}." if goal else "Its goal is not specified yet.",
    "task_goal_changed": lambda goal: f"The goal is now {goal}.",
    "task_actions": lambda actions: f"The involved actions are {listing(actions)}.",
    "task_objects": lambda objects: f"The involved objects are {listing(objects)}.",
    "task_hand_actions": lambda actions: (f"The involved robot hand actions are {hand_phrase(actions)}." if actions
                                          else "No robot hand action is involved."),
    "task_name_changed": lambda old, new, learned=False, needs_demonstration=False: (
        f"The name has changed from {old} to {new}."
        + (" The motion I learned for it stays as it was." if learned else "")
        + (f" {new} involves other objects than the ones I learned it with, so it needs a new demonstration; "
           "what I learned of everything else is kept." if needs_demonstration else "")),
    "renamed_learned": lambda needs_demonstration: (
        "It now involves other objects than the ones I learned it with, so it needs a new demonstration; what I "
        "learned of everything else is kept." if needs_demonstration else
        "I had learned it under its old name; the motion I learned for it stays as it was."),
    "not_in_this_task": lambda name: (f"{name} is not a step of the task we are teaching; I change other tasks "
                                      "in the check background knowledge stage."),
    "name_unchanged": lambda name: f"It is already called {name}; nothing has changed.",
    "name_in_use": lambda name, task: (f"{task} already has a step called {name}. Please choose another name, so "
                                       "that I can tell the two apart."),
    "which_step": ("Which step do you mean? Ask me about it first, for example 'tell me about pick up knife', "
                   "then tell me its new name, hand action or objects."),
    "no_such_step": lambda name, count: (f"{name} has no step there" + (f"; it has {plural(count, 'step')}."
                                                                         if count else "; it is a primitive subtask.")),
    "objects_in_background": lambda name=None: (
        (f"{name} is an object. " if name else "")
        + "I talk about objects and their names in the check background knowledge stage. Say 'go to the check "
          "background knowledge stage' to go there."),
    "no_objects_to_change": lambda name: (f"The name {name} does not name an object I could replace. Tell me its "
                                          "new name instead, for example 'the subtask name is pick up spoon'."),
    "hand_actions_only_primitive": lambda name: (f"Only a primitive subtask has hand actions, and {name} "
                                                 "has steps of its own."),
    "hand_actions_changed": lambda name, actions, needs_demonstration=False: (
        (f"The hand action of {name} is now {hand_phrase(actions)}." if actions else f"{name} now has no hand action.")
        + (f" I learned {name} with other hand actions, so it needs a new demonstration; what I learned of "
           "everything else is kept." if needs_demonstration else "")),
    "hand_actions_unchanged": lambda name, actions: (f"The hand action of {name} is already "
                                                     f"{hand_phrase(actions)}; nothing has changed."),
    "cannot_change_steps": "I cannot change the number of subtasks of a task I already know.",
    # stage 2
    "introduction_entered": ("We are now in the overall task introduction stage. You will describe the task's "
                             "structure to me; please answer in complete sentences, such as 'the task name is "
                             "lay out table', 'it has two steps' or 'it is a primitive subtask'."),
    "building_step": lambda position, parent_kind, parent: (f"Now, we are to build the {ordinal(position)} step of "
                                                           f"the {parent_kind}: {parent}."),
    "at_node": lambda kind, name: f"We are at the {kind} {name}.",
    "ask_name": lambda kind: f"Please tell me the name of this {kind}.",
    "ask_steps": lambda kind: f"How many steps does this {kind} include?",
    "ask_hand_actions": "Please tell me the hand action involved in this primitive subtask.",
    "propose_hand_actions": lambda actions: (
        (f"I think the involved robot hand action is {hand_phrase(actions)}. " if actions
         else "I think there is no hand action in this subtask. ") + "Is this right?"),
    "confirm_answers": lambda answers, kind: f"{_answer_phrase(answers, kind)}. Is this right?",
    "reuse_offer": lambda name, learned, task, steps: (
        f"I have learned {learned} before" + ("" if learned == task else f", as a part of {task}")
        + (f" (its steps: {listing(list(steps))})" if steps else ", as a primitive subtask")
        + (f". It sounds the same as {name}" if learned != name else "")
        + ". Shall I use what I learned?"),
    "reused": lambda name, steps, task: (
        (f"Good, {name} is the task I learned" if name == task else f"Good, {name} is the one I learned in {task}")
        + (f", with its {plural(steps, 'step')}" if steps else "")
        + ". I copied what I learned, so we need not introduce it again."),
    "analogy_offer": lambda name, learned, steps, hands=None: (
        (f"I have learned {learned} before. Shall {name} have the same steps, {listing(list(steps))}? You "
         "would still demonstrate it.") if hands is None else
        (f"I have learned {learned} before. Shall {name} be a primitive subtask like it, with "
         + (f"the hand action {hand_phrase(hands)}" if hands else "no hand action")
         + "? You would still demonstrate it.")),
    "analogy_taken": lambda name, steps, hands=(), learned="", anchored=False, new_object="": (
        (f"Good, {name} has the steps {listing(list(steps))}, with the hand actions I learned for them. "
         if steps else f"Good, {name} is a primitive subtask with "
         + (f"the hand action {hand_phrase(list(hands))}. " if hands else "no hand action. "))
        + (f"I moved what I learned of {learned} onto the {new_object} as a start; your demonstration still "
           f"teaches it, and I will compare it with how {learned} went." if anchored
           else "I will learn its motion from your demonstration.")),
    "reuse_declined": lambda name: f"All right, we introduce {name} afresh.",
    "read_back": lambda answers, kind: f"{_answer_phrase(answers, kind)}.",
    "nothing_to_confirm": "There is nothing to confirm just now.",
    "nothing_to_undo": "There is no answer to take back just now.",
    "undone": "All right, I have taken back that answer.",
    "nothing_meant": "There is no name just now that I could change.",
    "meant_does_not_fit": lambda said, name: (
        f"I could not fit {said} into {name}. Please tell me the whole name again."),
    "introduction_expected": "I need an answer to my question.",
    "too_many_steps": lambda limit: (f"A task or subtask can have at most {number(limit)} steps; please group "
                                     "them into subtasks and tell me how many steps this one has."),
    "too_many_nodes": lambda limit: (f"A task can have at most {limit} subtasks in all, and this answer would "
                                     "go beyond that. Please tell me a smaller number of steps."),
    "say_name_first": "Please tell me the name first.",
    "say_steps_first": "Please tell me first how many steps it has, or that it is a primitive subtask.",
    "unknown_word": lambda word: (f"I do not know the word {word}. Is it an object, an action, a direction or a "
                                  f"modifier? You can say, for example, '{word} is an action'."),
    "name_syntax_help": lambda name, advice=None: _name_help(name, advice),
    "primitive_needs_target": lambda name, action, object: (
        f"A primitive subtask that {action}s something must say where it goes, for example "
        f"'{action} {object} onto placemat'."),
    "no_such_node": lambda where: f"There is no {where} subtask from here.",
    "review_node": _review,
    "introduction_done": lambda name, responses, minimum, efficiency: (
        f"Thank you. The structure of {name} is complete. You needed {responses} responses for it; the "
        f"reference's dialogue needs at least {minimum} for the same structure. "
        "We are going to the next teaching and learning stage."),
    # stages 3 and 4
    "exploration_report": lambda count, named, unnamed: (
        f"Exploration is finished. {plural(count, 'object').capitalize()} {'is' if count == 1 else 'are'} detected"
        + (f": {listing(named)}" if named else "")
        + (f", and {number(unnamed)} I cannot name yet" if unnamed else "") + "."),
    "following": lambda reason: "I am following you now.",
    "cannot_follow": lambda reason: f"I cannot follow you: {reason}.",
    "not_following": "I am not following you at the moment; say 'teleoperation system follow me' first.",
    "ready_while_following": ("I am following you now. Shall I stop following and look at my workspace again? "
                              "What you showed me since 'follow me' would not be kept."),
    "following_goes_on": "Good, I go on following you.",
    "following_stopped_to_look": "I stopped following you; what you showed me since 'follow me' is not kept.",
    "cue_heard": "Yes.",
    "pouring": lambda direction, reason: f"Pouring to the {direction}.",
    "cannot_pour": lambda direction, reason: f"I cannot pour: {reason}.",
    "pour_stopped": "Pouring stopped.",
    "nothing_recorded": "I did not record any motion; please demonstrate again.",
    "ask_satisfied": lambda seconds, events: (f"I recorded {seconds:.1f} seconds of demonstration with "
                                              f"{plural(events, 'cue')} and commands. Are you satisfied with the "
                                              "demonstration?"),
    "demonstration_entered": ("We are now in the demonstrate task in whole stage. Say 'teleoperation system follow "
                              "me', show me the whole task, say 'next step' at each new step, and say "
                              "'teleoperation system stop following me' at the end."),
    "offer_continue": "Do you want to continue the demonstration from where you stopped?",
    "continue_from_stop": ("All right: say 'teleoperation system follow me' and carry on from where you stopped; "
                           "I will add it to the same recording."),
    "teach_in_order": lambda name, first: (f"The steps there are taught in order: please teach {first} before "
                                           f"{name}."),
    "siblings_missing": lambda parent, missing: (
        f"You have taught part of {parent}, but not {listing(missing)}; its steps must all be taught, in order. "
        "Teach them, or say 'go to the next teaching and learning stage' again to leave anyway."),
    "demonstration_kept": "Thank you. I have kept this demonstration.",
    "objects_not_seen": lambda names: (
        f"I cannot see {listing([_a(n) for n in names])}; please put {'it' if len(names) == 1 else 'them'} in my "
        "workspace and say 'it is ready'."),
    "demonstrate_again": "All right. Please demonstrate again: say 'teleoperation system follow me' when you start.",
    "demonstration_what_next": "Say 'teleoperation system follow me' to start the demonstration.",
    "stepwise_entered": ("We are now in the teach task step by step stage. Tell me which subtask you will show, "
                         "for example 'the next subtask is pick up knife', or go to the next stage to skip this one."),
    "step_subtask_known": lambda name, primitive, children, hand_actions: (
        f"I have not learned {name} yet. "
        + (f"It is a primitive subtask with {hand_phrase(hand_actions)}." if primitive
           else f"It has {plural(len(children), 'step')}: {listing(children)}.")),
    "step_demonstrate": lambda name: (f"Please demonstrate {name}: say 'teleoperation system follow me' to start and "
                                      "'next step' between its steps."),
    "step_kept": "Thank you. Tell me the next subtask, or go to the next teaching and learning stage.",
    "which_subtask_first": "Please tell me first which subtask you will show, for example 'the next subtask is pick up knife'.",
    "stepwise_what_next": "Tell me the next subtask to teach, or say 'go to the next teaching and learning stage'.",
    # stage 5
    "learning_entered": "We are now in the learning stage. I am learning the task from your demonstration.",
    "no_demonstration": ("I have no demonstration of this task yet. Please go to the demonstrate task in whole "
                         "stage and show it to me."),
    "learning_failed_input": lambda problem: f"I could not use the demonstration: {problem}",
    "learned_report": lambda segments, seconds, skills, objects: (
        f"I have learned the task in {seconds:.2f} seconds. The demonstration has {plural(segments, 'segment')}."
        + (" The hand skills are " + listing([f"{s} at {t:.1f} seconds" for s, t in skills]) + "." if skills else "")
        + (" I engaged " + listing([f"{n} at {t:.1f} seconds" for n, t in objects]) + "." if objects else "")),
    "learning_failure_reason": _failure_reason,
    "learning_needs_help": lambda primitives: (
        "I could not match the demonstration to the subtasks you introduced. Please help me: I will go through "
        f"the {plural(primitives, 'subtask')} one by one. Say 'yes' if a segment is right, 'the next segment "
        "should belong to' a subtask, or 'segmentation move forward' or 'backward'."),
    "segment_belongs": lambda index, name, start, end: (
        f"Segment {index}, from {start:.1f} to {end:.1f} seconds, belongs to {name}. Is this right?"),
    "segment_paused": lambda name, start: f"Paused at the segment of {name}, which starts at {start:.1f} seconds.",
    "how_to_correct": lambda name: (f"Tell me which subtask it belongs to, for example 'the last segment should "
                                    f"belong to {name}', or say 'segmentation move forward'."),
    "unknown_primitive": lambda name, names: (f"{name} is not one of the primitive subtasks; they are "
                                              f"{listing(names)}."),
    "segment_already": lambda name: f"That segment already belongs to {name}.",
    "segment_would_empty": lambda name, taker: (
        f"Then {name} would have no part of the demonstration left, and every subtask needs a segment of its "
        f"own; I keep the boundary where it is. Say 'yes' if the segment is right, or choose another change."),
    "segment_not_neighbour": lambda name, left, right: (
        f"That segment lies between {left} and {right}; it can belong only to one of them, not to {name}, "
        "because the subtasks keep their order."),
    "no_segment_there": lambda name: (f"{name} is the last subtask: its segments can only be its own. To move "
                                      "where it starts, say 'segmentation move forward' or 'backward'."),
    "segment_reassigned": lambda name: f"All right, that segment belongs to {name} now.",
    "first_segment_fixed": "The first segment starts with the demonstration; it cannot move.",
    "boundary_moved": lambda name, start: f"{name} now starts at {start:.1f} seconds. Is this right?",
    "partition_confirmed": "Thank you. I have learned the task from the segmentation you confirmed and saved it.",
    "partition_saved_motion_kept": ("Thank you. I have saved the corrected segmentation. I keep the motion I "
                                    "learned before, because I could not learn it again from the corrected one."),
    "partition_saved_unlearned": ("Thank you. I have saved the corrected segmentation, but I could not learn the "
                                  "motion from it, so there is nothing I can practise yet. Please show me the task "
                                  "again: say 'go to the demonstrate task in whole stage'."),
    "propose_relationship": lambda name, relationship: (
        f"I think the steps of {name} can be done " + ("in any order" if relationship == "any_order"
                                                     else "optionally") + ". Is this right?"),
    "learning_done": "I have saved what I learned. We are going to the next teaching and learning stage.",
    # stage 6: practice, and performing a learned task
    "practice_entered": "Now I will practise the task, and you can correct me while I do it.",
    "not_learned_yet": ("I have not learned this task's motion yet. Let us go back to the robot learning stage "
                        "or demonstrate the task in whole first."),
    "set_up_objects": lambda again: (("Please set up the objects again, in new places if you like, "
                                      if again else "Please put the objects for the task in my workspace ")
                                     + "and say 'it is ready'."),
    "no_workcell": "There is no robot workcell in this session, so I cannot move.",
    "objects_missing": lambda names: (f"I cannot find the {listing(list(names))} in my workspace. Please put "
                                      f"{'it' if len(names) == 1 else 'them'} where I can reach and say 'it is "
                                      "ready'."),
    "objects_unreachable": lambda names: (f"I cannot reach the {listing(list(names))} where "
                                          f"{'it is' if len(names) == 1 else 'they are'} now. Please move "
                                          f"{'it' if len(names) == 1 else 'them'} a little closer to me and "
                                          "say 'it is ready'."),
    "cannot_adapt": lambda problem: f"I cannot plan the task for this setup: {problem}",
    "cannot_start_run": lambda reason: f"I cannot start: {reason}.",
    "practice_started": lambda half: (
        ("I am practising at half the speed you showed me and will name each subtask as I start it. Correct me "
         "at any time, for example 'move more left', 'turn more up', 'move faster' or 'stop'.")
        if half else "I am practising at the full speed you showed me."),
    "now_doing": lambda name: f"Now: {name}.",
    "correction_ack": lambda motion, direction, step, unit: (
        f"{'Moving' if motion == 'move' else 'Turning' if motion == 'turn' else 'Rolling'} more {direction}, "
        f"{step:.3g} {unit}."),
    "speed_ack": lambda faster: "A bit faster." if faster else "A bit slower.",
    "feedback_needs_run": "I am not moving a task right now. Say 'it is ready' and I will start.",
    "already_running": "I am already doing the task. Say 'stop' to stop me.",
    "not_running": "I am not following a task path right now.",
    "paused": "I have paused here. Say 'continue' when I may go on.",
    "resumed": "Going on.",
    "run_stopped": ("I am holding still where I stopped. Say 'continue' and I will go on from here, or set the "
                    "objects up and say 'it is ready' and I will start the task again."),
    "starting_afresh": lambda put_down, home, corrections: (
        (f"I kept your {plural(corrections, 'correction')}. " if corrections else "")
        + (f"I put the {listing(put_down)} down where I was" + (", and " if home else ". ") if put_down else "")
        + (("went" if put_down else "I went") + " back to my start pose. " if home else "")
        + "I will look at the setup again."),
    "run_refused": lambda reason: f"I had to stop: {reason}.",
    "run_interrupted": lambda corrections: (
        "The run was interrupted." + (f" I kept your {plural(corrections, 'correction')}." if corrections else "")
        + " Say 'it is ready' to try again."),
    "run_finished": lambda corrections: (
        "I have finished the task." + (f" I refined what I learned with your {plural(corrections, 'correction')} "
                                       "and saved it." if corrections else "")),
    "ask_acceptable": "Was my performance acceptable?",
    "full_speed_next": ("Good. Next I will practise at the full speed you showed me. Please set up the objects "
                        "again, in new places if you like, and say 'it is ready'."),
    "practise_again": lambda half: (
        f"Then I will practise again at {'half' if half else 'full'} speed; correct me as I go. Set up the "
        "objects and say 'it is ready'. If something bigger is wrong, we can go back to an earlier stage."),
    "ask_teaching_finished": "Is the teaching of this task finished?",
    "which_stage_or_again": ("Then say 'it is ready' for another practice, or tell me which stage to go back "
                             "to, for example 'go to the demonstrate task in whole stage'."),
    "performing": lambda name: f"I am performing {name}.",
    "performed": lambda corrections: (
        "I have finished the task." + (f" I kept your {plural(corrections, 'correction')}." if corrections else "")),
    "perform_not_learned": lambda name: (f"I know {name}, but I have not learned how to do it yet. Would you "
                                         "like to teach it to me? Say 'I would like to teach you a task'."),
    "perform_leaves_teaching": lambda name, teaching: (
        f"We are in the middle of teaching {teaching}. Everything you confirmed is saved. Shall I leave the "
        f"teaching now and perform {name}? You can come back to it later with 'I would like to teach you a task'."),
    "teaching_goes_on": "All right, we go on with the teaching.",
    "perform_set_up": lambda name: (f"I will perform {name}. Please put its objects in my workspace and say "
                                    "'it is ready'."),
    "performing_subtask": lambda name, task: (f"I am performing {name}, a part of {task}, and will name each "
                                              "step as I start it. Say 'stop' to stop me."),
    "performed_subtask": lambda name, corrections: (
        f"I have finished {name}." + (f" I kept your {plural(corrections, 'correction')} in the task it belongs to."
                                      if corrections else "")),
    "subtask_needs_first": lambda name, first: (
        f"{name} starts with the hand holding what {first} picked up, so {first} must come first. Ask me to "
        f"perform {first}, or a subtask that includes both."),
    "subtask_not_learned": lambda name, task: (
        f"I know {name} as a part of {task}, but I have not learned its motion yet"
        + (", or it was changed after I learned it" if task else "") + ". It needs a new demonstration."),
    "you_do_started": lambda name: (f"I am doing {name} myself now; I record it as part of the demonstration. "
                                    "Hold your hand still until I have finished."),
    "you_do_done": lambda name: (f"I have done {name}. I am going back to where your hand is; please go on "
                                 "demonstrating."),
    "you_do_stopped": lambda name, reason: (f"I stopped doing {name}" + (f": {reason}" if reason else "")
                                            + ". Your hand has the arm again."),
    "you_do_needs_following": lambda name: (f"I can do {name} myself inside the demonstration once I am "
                                            "following you. Say 'teleoperation system follow me' first."),
    "you_do_outside_demonstration": lambda name, learned: (
        "I do a part of the task myself only inside a demonstration of the whole task, while I follow your hand"
        + (f". To see me do {name} on its own now, say 'please perform {name}'." if learned else
           f"; and {name} is not a subtask I have learned, so I could not do it yet.")),
    "you_do_not_reused": lambda name, names: (
        "I can only do a subtask of this task that I learned before and you let me reuse"
        + (f", such as {listing(list(names), 'or')}" if names else "; this task has none")
        + f". Please demonstrate {name} yourself."),
    "reuse_report": lambda reused, performed, new, voted=(), anchored=(): (
        (f"I reused {listing(list(reused))}" if reused else "I reused nothing I had learned as it was")
        + (f"; I did {listing(list(performed))} myself in the demonstration, and the steps I started there "
           "counted as your cues" if performed else "")
        + (f"; you demonstrated {listing(list(voted))} yourself, and I divided your demonstration with the "
           "help of how it went when I learned it (where its hand actions fell and how long its steps took)"
           if voted else "")
        + (f". I learned {listing(list(new))} new from your demonstration" if new else "")
        + "".join(f"; for {name} I compared it with how {old} went when I learned it" for name, old in anchored)
        + "."),
    "step_inserted": lambda where, anchor, parent, learned: (
        f"I have inserted a new step {where} {anchor} in {parent}."
        + (f" {parent} was learned, so it needs a new demonstration; what I learned of everything else is kept."
           if learned else "") + " Let us describe the new step."),
    "step_deleted": lambda name, parent, heir, learned: (
        f"I have deleted {name} from {parent}."
        + (f" The part of the motion I learned for it now belongs to {heir}." if heir else "")
        + (f" {parent} needs a new demonstration; what I learned of everything else is kept." if learned else "")),
    "edit_not_the_task": lambda name: (f"{name} is the whole task, not a step of it. Name one of its steps, for "
                                       "example 'insert a step after pick up knife'."),
    "only_step": lambda name, parent: (f"{name} is the only step of {parent}, so I cannot delete it. You can "
                                       f"delete {parent} instead."),
    "edit_while_moving": "I cannot change the task's steps while I am moving. Say 'stop' first, or wait until I "
                         "have finished.",
    "parts_need_demonstration": lambda parts: (
        f"{listing(list(parts))} changed after I learned {'it' if len(parts) == 1 else 'them'}, so "
        f"{'it needs' if len(parts) == 1 else 'they need'} a new demonstration; I practise what I learned "
        "until then."),
    "back_to_stage": lambda stage: f"We go back to the {STAGE_TITLES.get(stage, stage)} stage.",
    # dialogue manager
    "cant_now": lambda examples: f"I can't do that now; here you can say: {listing(examples, 'or')}.",
    "not_understood": "Sorry, I did not understand that. Say 'what can I say' to hear what works here.",
    "did_you_mean": lambda word, meant: f"I do not know the word {word}. Did you mean {meant}?",
    "not_understood_words": lambda words: (f"Sorry, I did not understand that; I do not know the word "
                                           f"{listing(words, 'or')}."),
    "not_caught": "Sorry, I did not catch that.",
    "internal_error": lambda problem: (f"Sorry, something went wrong on my side ({problem}). Nothing you "
                                       "confirmed is lost; please go on, or say it another way."),
    "connection_restored": ("The connection to the shared knowledge base dropped for a moment and is back; "
                            "everything you confirmed is saved."),
    "connection_resync": lambda stage: (f"Let us go on from what is saved, in the {STAGE_TITLES.get(stage, stage)} "
                                        "stage."),
    "stopped": "Stopped.",
    "help": lambda title, examples: f"In the {title} stage you can say: {listing(examples, 'or')}.",
    "goodbye": "Goodbye. Everything you taught me is saved.",
    "goodbye_unsaved": "Goodbye. As agreed, nothing of this session was saved.",
    "no_teaching_yet": "We have not started a teaching yet. Say 'I would like to teach you a task' first.",
    "no_stage_there": lambda direction: f"There is no {direction} stage.",
    "structure_caption": lambda name: f"Here is the structure of {name}.",
    "no_structure": "There is no task structure yet.",
}


class Wording:
    """Renders catalogue keys into sentences."""

    def __init__(self, templates: dict[str, str | Callable[..., str]] | None = None) -> None:
        self.templates = dict(TEMPLATES if templates is None else templates)

    def render(self, key: str, **params: Any) -> str:
        template = self.templates[key]
        return template(**params) if callable(template) else template
