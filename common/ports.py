"""Loopback TCP ports: a free one, and waiting until one accepts connections.

May touch: sockets on the host it is given (connects and binds only; never listens on
anything but what the caller names).
"""

from __future__ import annotations

import socket
import time


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port on ``host`` that was free a moment ago (another process may take it next:
    check that what you started is what answers)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def wait_for_port(host: str, port: int, timeout: float, alive=lambda: True) -> bool:
    """True once ``host:port`` accepts a TCP connection; False after ``timeout`` s or as soon
    as ``alive()`` (e.g. the server process is still running) turns False."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and alive():
        try:
            with socket.create_connection((host, port), timeout=0.2):
                return True
        except OSError:
            time.sleep(0.02)
    return False


def web_viewer_url(host: str, web_port: int, grpc_port: int) -> str:
    """The address of a Rerun web viewer on ``host:web_port`` that shows the gRPC stream
    served on ``host:grpc_port``."""
    return f"http://{host}:{web_port}/?url=rerun%2Bhttp%3A%2F%2F{host}%3A{grpc_port}%2Fproxy"
