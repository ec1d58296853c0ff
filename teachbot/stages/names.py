"""The stages by name: the one list of them (the command line reads it without loading the stages)."""

#: The teaching stages in the order a teaching goes through them (§3.1.2); the exploration opens it.
TEACHING_ORDER: tuple[str, ...] = ("exploration", "background", "introduction", "stepwise", "demonstration",
                                   "learning", "practice")
#: Stages a teacher can name (``teachbot listen --stage``, "go to the … stage"): all but the exploration.
NAMED_STAGES: tuple[str, ...] = ("greeting", *TEACHING_ORDER[1:])
