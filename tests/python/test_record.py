"""Recordings (`run --record`) read by the official `mcap` reader: every message decodes and
validates against the JSON Schema stored in the file, counts and log times follow the
recording cadence, the metadata holds the scenario; an interrupted run still leaves a
readable file; `render` redraws figures from a recording.

Needs `pip install mcap jsonschema` (the reader pulls in `zstandard` for the chunks).
"""

from __future__ import annotations

import json
import signal
import struct
import subprocess
import time
import tomllib
from pathlib import Path

import pytest

from conftest import TEST08

mcap_reader = pytest.importorskip("mcap.reader")
jsonschema = pytest.importorskip("jsonschema")

STEPS, EVERY = 300, 10
STATES = STEPS // EVERY + 1  # every 10th step from t = 0, and the last one
PER_STATE = ["/robots", "/links", "/sonar", "/tf", "/metrics"]
TOPICS = {"/world", "/leader/path", *PER_STATE}


def run_cli(cli: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(cli), *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def recording(cli: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("record") / "test08.mcap"
    r = run_cli(cli, "run", str(TEST08), "--steps", str(STEPS), "--record-every", str(EVERY), "--record", str(out))
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.parent.iterdir()) == ["test08.mcap"], "temporary file left behind"
    return out


def read_all(path: Path):
    with path.open("rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        messages = list(reader.iter_messages(log_time_order=False))
    return summary, metadata, messages


def test_every_message_decodes_and_validates_against_its_stored_schema(recording: Path) -> None:
    summary, _, messages = read_all(recording)
    assert summary is not None and summary.statistics is not None
    assert {c.topic for c in summary.channels.values()} == TOPICS
    validators = {}
    for schema, channel, message in messages:
        assert channel.message_encoding == "json"
        assert schema.encoding == "jsonschema"
        if schema.id not in validators:
            doc = json.loads(schema.data)
            assert doc["title"] == schema.name
            jsonschema.Draft202012Validator.check_schema(doc)
            validators[schema.id] = jsonschema.Draft202012Validator(doc)
        payload = json.loads(message.data)
        validators[schema.id].validate(payload)
    names = {summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert names == {"foxglove.Grid", "foxglove.SceneUpdate", "foxglove.FrameTransforms", "formation.Metrics"}


def test_counts_and_log_times_follow_the_cadence(recording: Path) -> None:
    summary, _, messages = read_all(recording)
    by_topic: dict[str, list] = {}
    for _, channel, message in messages:
        by_topic.setdefault(channel.topic, []).append(message)
    for topic in PER_STATE:
        assert len(by_topic[topic]) == STATES, topic
    assert len(by_topic["/world"]) == 1
    assert len(by_topic["/leader/path"]) >= 1
    counts = summary.statistics.channel_message_counts
    assert sum(counts.values()) == len(messages) == summary.statistics.message_count

    # File order is log-time order; log time is simulated time: dt = 0.01 s, every 10 steps.
    times = [m.log_time for _, _, m in messages]
    assert times == sorted(times)
    robots = [m.log_time for m in by_topic["/robots"]]
    for k, t in enumerate(robots):
        assert abs(t - k * EVERY * 10_000_000) <= 1, (k, t)
    # The JSON stamps agree with the log times.
    for m in by_topic["/robots"]:
        stamp = json.loads(m.data)["entities"][0]["timestamp"]
        assert stamp["sec"] * 1_000_000_000 + stamp["nsec"] == m.log_time
    last = json.loads(by_topic["/metrics"][-1].data)
    assert last["steps"] == STEPS
    assert "wall_time_s" not in last
    # Stable entity ids: the leader and its four followers in every state.
    for m in by_topic["/robots"]:
        ids = [e["id"] for e in json.loads(m.data)["entities"]]
        assert ids == ["leader", "follower/1", "follower/2", "follower/3", "follower/4"]


def test_world_grid_matches_the_map(recording: Path, cli: Path) -> None:
    _, _, messages = read_all(recording)
    grid = next(json.loads(m.data) for _, c, m in messages if c.topic == "/world")
    info = json.loads(run_cli(cli, "validate", str(TEST08), "--json").stdout)
    import base64

    data = base64.b64decode(grid["data"])
    assert grid["column_count"] == info["width_cells"]
    assert len(data) == grid["row_stride"] * info["height_cells"]
    occupancy = data[0 :: grid["cell_stride"]]
    assert sum(1 for v in occupancy if v == 100) == info["occupied_cells"]
    assert grid["cell_size"]["x"] == pytest.approx(info["resolution_m"])


def test_metadata_holds_the_scenario(recording: Path, cli: Path) -> None:
    _, metadata, _ = read_all(recording)
    meta = metadata["formation"]
    printed = run_cli(cli, "validate", str(TEST08), "--set", f"sim.steps={STEPS}", "--print").stdout
    assert tomllib.loads(meta["scenario"]) == tomllib.loads(printed)
    assert meta["scenario"].strip() == printed.strip()
    assert tomllib.loads(meta["scenario"])["world"]["map"] == "test08.png"
    assert meta["seed"] == "1"
    assert meta["version"]


def test_the_same_run_records_the_same_bytes(recording: Path, cli: Path, tmp_path: Path) -> None:
    again = tmp_path / "again.mcap"
    r = run_cli(cli, "run", str(TEST08), "--steps", str(STEPS), "--record-every", str(EVERY), "--record", str(again),
                "--threads", "1")
    assert r.returncode == 0, r.stderr
    assert again.read_bytes() == recording.read_bytes()


def test_an_interrupted_run_leaves_a_readable_file(cli: Path, tmp_path: Path) -> None:
    out = tmp_path / "long.mcap"
    proc = subprocess.Popen(
        [str(cli), "run", str(TEST08), "--steps", "100000000", "--record", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Wait until the recording has started (its temporary sibling exists), then a second.
    deadline = time.monotonic() + 60
    while not any(tmp_path.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.mcap"], "temporary file left behind"
    summary, metadata, messages = read_all(out)
    assert summary is not None and summary.chunk_indexes, "no summary or index"
    robots = [m.log_time for _, c, m in messages if c.topic == "/robots"]
    metrics = [m for _, c, m in messages if c.topic == "/metrics"]
    assert len(robots) >= 2 and len(robots) == len(metrics)
    assert robots == sorted(robots)
    assert "scenario" in metadata["formation"]


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_render_redraws_figures_from_a_recording(recording: Path, cli: Path, tmp_path: Path) -> None:
    png, gif = tmp_path / "again.png", tmp_path / "again.gif"
    r = run_cli(cli, "render", str(recording), "--png", str(png), "--gif", str(gif), "--png-width", "400")
    assert r.returncode == 0, r.stderr
    assert png_size(png)[0] == 400
    data = gif.read_bytes()
    assert data[:6] == b"GIF89a"
    assert struct.unpack("<HH", data[6:10]) == png_size(png)
    # The same figure as the run draws itself, at the same size.
    direct = tmp_path / "direct.png"
    r = run_cli(cli, "run", str(TEST08), "--steps", str(STEPS), "--png", str(direct), "--png-width", "400")
    assert r.returncode == 0, r.stderr
    assert png_size(direct) == png_size(png)


def test_render_refuses_bad_input(cli: Path, tmp_path: Path, recording: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file")
    r = run_cli(cli, "render", str(junk), "--png", str(tmp_path / "x.png"))
    assert r.returncode == 2
    assert "junk.mcap" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.png").exists()
    r = run_cli(cli, "render", str(recording))
    assert r.returncode == 2 and "--png" in r.stderr
    r = run_cli(cli, "render", str(recording), "--png", str(tmp_path / "y.png"), "--png-width", "3")
    assert r.returncode == 2 and "--png-width" in r.stderr
