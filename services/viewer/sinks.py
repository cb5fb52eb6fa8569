"""Where the view goes: an ``.rrd`` file, a native viewer window, a loopback web server.

May touch: the Rerun SDK, the ``rerun`` executable of this environment (started as child
processes), the ``.rrd`` path it is given, the environment (to see whether a display exists).

Rerun's own ``serve_grpc`` binds every interface; here a server is the ``rerun`` CLI started
with ``--bind`` (127.0.0.1 unless asked otherwise), and the stream connects to it as a gRPC
client. A native viewer is spawned only where a display exists: without one ``spawn`` fails
and the SDK then retries flushing for ~15 s at exit, so that case is refused up front.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import rerun as rr

from shipsim.common.ports import free_port, wait_for_port, web_viewer_url


class SinkError(RuntimeError):
    """A sink asked for cannot be opened (no display, a server that does not come up)."""


def has_display() -> bool:
    """True where a native window can open (always on macOS and Windows)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


@dataclass
class Sinks:
    """The open sinks of one stream and the processes behind them."""

    stream: rr.RecordingStream
    rrd: Path | None = None
    url: str | None = None
    """Web viewer address when serving."""
    procs: list[subprocess.Popen] = field(default_factory=list)

    def close(self, keep_serving: bool = False) -> None:
        """Flush and close the stream; stop the server unless ``keep_serving``."""
        try:
            self.stream.flush(timeout_sec=10.0)  # bounded: a gone viewer must not hold the exit
        except RuntimeError as exc:  # the server or window went first (Ctrl-C reaches it too)
            print(f"viewer: {exc}", file=sys.stderr)
        self.stream.disconnect()
        if not keep_serving:
            self.stop_processes()

    def stop_processes(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(timeout=5)


def open_sinks(
    app_id: str,
    recording_id: str,
    *,
    rrd: Path | None = None,
    spawn: bool = False,
    serve: bool = False,
    bind: str = "127.0.0.1",
    grpc_port: int = 0,
    web_port: int = 0,
) -> Sinks:
    """A recording stream writing to every sink asked for.

    Parameters
    ----------
    app_id, recording_id : str
        Rerun application and recording ids (the run id: streams of one run merge).
    rrd : Path, optional
        ``.rrd`` file to write.
    spawn : bool
        Open a native viewer window; :class:`SinkError` where there is no display.
    serve : bool
        Start a gRPC server and the web viewer on ``bind`` (ports 0: free ones).

    Notes
    -----
    The server is a child in this process's group (it ends with it); a viewer window is
    detached (it stays open after the run, until the user closes it). Their output goes to
    this process's standard error.
    """
    stream = rr.RecordingStream(app_id, recording_id=recording_id)
    out = Sinks(stream, rrd=rrd)
    sinks: list = []
    if rrd is not None:
        rrd.parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.sinks.FileSink(str(rrd)))
    if spawn and not has_display():
        raise SinkError(
            "no display here (DISPLAY/WAYLAND_DISPLAY unset): cannot open a viewer window; "
            "use --serve for the web viewer, or open the .rrd later with `rerun FILE.rrd`"
        )
    for wanted, args in (
        (spawn, ["--port", "{grpc}"]),
        (serve, ["--serve-web", "--bind", bind, "--port", "{grpc}", "--web-viewer-port", "{web}"]),
    ):
        if not wanted:
            continue
        g = grpc_port or free_port(bind if serve else "127.0.0.1")
        w = web_port or free_port(bind)
        proc = subprocess.Popen(
            [sys.executable, "-m", "rerun", *[a.format(grpc=g, web=w) for a in args]],
            stdin=subprocess.DEVNULL,
            stdout=sys.stderr,
            start_new_session=not serve,
        )
        if serve:
            out.procs.append(proc)  # a window is the user's to close
        host = bind if serve else "127.0.0.1"
        if not wait_for_port(host, g, 20.0, alive=lambda p=proc: p.poll() is None):
            out.stop_processes()
            if proc.poll() is None:
                proc.kill()
            raise SinkError(f"the Rerun {'server' if serve else 'viewer'} did not come up on {host}:{g}")
        sinks.append(rr.sinks.GrpcSink(f"rerun+http://{host}:{g}/proxy"))
        if serve:
            out.url = web_viewer_url(host, w, g)
    if sinks:
        stream.set_sinks(*sinks)
    return out
