"""`formation-cli serve`: the live server, end to end over loopback.

A Python client speaks the server's Foxglove WebSocket protocol (`foxglove.websocket.v1`):
it subscribes and receives scene updates, publishes `geometry_msgs/Twist` JSON and sees the
leader move, and cannot stop the server with garbage. The bundled page loads, and a headless
Chromium screenshot of it shows the robots. A bounded load test (20 viewers, 10 s) reports
the step rate and the message lag, asserting only that the server stays up and every viewer
is served.

Needs `pip install websockets` (and `jsonschema`, already a test tool); the screenshot needs
Debian's `chromium` package (`apt-get install -y chromium`) and is skipped without it.
"""

from __future__ import annotations

import base64
import json
import math
import os
import random
import shutil
import signal
import socket
import struct
import subprocess
import threading
import time
import urllib.error
import urllib.request
import zlib
from collections.abc import Iterator
from pathlib import Path

import pytest

from conftest import TEST08

ws_client = pytest.importorskip("websockets.sync.client")
ws_exceptions = pytest.importorskip("websockets.exceptions")

SUBPROTOCOL = "foxglove.websocket.v1"
TOPICS = {"/world", "/leader/path", "/robots", "/links", "/sonar", "/tf", "/metrics", "/leader", "/server"}
# The figure palette (crates/formation-core/src/render/palette.rs: LEADER, FOLLOWER), which the
# recording's /robots messages give the page.
LEADER_RGB, FOLLOWER_RGB = (213, 94, 0), (0, 158, 115)
HUD_WIDTH = 290  # px, the page's side panel (web/index.html)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """A running `formation-cli serve` on free loopback ports; stderr goes to a file."""

    def __init__(self, cli: Path, tmp: Path, *extra: str) -> None:
        self.port, self.http_port = free_port(), free_port()
        self.stderr_path = tmp / f"serve-{self.port}.stderr"
        self.stdout_path = tmp / f"serve-{self.port}.stdout"
        args = [str(cli), "serve", str(TEST08), "--port", str(self.port), "--http-port", str(self.http_port), *extra]
        with self.stderr_path.open("wb") as err, self.stdout_path.open("wb") as out:
            self.proc = subprocess.Popen(args, stdout=out, stderr=err, stdin=subprocess.DEVNULL)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, f"serve exited {self.proc.returncode}: {self.stderr()}"
            try:
                with socket.create_connection(("127.0.0.1", self.http_port), timeout=0.5):
                    with socket.create_connection(("127.0.0.1", self.port), timeout=0.5):
                        return
            except OSError:
                time.sleep(0.05)
        self.stop()
        raise AssertionError("serve did not start listening within 60 s")

    def stderr(self) -> str:
        return self.stderr_path.read_text(errors="replace")

    def stdout(self) -> str:
        return self.stdout_path.read_text(errors="replace")

    def url(self, path: str = "/") -> str:
        return f"http://127.0.0.1:{self.http_port}{path}"

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> int:
        """Ctrl-C, then the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode


@pytest.fixture
def server(cli: Path, tmp_path: Path) -> Iterator[Server]:
    s = Server(cli, tmp_path)
    yield s
    code = s.stop()
    assert code == 130, f"exit {code}; stderr:\n{s.stderr()}"


class Fox:
    """A minimal Foxglove WebSocket client (what the Foxglove app does, in a few lines)."""

    def __init__(self, port: int, subprotocol: str = SUBPROTOCOL) -> None:
        # Entered by hand: the connection outlives this call (websockets >= 17.1 warns otherwise).
        self.ws = ws_client.connect(
            f"ws://127.0.0.1:{port}", subprotocols=[subprotocol], max_size=None, max_queue=None, open_timeout=10
        ).__enter__()
        self.info = json.loads(self.ws.recv(timeout=10))
        advertise = json.loads(self.ws.recv(timeout=10))
        assert self.info["op"] == "serverInfo" and advertise["op"] == "advertise"
        self.channels = {c["topic"]: c for c in advertise["channels"]}
        self.topic_of_sub: dict[int, str] = {}
        self.statuses: list[dict] = []
        self.next_sub = 100

    def close(self) -> None:
        self.ws.close()

    def subscribe(self, *topics: str) -> None:
        subs = []
        for t in topics:
            self.next_sub += 1
            self.topic_of_sub[self.next_sub] = t
            subs.append({"id": self.next_sub, "channelId": self.channels[t]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def recv(self, timeout: float = 10.0) -> tuple[str, int, object] | None:
        """The next frame: ("status", 0, msg), (topic, log_time, msg) or ("time", t, None)."""
        frame = self.ws.recv(timeout=timeout)
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg.get("op") == "status":
                self.statuses.append(msg)
            return ("status", 0, msg)
        if frame[0] == 0x02:
            return ("time", struct.unpack_from("<Q", frame, 1)[0], None)
        assert frame[0] == 0x01, frame[:1]
        sub, log_time = struct.unpack_from("<IQ", frame, 1)
        return (self.topic_of_sub[sub], log_time, json.loads(frame[13:]))

    def next_on(self, topic: str, timeout: float = 10.0) -> tuple[int, dict]:
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            assert left > 0, f"nothing on {topic} within {timeout} s"
            kind, t, msg = self.recv(timeout=left)
            if kind == topic:
                return t, msg

    def next_status(self, timeout: float = 10.0) -> dict:
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            assert left > 0, f"no status within {timeout} s"
            kind, _, msg = self.recv(timeout=left)
            if kind == "status":
                return msg

    def advertise_cmd_vel(self, channel: int = 7) -> int:
        self.ws.send(
            json.dumps(
                {
                    "op": "advertise",
                    "channels": [
                        {"id": channel, "topic": "/cmd_vel", "encoding": "json", "schemaName": "geometry_msgs/Twist"}
                    ],
                }
            )
        )
        return channel

    def publish(self, channel: int, payload: bytes) -> None:
        self.ws.send(b"\x01" + struct.pack("<I", channel) + payload)

    def twist(self, channel: int, x: float, y: float) -> None:
        twist = {"linear": {"x": x, "y": y, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}
        self.publish(channel, json.dumps(twist).encode())


def test_handshake_server_info_and_channels(server: Server) -> None:
    fox = Fox(server.port)
    assert "clientPublish" in fox.info["capabilities"] and fox.info["supportedEncodings"] == ["json"]
    assert set(fox.channels) == TOPICS
    for c in fox.channels.values():
        assert c["encoding"] == "json" and c["schemaEncoding"] == "jsonschema"
        assert json.loads(c["schema"])["title"] == c["schemaName"]
    assert fox.channels["/robots"]["schemaName"] == "foxglove.SceneUpdate"
    assert fox.channels["/world"]["schemaName"] == "foxglove.Grid"
    fox.close()
    # The Foxglove SDK's name for the same protocol is accepted too; a foreign one is not.
    sdk = Fox(server.port, subprotocol="foxglove.sdk.v1")
    assert sdk.ws.subprotocol == "foxglove.sdk.v1"
    sdk.close()
    with pytest.raises(ws_exceptions.InvalidStatus):
        ws_client.connect(f"ws://127.0.0.1:{server.port}", subprotocols=["mqtt"], open_timeout=10)


def test_streams_the_world_and_the_robots_live(server: Server) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    fox = Fox(server.port)
    fox.subscribe("/world", "/robots", "/links", "/tf", "/metrics")
    _, grid = fox.next_on("/world")
    jsonschema.validate(grid, json.loads(fox.channels["/world"]["schema"]))
    assert grid["column_count"] == 400 and grid["cell_size"]["x"] == pytest.approx(0.1)
    times = []
    for k in range(8):
        t, robots = fox.next_on("/robots")
        times.append(t)
        if k == 0:  # jsonschema is slow on SceneUpdate's deep schema: once is enough
            jsonschema.validate(robots, json.loads(fox.channels["/robots"]["schema"]))
        ids = [e["id"] for e in robots["entities"]]
        assert ids == ["leader", "follower/1", "follower/2", "follower/3", "follower/4"]
    assert times == sorted(times) and times[-1] > times[0], "sim time advances between scene updates"
    _, metrics = fox.next_on("/metrics")
    assert metrics["n_robots"] == 5
    fox.close()
    assert server.alive()


def leader(fox: Fox) -> dict:
    return fox.next_on("/leader")[1]


def test_a_twist_drives_the_leader_and_silence_stops_it(server: Server) -> None:
    fox = Fox(server.port)
    fox.subscribe("/leader")
    first = leader(fox)
    assert first["driver"] == "path" and not first["operator_connected"]
    ch = fox.advertise_cmd_vel()
    # South at 2 m/s, every 0.1 s (the path alone would keep y = 10), until the leader has
    # moved a metre south.
    deadline, next_send, moved = time.monotonic() + 20, 0.0, first
    while moved["driver"] != "operator" or moved["position"]["y"] > first["position"]["y"] - 1.0:
        assert time.monotonic() < deadline, f"the leader did not follow the command: {first} -> {moved}"
        if time.monotonic() >= next_send:
            fox.twist(ch, 0.0, -2.0)
            next_send = time.monotonic() + 0.1
        try:
            kind, _, msg = fox.recv(timeout=0.05)
        except TimeoutError:
            continue
        if kind == "/leader":
            moved = msg
    assert moved["operator_connected"] and moved["command"] == {"x": 0.0, "y": -2.0}
    assert any(st["level"] == 0 and "you hold control" in st["message"] for st in fox.statuses), fox.statuses
    # No command for 0.5 s: the leader is stopped (and stays under operator control).
    deadline = time.monotonic() + 10
    while (msg := leader(fox))["driver"] != "stopped":
        assert time.monotonic() < deadline, "the leader was not stopped after the operator went quiet"
    assert msg["command"] == {"x": 0.0, "y": 0.0}
    deadline = time.monotonic() + 10
    while math.hypot(msg["velocity"]["x"], msg["velocity"]["y"]) > 0.05:
        assert time.monotonic() < deadline, f"the leader keeps moving: {msg}"
        msg = leader(fox)
    fox.close()
    assert server.alive()
    time.sleep(0.3)
    assert "no command for 0.5 s: leader stopped" in server.stderr()


def test_unsafe_commands_are_refused_and_logged(server: Server) -> None:
    fox = Fox(server.port)
    fox.subscribe("/leader")
    ch = fox.advertise_cmd_vel()
    bad = [
        b'{"linear":{"x":NaN,"y":0,"z":0}}',  # Python's json.dumps(float("nan"))
        b'{"linear":{"x":Infinity,"y":0,"z":0}}',
        b'{"linear":{"x":null,"y":0,"z":0}}',  # JavaScript's JSON.stringify(NaN)
        b'{"linear":{"x":1e999,"y":0,"z":0}}',
        json.dumps({"linear": {"x": 5.0, "y": 5.0, "z": 0.0}}).encode(),  # 7.07 m/s > sim.v_max = 6
        b'{"angular":{"z":1}}',
    ]
    for payload in bad:
        fox.publish(ch, payload)
        status = fox.next_status()
        assert status["level"] == 2 and "refused" in status["message"], status
    assert "v_max" in fox.statuses[4]["message"]
    msg = leader(fox)
    assert msg["driver"] == "path" and not msg["operator_connected"], "a refused command took control"
    fox.close()
    time.sleep(0.3)
    err = server.stderr()
    assert "command refused" in err and "v_max" in err or "held back" in err, err


def test_one_operator_at_a_time(server: Server) -> None:
    a, b = Fox(server.port), Fox(server.port)
    cha, chb = a.advertise_cmd_vel(), b.advertise_cmd_vel()
    a.twist(cha, 0.5, 0.0)
    assert "you hold control" in a.next_status()["message"]
    b.twist(chb, -0.5, 0.0)
    status = b.next_status()
    assert status["level"] == 1 and "another operator" in status["message"], status
    a.close()  # control is free once its holder disconnects
    deadline = time.monotonic() + 10
    while True:
        b.twist(chb, -0.5, 0.0)
        status = b.next_status()
        if "you hold control" in status["message"]:
            break
        assert time.monotonic() < deadline, status
        time.sleep(0.05)
    b.close()


def test_garbage_never_stops_the_server(server: Server) -> None:
    rng = random.Random(10)
    fox = Fox(server.port)
    fox.subscribe("/robots")
    ch = fox.advertise_cmd_vel()
    texts = [
        "",
        "{",
        "[]",
        "null",
        '{"op": 3}',
        '{"op": "getParameters", "parameterNames": []}',
        '{"op": "subscribe"}',
        '{"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 999}]}',
        '{"op": "subscribe", "subscriptions": "all"}',
        '{"op": "unsubscribe", "subscriptionIds": [424242]}',
        '{"op": "advertise", "channels": [{"id": 9, "topic": "/x", "encoding": "protobuf", "schemaName": "X"}]}',
        json.dumps({"op": "x" * 10_000}),
    ]
    binaries = [b"", b"\x01", b"\x01\x02\x03", b"\x02" + bytes(12), b"\xff" * 64]
    binaries += [b"\x01" + struct.pack("<I", 12345) + b"{}"]  # a channel never advertised
    binaries += [b"\x01" + struct.pack("<I", ch) + bytes(rng.randrange(256) for _ in range(200))]
    binaries += [bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300))) for _ in range(30)]
    for t in texts:
        fox.ws.send(t)
    for b in binaries:
        fox.ws.send(b)
    # Every malformed frame is answered, and the same connection keeps streaming.
    fox.next_on("/robots")
    assert len(fox.statuses) >= len(texts) - 1
    fox.close()
    # Raw TCP garbage on both ports, a frame over the 1 MiB limit, and an abrupt hang-up.
    for port in (server.port, server.http_port):
        with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
            s.sendall(bytes(rng.randrange(256) for _ in range(4096)))
            s.settimeout(5)
            try:
                s.recv(1024)
            except OSError:
                pass
    big = Fox(server.port)
    try:
        big.ws.send("x" * (2 << 20))
        big.recv(timeout=5)
    except (ws_exceptions.ConnectionClosed, TimeoutError):
        pass
    rude = socket.create_connection(("127.0.0.1", server.port), timeout=5)
    rude.sendall(b"GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n")
    rude.close()
    assert server.alive()
    again = Fox(server.port)
    again.subscribe("/robots")
    _, robots = again.next_on("/robots")
    assert len(robots["entities"]) == 5
    again.close()
    assert "malformed frame ignored" in server.stderr()


def get(url: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            return r.status, r.headers.get("Content-Type", ""), r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers.get("Content-Type", ""), e.read()


def test_the_page_loads(server: Server) -> None:
    status, kind, body = get(server.url("/"))
    assert status == 200 and kind.startswith("text/html")
    html = body.decode()
    assert "<canvas" in html and "/app.js" in html
    status, kind, body = get(server.url("/app.js"))
    assert status == 200 and "javascript" in kind and b"foxglove.websocket.v1" in body
    status, _, body = get(server.url("/config.json"))
    assert status == 200 and json.loads(body) == {"ws_port": server.port, "v_max": 6.0}
    status, _, body = get(server.url("/world.json"))
    assert status == 200 and json.loads(body)["column_count"] == 400
    assert get(server.url("/nothing"))[0] == 404


def read_png(data: bytes) -> tuple[int, int, list[bytes]]:
    """Decodes an 8-bit RGB or RGBA, non-interlaced PNG (what Chromium writes) to RGB rows."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, ihdr = 8, b"", None
    while pos < len(data):
        (n,) = struct.unpack_from(">I", data, pos)
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    assert ihdr is not None
    w, h, depth, colour, _, _, interlace = ihdr
    assert depth == 8 and colour in (2, 6) and interlace == 0, ihdr
    bpp = 3 if colour == 2 else 4
    raw, stride, rows, prev = zlib.decompress(idat), w * bpp, [], bytearray(w * bpp)
    for y in range(h):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 0xFF
            elif f == 2:
                line[i] = (line[i] + b) & 0xFF
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 0xFF
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 0xFF
        rows.append(bytes(line) if bpp == 3 else bytes(v for k, v in enumerate(line) if k % 4 != 3))
        prev = line
    return w, h, rows


def count_colour(rows: list[bytes], rgb: tuple[int, int, int], width: int, tol: int = 12) -> int:
    """Pixels within `tol` of `rgb` in the leftmost `width` columns."""
    n = 0
    for row in rows:
        for i in range(0, min(len(row), 3 * width), 3):
            if all(abs(row[i + k] - rgb[k]) <= tol for k in range(3)):
                n += 1
    return n


def chromium() -> str | None:
    return next((p for p in (shutil.which("chromium"), shutil.which("chromium-browser")) if p), None)


def screenshot(server: Server, out: Path, width: int = 1000, height: int = 560) -> Path:
    """Opens the page in headless Chromium, waits (in real time) until it has drawn the
    robots, and saves a screenshot, through the DevTools protocol (the same `websockets`
    client). `--screenshot` alone would shoot before the WebSocket delivers anything."""
    exe = chromium()
    if exe is None:
        pytest.skip("no headless Chromium here (Debian: apt-get install -y chromium)")
    port = free_port()
    args = [
        exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--hide-scrollbars",
        "--no-first-run", "--mute-audio", f"--user-data-dir={out.parent / 'chromium-profile'}",
        f"--window-size={width},{height}", f"--remote-debugging-port={port}", server.url("/"),
    ]  # fmt: skip
    browser = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        page = None
        while page is None:
            assert browser.poll() is None, f"chromium exited {browser.returncode}"
            assert time.monotonic() < deadline, "chromium's DevTools did not come up"
            try:
                targets = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=2).read())
                page = next((t for t in targets if t.get("type") == "page" and "webSocketDebuggerUrl" in t), None)
            except OSError:
                pass
            if page is None:
                time.sleep(0.2)
        with ws_client.connect(page["webSocketDebuggerUrl"], max_size=None, open_timeout=10) as cdp:
            calls = iter(range(1, 1_000_000))

            def call(method: str, **params: object) -> dict:
                k = next(calls)
                cdp.send(json.dumps({"id": k, "method": method, "params": params}))
                while True:
                    reply = json.loads(cdp.recv(timeout=30))
                    if reply.get("id") == k:
                        assert "error" not in reply, reply
                        return reply["result"]

            # The window's viewport is smaller than --window-size in the new headless mode.
            call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1, mobile=False)
            drawn = "0"
            while drawn in ("0", "", None):
                assert time.monotonic() < deadline, "the page drew no robots within 60 s"
                time.sleep(0.2)
                js = "document.body.dataset.drawn || ''"
                drawn = call("Runtime.evaluate", expression=js, returnByValue=True)["result"].get("value")
            time.sleep(0.3)  # a few more frames
            shot = call("Page.captureScreenshot", format="png")
        out.write_bytes(base64.b64decode(shot["data"]))
    finally:
        browser.terminate()
        try:
            browser.wait(timeout=20)
        except subprocess.TimeoutExpired:
            browser.kill()
            browser.wait()
    return out


def test_a_headless_browser_sees_the_robots(server: Server, tmp_path: Path) -> None:
    png = screenshot(server, tmp_path / "page.png")
    w, h, rows = read_png(png.read_bytes())
    assert (w, h) == (1000, 560)
    # The canvas only: the side panel (290 px) has a legend in the same colours.
    canvas = w - HUD_WIDTH
    followers, leaders = count_colour(rows, FOLLOWER_RGB, canvas), count_colour(rows, LEADER_RGB, canvas)
    assert followers > 50, f"no follower discs drawn ({followers} px)"
    assert leaders > 10, f"no leader disc drawn ({leaders} px)"
    if os.environ.get("FORMATION_SCREENSHOT"):
        shutil.copy(png, os.environ["FORMATION_SCREENSHOT"])
    assert server.alive()


def test_load_20_viewers_for_10_s(server: Server) -> None:
    n_clients, seconds = 20, 10.0
    results: list[dict] = [{} for _ in range(n_clients)]
    start = threading.Barrier(n_clients)

    def viewer(k: int) -> None:
        r = results[k]
        r.update(messages=0, robots=0, lags=[], error=None)
        try:
            fox = Fox(server.port)
            fox.subscribe("/robots", "/links", "/server")
            start.wait(timeout=30)
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                try:
                    kind, _, msg = fox.recv(timeout=max(0.01, end - time.monotonic()))
                except TimeoutError:
                    break
                if kind in ("time", "status"):
                    continue
                r["messages"] += 1
                if kind == "/robots":
                    r["robots"] += 1
                elif kind == "/server":
                    r["lags"].append((time.time_ns() - msg["wall_time_unix_ns"]) / 1e6)
                    r["last_server"] = msg
            fox.close()
        except Exception as e:  # noqa: BLE001 - reported below
            r["error"] = repr(e)

    threads = [threading.Thread(target=viewer, args=(k,)) for k in range(n_clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=seconds + 60)
    assert server.alive(), server.stderr()
    errors = [r["error"] for r in results if r.get("error")]
    assert not errors, errors
    assert all(r["robots"] > 0 for r in results), [r["robots"] for r in results]
    lags = sorted(lag for r in results for lag in r["lags"])
    last = max((r["last_server"] for r in results if "last_server" in r), key=lambda m: m["steps"])
    report = {
        "clients": n_clients,
        "seconds": seconds,
        "robots_msgs_per_client_min": min(r["robots"] for r in results),
        "robots_msgs_per_client_max": max(r["robots"] for r in results),
        "msgs_total": sum(r["messages"] for r in results),
        "lag_ms_median": lags[len(lags) // 2] if lags else None,
        "lag_ms_p95": lags[int(len(lags) * 0.95)] if lags else None,
        "lag_ms_max": lags[-1] if lags else None,
        "step_rate_hz": last["step_rate_hz"],
        "realtime_factor": last["realtime_factor"],
        "dropped_frames": last["dropped_frames"],
    }
    print("\nserve load test:", json.dumps(report))
    if os.environ.get("FORMATION_LOAD_REPORT"):
        Path(os.environ["FORMATION_LOAD_REPORT"]).write_text(json.dumps(report, indent=2))


def test_ctrl_c_exits_130_with_a_summary(cli: Path, tmp_path: Path) -> None:
    s = Server(cli, tmp_path)
    fox = Fox(s.port)
    fox.subscribe("/robots")
    fox.next_on("/robots")
    assert s.stop() == 130
    out = s.stdout()
    assert f"ws://127.0.0.1:{s.port}" in out and f"http://127.0.0.1:{s.http_port}/" in out
    assert "5 robots (4 followers)" in out and "min_pair_distance_m" in out
    assert "interrupted" in s.stderr()


def test_bad_arguments_are_input_errors(cli: Path) -> None:
    for extra in (["--speed", "0"], ["--speed", "nan"], ["--rate", "0"]):
        r = subprocess.run([str(cli), "serve", str(TEST08), *extra], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, (extra, r.returncode, r.stderr)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        taken = s.getsockname()[1]
        r = subprocess.run(
            [str(cli), "serve", str(TEST08), "--port", str(taken), "--http-port", str(free_port())],
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert r.returncode == 1 and "cannot listen" in r.stderr, r.stderr
