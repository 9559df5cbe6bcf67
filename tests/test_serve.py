"""The planning service (`safemotion serve`, issue 29): JSON-RPC 2.0 over ZeroMQ. Every method against the
library call it wraps; every bad request answered with an error naming what was wrong, the next one
served; several clients at once; SIGTERM ends it cleanly."""

import json
import math
import os
import signal
import subprocess
import sys
import threading

import pytest

from safemotion.robot.registry import bundled
from safemotion.serve import protocol as P
from safemotion.serve.client import Client, RemoteError

SWING = bundled("hoap3").step_library / "motions" / "swing_L1-R1.json"


@pytest.fixture(scope="module")
def server():
    from safemotion.serve.server import Server
    from safemotion.serve.service import Service

    lines = []
    srv = Server(Service("hoap3"), "tcp://127.0.0.1:0", log=lines.append)
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    yield srv, lines
    srv.stop()
    thread.join(10)


@pytest.fixture
def client(server):
    with Client(server[0].endpoint, timeout_s=120) as c:
        yield c


def test_every_method_answers_as_the_library_does(client, server):
    import safemotion as sm
    from safemotion.library.store import Library

    assert client.call("ping")["robot"] == "hoap3"
    doc = json.loads(SWING.read_text())
    verdict = client.call("verify", motion=doc)
    assert verdict["certified"] and verdict["status"] == "certified" and verdict["worst"]
    own = sm.certify(
        sm.load_robot("hoap3"), Library.load(bundled("hoap3").step_library).motion("L1-R1", "swing")
    )
    assert verdict["status"] == own.status
    shrunk = client.call("verify", motion=doc, safety="tau=60%")  # limits at 40 %: proven over
    assert shrunk["status"] == "violated" and min(r["margin_pct"] for r in shrunk["worst"]) < 0
    kick = client.call("kick.replan", x_cm=1.0, h_cm=3.0)
    assert kick["certified"] and kick["impact_error_mm"] < 0.1 and kick["solve_s"] < 1.0
    assert client.call("verify", motion=kick["motion"])["status"] == "certified"  # proven again, here
    scene = json.loads(open("examples/scene_obstacles.json").read())
    footsteps = client.call("walk.plan", scene=scene)
    assert footsteps["format"] == "safemotion.footsteps/1" and len(footsteps["steps"]) >= 10
    start = footsteps["steps"][0]
    step = client.call(
        "follow.step",
        scene=scene,
        pose=start["support_pose"],
        posture="L4",
        target=list(scene["goal"].values())[:2],
    )
    assert step["step"] and len(step["landing_pose"]) == 3 and not step["reached"]
    assert any(line.startswith("walk.plan ") and line.endswith(" ok") for line in server[1])


def test_plan_step_returns_a_certified_step(client):
    planned = client.call("plan.step", length_m=0.03)
    assert planned["certified"] and planned["motion"]["format"] == "safemotion.motion/1"
    assert client.call("verify", motion=planned["motion"])["certified"]


HEAD = b'{"jsonrpc": "2.0", "id": 1, '


def rq(method: str, params: str) -> bytes:
    return HEAD + f'"method": "{method}", "params": {params}}}'.encode()


BAD = {
    b"{not json": P.PARSE_ERROR,
    rq("kick.replan", '{"x_cm": NaN, "h_cm": 3}'): P.PARSE_ERROR,
    b"[1, 2]": P.INVALID_REQUEST,
    b'{"id": 1, "method": "ping"}': P.INVALID_REQUEST,
    b'{"jsonrpc": "2.0", "id": [1], "method": "ping"}': P.INVALID_REQUEST,
    HEAD + b'"method": "fly"}': P.METHOD_NOT_FOUND,
    rq("ping", "[1]"): P.INVALID_PARAMS,
    rq("ping", '{"verbose": true}'): P.INVALID_PARAMS,
    rq("kick.replan", '{"x_cm": 1}'): P.INVALID_PARAMS,
    rq("kick.replan", '{"x_cm": "1", "h_cm": 3}'): P.INVALID_PARAMS,
    rq("kick.replan", '{"x_cm": 900, "h_cm": 3}'): P.INVALID_PARAMS,
    rq("verify", '{"motion": {"robot": "hoap3"}}'): P.INVALID_PARAMS,
    rq("verify", '{"motion": {"robot": "g1"}}'): P.INVALID_PARAMS,
    rq("walk.plan", '{"scene": {"robot": "g1"}}'): P.INVALID_PARAMS,
    rq("follow.step", '{"pose": [0, 0]}'): P.INVALID_PARAMS,
}


def test_bad_requests_get_error_replies_and_the_next_one_is_served(client, server, monkeypatch):
    for raw, code in BAD.items():
        answer = client.send(raw)
        assert answer["error"]["code"] == code, (raw, answer)
        assert answer["error"]["message"]
        assert client.call("ping")["robot"] == "hoap3"  # still serving
    huge = (
        b'{"jsonrpc": "2.0", "id": 1, "method": "ping", "params": {"x": "'
        + b"x" * P.MAX_REQUEST_BYTES
        + b'"}}'
    )
    assert client.send(huge)["error"]["code"] == P.TOO_LARGE
    service = server[0].service
    monkeypatch.setitem(service.methods, "ping", lambda params: 1 / 0)  # a failure deep inside
    answer = client.send(b'{"jsonrpc": "2.0", "id": 7, "method": "ping"}')
    assert answer["id"] == 7 and answer["error"]["code"] == P.INTERNAL_ERROR
    assert "ZeroDivisionError" in answer["error"]["message"]
    monkeypatch.undo()
    with pytest.raises(RemoteError, match="unknown method"):
        client.call("fly")
    assert client.call("ping")["robot"] == "hoap3"


def test_several_clients_at_once(server):
    errors, results = [], []

    def work(k):
        try:
            with Client(server[0].endpoint, timeout_s=120) as c:
                for i in range(20):
                    if i % 2:
                        results.append(c.call("kick.replan", x_cm=1.0, h_cm=3.0)["certified"])
                    else:
                        results.append(c.call("ping")["robot"] == "hoap3")
        except Exception as exc:  # noqa: BLE001 — reported below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(300)
    assert not errors and len(results) == 80 and all(results)


def test_the_command_serves_until_sigterm_and_exits_cleanly(tmp_path):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ)
    proc = subprocess.Popen(
        [sys.executable, "-m", "safemotion", "serve", "--bind", address],
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert "serving hoap3 on" in proc.stderr.readline()
        with Client(address, timeout_s=120) as c:
            assert c.call("ping")["robot"] == "hoap3"
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(60) == 0
        rest = proc.stderr.read()
        assert "ping" in rest and "stopped after 1 requests" in rest
    finally:
        if proc.poll() is None:
            proc.kill()


def test_replies_carry_no_nan():
    body = json.loads(P.reply(3, {"a": math.nan, "b": [math.inf, 1.0]}))
    assert body == {"jsonrpc": "2.0", "id": 3, "result": {"a": None, "b": [None, 1.0]}}
