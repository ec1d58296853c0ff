"""Running a learned task: planning a run for the current setup, following its path, performing it.

Between the stages (which decide when and what to run) and the hardware (which moves):

* :mod:`teachbot.execution.plan` — one function plans a run: the objects found → their frames
  → the task path (§3.3.4, any-order subtasks in the order the setup favours) → the skills
  and the primitive subtasks on that path → the taught speeds;
* :mod:`teachbot.execution.following` — progress-driven path following (§3.3.4.4);
* :mod:`teachbot.execution.performer` — the Task-Performing Agent (§4.2.6) that follows the
  path on the arm, acts the skills and checks reachability.
"""
