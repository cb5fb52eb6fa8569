"""What the examples share: a Zenoh session and shipsim's wire format, from outside.

Nothing here comes from shipsim: the key names are those of docs/concepts/keys.md
table and the message layouts those of the JSON Schemas (``shipsim schema --out DIR``). A
payload is a msgpack map whose ``schema`` names its message; arrays travel as
``{dtype, shape, data}`` with ``data`` the raw little-endian bytes.
"""

from __future__ import annotations

import argparse
import json
import signal
import threading

import msgpack
import numpy as np
import zenoh


def arguments(description: str) -> argparse.ArgumentParser:
    """The options every example takes: the run, the vessel, the router."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--run", required=True, help="run id (the key namespace shipsim/<run>/)")
    p.add_argument("--vessel", required=True, help="vessel id, e.g. own")
    p.add_argument("--connect", required=True, help="zenoh router endpoint, e.g. tcp/127.0.0.1:7447")
    return p


def stop_on_signals() -> threading.Event:
    """An event set by Ctrl-C or SIGTERM."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return stop


def open_session(connect: str, stop: threading.Event) -> zenoh.Session | None:
    """A client session to the router at ``connect``, retried until it is up (None if stopped)."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    while not stop.is_set():
        try:
            return zenoh.open(conf)
        except zenoh.ZError:
            stop.wait(0.5)
    return None


def decode(payload) -> dict:
    """A sample's payload as the message map."""
    return msgpack.unpackb(payload.to_bytes(), raw=False)


def encode(message: dict) -> bytes:
    """A message map as msgpack (bytes as msgpack bin)."""
    return msgpack.packb(message, use_bin_type=True)


def encoding(schema: str) -> zenoh.Encoding:
    """The encoding shipsim declares for a message, e.g. ``shipsim.LidarScan/1``."""
    return zenoh.Encoding(f"application/msgpack;{schema}")


def fetch(session: zenoh.Session, key: str, schema: str, stop: threading.Event) -> dict | None:
    """Ask the queryable ``key`` until a reply carries a ``schema`` message (the world may
    start after this program); None if stopped first."""
    while not stop.is_set():
        for reply in session.get(key, timeout=2.0):
            if reply.ok is not None:
                msg = decode(reply.ok.payload)
                if isinstance(msg, dict) and msg.get("schema") == schema:
                    return msg
        stop.wait(0.5)
    return None


def array(field: dict) -> np.ndarray:
    """A ``{dtype, shape, data}`` map as a numpy array."""
    return np.frombuffer(field["data"], dtype=np.dtype(field["dtype"])).reshape(field["shape"])


class Latest:
    """The newest message on a key, from a subscriber (Zenoh's thread only stores it)."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self.message: dict | None = None
        self.fresh = threading.Event()
        self._sub = session.declare_subscriber(key, self._on_sample)

    def _on_sample(self, sample) -> None:
        self.message = decode(sample.payload)
        self.fresh.set()

    def wait(self, timeout: float) -> dict | None:
        """The newest message once one has come since the last call, else None after ``timeout``."""
        if not self.fresh.wait(timeout):
            return None
        self.fresh.clear()
        return self.message

    def undeclare(self) -> None:
        self._sub.undeclare()
