"""JSON-RPC 2.0 as the planning service speaks it: a request is one JSON object
`{"jsonrpc": "2.0", "id": <string, number or null>, "method": <string>, "params": <object>}` (at most
MAX_REQUEST_BYTES; no NaN or Infinity), a reply `{"jsonrpc": "2.0", "id": …, "result": …}` or
`{"jsonrpc": "2.0", "id": …, "error": {"code", "message", "data"}}`. The codes: JSON-RPC's own (-32700 …
-32603) and the service's (-32000 …) below; `data.type` names the error's class."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from safemotion.errors import InfeasibleTask, InvalidInput, SafeMotionError

MAX_REQUEST_BYTES = 8 * 2**20  # a larger request is refused unread (a 30-step walk scene: a few kB)

PARSE_ERROR = -32700  # not JSON (or NaN / Infinity in it)
INVALID_REQUEST = -32600  # JSON, but not a request object
METHOD_NOT_FOUND = -32601
INVALID_PARAMS = -32602  # missing, unexpected or malformed params (InvalidInput)
INTERNAL_ERROR = -32603  # a failure the service did not mean to raise (a bug: reported, the service goes on)
TOO_LARGE = -32001  # the request is over MAX_REQUEST_BYTES
INFEASIBLE = -32002  # the task cannot be satisfied (InfeasibleTask)
REFUSED = -32003  # any other SafeMotionError: what was asked cannot be done as asked


class RpcError(Exception):
    """An error reply: its code, message and data."""

    def __init__(self, code: int, message: str, data: dict | None = None):
        super().__init__(message)
        self.code, self.message, self.data = code, message, data or {}

    def to_dict(self) -> dict:
        return {"code": self.code, "message": self.message, "data": self.data}


@dataclass(frozen=True)
class Request:
    id: Any
    method: str
    params: dict


def _no_constant(name: str):
    raise ValueError(f"{name} is not a number JSON allows")


def parse_request(raw: bytes) -> Request:
    """The request in `raw`, or RpcError (its `data.id` the request's id when it could be read)."""
    if len(raw) > MAX_REQUEST_BYTES:
        raise RpcError(TOO_LARGE, f"request of {len(raw)} bytes; at most {MAX_REQUEST_BYTES}")
    try:
        d = json.loads(raw.decode("utf-8"), parse_constant=_no_constant)
    except (UnicodeDecodeError, ValueError) as exc:
        raise RpcError(PARSE_ERROR, f"not a JSON text: {exc}") from None
    if not isinstance(d, dict):
        raise RpcError(INVALID_REQUEST, f"a request is a JSON object, got {type(d).__name__}")
    rid = d.get("id")
    if d.get("jsonrpc") != "2.0":
        raise RpcError(INVALID_REQUEST, f"'jsonrpc' must be \"2.0\", got {d.get('jsonrpc')!r}", {"id": rid})
    number = isinstance(rid, (int, float)) and not isinstance(rid, bool)
    if not (rid is None or isinstance(rid, str) or number):
        raise RpcError(INVALID_REQUEST, f"'id' must be a string, a number or null, got {rid!r}")
    if not isinstance(d.get("method"), str):
        raise RpcError(INVALID_REQUEST, f"'method' must be a string, got {d.get('method')!r}", {"id": rid})
    params = d.get("params", {})
    if not isinstance(params, dict):
        raise RpcError(INVALID_PARAMS, "'params' must be an object (by name)", {"id": rid})
    return Request(rid, d["method"], params)


def error_of(exc: BaseException) -> RpcError:
    """The reply for an exception a method raised."""
    if isinstance(exc, RpcError):
        return exc
    data = {"type": type(exc).__name__}
    if isinstance(exc, InvalidInput):
        return RpcError(INVALID_PARAMS, str(exc), data)
    if isinstance(exc, InfeasibleTask):
        return RpcError(INFEASIBLE, str(exc), data)
    if isinstance(exc, SafeMotionError):
        return RpcError(REFUSED, str(exc), data)
    return RpcError(INTERNAL_ERROR, f"internal error: {type(exc).__name__}: {exc}", data)


def _finite(obj):
    """`obj` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def reply(rid, result=None, error: RpcError | None = None) -> bytes:
    """The reply's bytes: `result`, or `error`."""
    body = {"jsonrpc": "2.0", "id": rid}
    if error is not None:
        body["error"] = _finite(error.to_dict())
    else:
        body["result"] = _finite(result)
    return json.dumps(body, allow_nan=False).encode()
