"""A Python client of the planning service (`safemotion serve`): `Client(address).call(method, **params)`
returns the result or raises `RemoteError` with the reply's code, message and data."""

from __future__ import annotations

import itertools
import json

import zmq

from safemotion.errors import SafeMotionError
from safemotion.serve.server import DEFAULT_BIND


class RemoteError(SafeMotionError):
    """An error reply of the service."""

    def __init__(self, code: int, message: str, data: dict | None = None):
        super().__init__(f"{message} (code {code})")
        self.code, self.message, self.data = code, message, data or {}


class Client:
    """A connection to the service at `address`; each call waits at most `timeout_s` for its reply
    (TimeoutError after it, the connection then renewed)."""

    def __init__(self, address: str = DEFAULT_BIND, timeout_s: float = 60.0):
        self.address, self.timeout_ms = address, int(timeout_s * 1000)
        self.context = zmq.Context.instance()
        self.ids = itertools.count(1)
        self._connect()

    def _connect(self) -> None:
        self.socket = self.context.socket(zmq.REQ)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.connect(self.address)

    def send(self, raw: bytes) -> dict:
        """Send `raw` bytes as a request; the reply, parsed (any reply: result or error)."""
        self.socket.send(raw)
        if not self.socket.poll(self.timeout_ms):
            self.socket.close()
            self._connect()
            raise TimeoutError(f"no reply from {self.address} within {self.timeout_ms / 1000:g} s")
        return json.loads(self.socket.recv())

    def call(self, method: str, /, **params):
        """The result of `method` with `params`, or RemoteError."""
        rid = next(self.ids)
        body = {"jsonrpc": "2.0", "id": rid, "method": method, "params": params}
        answer = self.send(json.dumps(body, allow_nan=False).encode())
        if "error" in answer:
            e = answer["error"]
            raise RemoteError(e.get("code"), e.get("message"), e.get("data"))
        if answer.get("id") != rid:
            raise SafeMotionError(f"reply for request {answer.get('id')!r}, expected {rid!r}")
        return answer["result"]

    def close(self) -> None:
        self.socket.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *_) -> None:
        self.close()
