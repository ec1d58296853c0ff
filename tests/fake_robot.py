"""An in-memory robot behind the stages' seam (``teachbot.stages.robot.Robot``), for dialogue-only tests.

It explores by handing back the objects it was given and "records" a demonstration by
handing back a record it was given (which holds the teacher's cues and commands already);
it cannot perform a task. End-to-end tests use the real simulator instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace


@dataclass
class Verdict:
    allowed: bool = True
    reason: str = ""

    def __bool__(self) -> bool:
        return self.allowed


@dataclass
class FakeRobot:
    objects: list = field(default_factory=list)  # what an exploration finds: (name, pose) pairs
    record: dict | None = None  # what a demonstration records
    calls: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._following = False
        self._recording: dict | None = None

    # looking
    def explore(self, known):
        self.calls.append("explore")
        return SimpleNamespace(objects=[SimpleNamespace(name=n, pose=p, features=None) for n, p in self.objects])

    def object_under_gripper(self, known):
        return None

    def features_of(self, detected) -> dict:
        return {}

    # teleoperation and its recording
    def follow(self, resume: bool = False) -> Verdict:
        self.calls.append("follow")
        self._following = True
        if self.record is not None and (not resume or self._recording is None):
            self._recording = {k: v for k, v in self.record.items() if k != "ground_truth"}
        return Verdict()

    def following(self) -> bool:
        return self._following

    def stop_following(self) -> None:
        self._following = False

    def dropped_hand_poses(self) -> int:
        return 0

    # the recording already holds the teacher's cues and commands at their times: the calls are only noted
    def add_cue(self, text: str) -> None:
        self.calls.append(f"cue {text}")

    def start_pour(self, direction: str) -> Verdict:
        self.calls.append(f"pour {direction}")
        return Verdict()

    def stop_pour(self) -> None:
        self.calls.append("stop pouring")

    def recording(self) -> dict | None:
        return self._recording

    def replay(self, record: dict, start: float, end: float) -> bool:
        self.calls.append(f"replay {start:.1f}-{end:.1f}")
        return True

    # performing a learned task: not in a dialogue-only test
    def robot_pose(self):
        return (0.5, 0.0, 0.4, 0.0, 0.0, 0.0, 1.0)

    def check_task_path(self, path, skills=()):
        return SimpleNamespace(ok=False, unreachable_critical=[])

    def start_task(self, *args, **kwargs) -> Verdict:
        return Verdict(False, "this is a robot without arms")

    def task_events(self) -> list:
        return []

    def task_follower(self):
        return None

    def task_path_changed(self) -> None: ...

    def pause_task(self) -> None: ...

    def resume_task(self) -> None: ...

    def abort_task(self) -> None: ...

    def task_recording(self) -> dict | None:
        return None

    def note_task_event(self, kind: str, text: str) -> None: ...

    def recover(self) -> list[str]:
        return []

    def sim_time(self) -> float:
        return 0.0

    def stop(self) -> None:
        self.calls.append("stop")
        self._following = False

    def close(self) -> None:  # the dialogue manager lets its robot go
        self.calls.append("close")
