"""`teachbot knowledge export-dataset`: a task's demonstrations as a LeRobotDataset v3.0, read back with
pyarrow and checked against the published layout (meta/info.json, meta/tasks.parquet, the episodes'
metadata, data/chunk-000/file-000.parquet with LeRobot's default columns and language columns).

The demonstrations come from the synthetic teacher (``bench.synthetic_demo``, seed 5, as the
``learned_lay_out_table`` fixture) and a step-by-step one cut from it; the expected values are the
records' own samples and events, never the exporter's output."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from teachbot.app import open_knowledge_base
from teachbot.cli import main
from teachbot.tasks import load_task

LEROBOT_DEFAULT_COLUMNS = {"timestamp": pa.float32(), "frame_index": pa.int64(), "episode_index": pa.int64(),
                           "index": pa.int64(), "task_index": pa.int64()}
EPISODE_COLUMNS = {"episode_index", "tasks", "length", "data/chunk_index", "data/file_index", "dataset_from_index",
                   "dataset_to_index", "meta/episodes/chunk_index", "meta/episodes/file_index"}


@pytest.fixture(scope="module")
def exported(tmp_path_factory, learned_lay_out_table):
    from teachbot.bench.synthetic_demo import generate
    from teachbot.hardware.scene import load_scene

    folder = tmp_path_factory.mktemp("dataset")
    record = generate(load_task("lay_out_table"), load_scene("lay_out_table_demo"), 5)
    db = folder / "kb.sqlite"
    kb = open_knowledge_base(db)
    task = kb.import_structure(_structure(), learned=True)
    first = task.root.primitives()[0]
    n = 40
    step = {**record, "samples": {k: v[:n] for k, v in record["samples"].items()},
            "events": [e for e in record["events"] if e["t"] <= record["samples"]["t"][n - 1]]}
    kb.add_demonstration(task.id, step, node_id=first.id)
    kb.add_demonstration(task.id, record)
    kb.save_record(task.id, "learning_result", learned_lay_out_table.to_json())
    kb.close()
    out = folder / "lay_out_table_dataset"
    assert main(["knowledge", "export-dataset", "lay", "out", "table", "-o", str(out), "--db", str(db)]) == 0
    return out, [step, record], first.name, learned_lay_out_table.to_json()["assignment"]


def _structure():
    from pathlib import Path

    return json.loads((Path(__file__).resolve().parents[1] / "teachbot" / "data" / "tasks" / "lay_out_table.json")
                      .read_text())


def test_info_json_pins_the_format_and_describes_the_files(exported):
    out, records, _, _ = exported
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0"
    assert info["total_episodes"] == 2 and info["total_tasks"] == 1 and info["fps"] == records[1]["rate_hz"]
    assert info["total_frames"] == sum(len(r["samples"]["t"]) for r in records)
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    features = info["features"]
    for key in LEROBOT_DEFAULT_COLUMNS:
        assert features[key]["shape"] == [1]
    assert features["observation.state"] == {"dtype": "float32", "shape": [8],
                                             "names": ["x", "y", "z", "qx", "qy", "qz", "qw", "gripper"]}
    assert features["action"]["shape"] == [8]
    assert features["language_events"]["dtype"] == "language"


def test_the_frames_round_trip_through_pyarrow(exported):
    out, records, first, assignment = exported
    table = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet")
    info = json.loads((out / "meta" / "info.json").read_text())
    assert set(table.column_names) == set(info["features"])
    for name, kind in LEROBOT_DEFAULT_COLUMNS.items():
        assert table.schema.field(name).type == kind
    assert table.schema.field("observation.state").type == pa.list_(pa.float32(), 8)
    rows = table.to_pydict()
    assert rows["index"] == list(range(table.num_rows))
    start = 0
    for e, record in enumerate(records):
        n = len(record["samples"]["t"])
        mine = slice(start, start + n)
        assert rows["episode_index"][mine] == [e] * n and rows["frame_index"][mine] == list(range(n))
        state = np.asarray(rows["observation.state"][mine])
        pose = np.asarray(record["samples"]["pose"], dtype=np.float32)
        assert np.array_equal(state[:, :7], pose) and np.array_equal(state[:, 7], record["samples"]["gripper"])
        action = np.asarray(rows["action"][mine])
        assert np.array_equal(action[:-1], state[1:])  # what was commanded next is where the tool went next
        t = np.asarray(record["samples"]["t"])
        assert np.allclose(rows["timestamp"][mine], t - t[0], atol=1e-4)
        said = [(i, ev["content"]) for i, evs in enumerate(rows["language_events"][mine]) for ev in evs]
        expected = [(int(np.argmin(np.abs(t - ev["t"]))), ev["text"]) for ev in record["events"]]
        assert sorted(said) == sorted(expected) and (expected or e == 0)  # the whole one has cues
        assert all(ev["style"] == "interjection" and ev["role"] == "user"
                   for evs in rows["language_events"][mine] for ev in evs)
        subtasks = rows["language_persistent"][start]
        assert all(r == subtasks for r in rows["language_persistent"][mine])  # broadcast over the episode
        names = [s["content"] for s in subtasks]
        if e == 0:
            assert names == [first]  # the step-by-step demonstration of one subtask
        else:
            assert names == [a["primitive"] for a in assignment]
            assert np.allclose([s["timestamp"] for s in subtasks], [a["start"] - t[0] for a in assignment], atol=1e-4)
        start += n


def test_tasks_and_episodes_metadata(exported):
    out, records, _, _ = exported
    tasks = pq.read_table(out / "meta" / "tasks.parquet")
    assert tasks.to_pydict() == {"task_index": [0], "task": ["lay out table"]}
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]  # LeRobot indexes by task
    episodes = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert EPISODE_COLUMNS <= set(episodes[0])
    lengths = [len(r["samples"]["t"]) for r in records]
    assert [e["length"] for e in episodes] == lengths
    assert [(e["dataset_from_index"], e["dataset_to_index"]) for e in episodes] == [(0, lengths[0]),
                                                                                      (lengths[0], sum(lengths))]
    assert all(e["tasks"] == ["lay out table"] for e in episodes)


def test_a_task_without_demonstrations_is_a_clear_error(tmp_path, capsys):
    db = tmp_path / "kb.sqlite"
    assert main(["knowledge", "export-dataset", "pour juice", "-o", str(tmp_path / "ds"), "--db", str(db)]) == 2
    assert "no kept demonstrations" in capsys.readouterr().err
    assert not (tmp_path / "ds" / "meta").exists()
