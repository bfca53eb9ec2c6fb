"""Reads a sinkbench dataset with pyarrow, as LeRobot and other Python loaders would, and
checks its layout: meta files, the parquet schema, frame counts, indices and a few values.
Usage: python3 check_dataset.py DATASET robot|hand. Prints "ok" and exits 0, or fails."""

import json
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

root, kind = Path(sys.argv[1]), sys.argv[2]
info = json.loads((root / "meta/info.json").read_text())
assert info["codebase_version"] == "v2.1", info["codebase_version"]
assert info["fps"] == 5
assert info["robot_type"] == {"robot": "widowx_250s", "hand": "human_hand"}[kind]
episodes = [json.loads(l) for l in (root / "meta/episodes.jsonl").read_text().splitlines()]
tasks = [json.loads(l) for l in (root / "meta/tasks.jsonl").read_text().splitlines()]
stats = [json.loads(l) for l in (root / "meta/episodes_stats.jsonl").read_text().splitlines()]
assert len(episodes) == info["total_episodes"] == len(stats) > 0
assert len(tasks) == info["total_tasks"]
assert ("action" in info["features"]) == (kind == "robot")

expected = {
    "observation.images.image_0": pa.struct([("bytes", pa.binary()), ("path", pa.string())]),
    "observation.state": pa.list_(pa.float32(), 7),
    "timestamp": pa.float32(),
    "frame_index": pa.int64(),
    "episode_index": pa.int64(),
    "index": pa.int64(),
    "task_index": pa.int64(),
    "instruction": pa.string(),
    "reasoning": pa.string(),
    "reasoning.gripper_position": pa.list_(pa.int32(), 2),
    "reasoning.bboxes": pa.string(),
    "reasoning.move": pa.string(),
    "reasoning.subtask": pa.string(),
}
if kind == "robot":
    expected["action"] = pa.list_(pa.float32(), 7)

index = 0
for ep in episodes:
    e = ep["episode_index"]
    assert ep["axis"] in ("compositional", "new_object", "new_scene"), ep
    path = root / info["data_path"].format(episode_chunk=e // info["chunks_size"], episode_index=e)
    t = pq.read_table(path)
    names = set(t.schema.names)
    assert names == set(expected), f"{path}: columns {sorted(names ^ set(expected))} differ"
    for name, typ in expected.items():
        assert t.schema.field(name).type == typ, f"{name}: {t.schema.field(name).type} != {typ}"
    assert t.num_rows == ep["length"] > 0
    rows = t.to_pylist()
    for k, r in enumerate(rows):
        assert r["frame_index"] == k and r["episode_index"] == e and r["index"] == index + k
        assert abs(r["timestamp"] - k / 5) < 1e-6
        assert r["observation.images.image_0"]["bytes"][:8] == b"\x89PNG\r\n\x1a\n"
        assert tasks[r["task_index"]]["task"] == r["instruction"] == ep["tasks"][0]
        u, v = r["reasoning.gripper_position"]
        assert (u, v) == (-1, -1) or (0 <= u < 256 and 0 <= v < 256)
        if (u, v) != (-1, -1):
            assert f"GRIPPER POSITION: [{u}, {v}]" in r["reasoning"], r["reasoning"]
        assert f"MOVE: {r['reasoning.move']}" in r["reasoning"]
        for b in json.loads(r["reasoning.bboxes"]):
            x0, y0, x1, y1 = b["bbox"]
            assert 0 <= x0 <= x1 < 256 and 0 <= y0 <= y1 < 256
        if kind == "robot":
            assert len(r["action"]) == 7 and r["action"][6] in (0.0, 1.0)
    index += len(rows)
    s = stats[e]["stats"]
    assert s["frame_index"]["max"] == [len(rows) - 1]
    assert len(s["observation.images.image_0"]["mean"]) == 3
assert index == info["total_frames"]
print("ok")
