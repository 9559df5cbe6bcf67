"""`safemotion serve`: the planning service on a ZeroMQ ROUTER socket, JSON-RPC 2.0 (`serve.protocol`).

One request is served at a time, in arrival order, from any number of clients (a ROUTER queues each
client's requests; the robot's compiled functions are not shared between threads). A request that fails —
bad JSON, unknown method, bad params, too large, or a failure deep inside — gets an error reply naming what
was wrong, and the next request is served. SIGTERM or SIGINT: the request in flight is finished and
replied to, then the socket closes. One log line per request: method, milliseconds, outcome."""

from __future__ import annotations

import signal
import sys
import time
from typing import Callable

import zmq

from safemotion.serve.protocol import METHOD_NOT_FOUND, RpcError, error_of, parse_request, reply
from safemotion.serve.service import Service

DEFAULT_BIND = "tcp://127.0.0.1:5555"
POLL_MS = 100  # how often a waiting server looks at the stop flag


def handle(service: Service, raw: bytes) -> tuple[bytes, str, str]:
    """(reply bytes, method name, outcome) for one request: never raises."""
    rid, method = None, "?"
    try:
        request = parse_request(raw)
        rid, method = request.id, request.method
        if method not in service.methods:
            raise RpcError(METHOD_NOT_FOUND, f"unknown method {method!r}; known: {sorted(service.methods)}")
        return reply(rid, service.call(method, request.params)), method, "ok"
    except Exception as exc:  # every failure becomes an error reply, and the service goes on
        error = error_of(exc)
        rid = error.data.pop("id", rid) if rid is None else rid
        return reply(rid, error=error), method, f"error {error.code}: {error.message[:120]}"


class Server:
    """`service` answering on `bind` until `stop()` (or SIGTERM/SIGINT when `run(signals=True)`)."""

    def __init__(self, service: Service, bind: str = DEFAULT_BIND, log: Callable[[str], None] | None = None):
        self.service, self.stopping = service, False
        self.log = log or (lambda line: print(line, file=sys.stderr, flush=True))
        self.context = zmq.Context()
        self.socket = self.context.socket(zmq.ROUTER)
        self.socket.setsockopt(zmq.LINGER, 1000)
        self.socket.setsockopt(zmq.MAXMSGSIZE, -1)  # sizes are checked by the protocol, with a reply
        self.endpoint = self._bind(bind)
        self.served = 0

    def _bind(self, bind: str) -> str:
        try:
            self.socket.bind(bind)
        except zmq.ZMQError as exc:
            self.close()
            from safemotion.errors import InvalidInput

            raise InvalidInput(f"cannot bind {bind!r}: {exc}") from None
        return self.socket.getsockopt_string(zmq.LAST_ENDPOINT)

    def stop(self, *_) -> None:
        self.stopping = True

    def run(self, signals: bool = False) -> int:
        """Serve until stopped; returns the number of requests served."""
        if signals:
            signal.signal(signal.SIGTERM, self.stop)
            signal.signal(signal.SIGINT, self.stop)
        self.log(f"serving {self.service.robot.name} on {self.endpoint}")
        try:
            while not self.stopping:
                if not self.socket.poll(POLL_MS):
                    continue
                frames = self.socket.recv_multipart()
                start = time.perf_counter()
                envelope, raw = frames[:-1], frames[-1]
                out, method, outcome = handle(self.service, raw)
                self.socket.send_multipart([*envelope, out])
                self.served += 1
                self.log(f"{method} {(time.perf_counter() - start) * 1000:.2f} ms {outcome}")
        finally:
            self.close()
        self.log(f"stopped after {self.served} requests")
        return self.served

    def close(self) -> None:
        self.socket.close()
        self.context.term()
