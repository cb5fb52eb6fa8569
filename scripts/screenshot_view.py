"""Screenshots of a run's Rerun view in a real browser (not in CI): the default layout and
each main view maximised, as a user sees them in Rerun's web viewer.

May touch: the run folder (read), a temporary folder (one .rrd per screenshot), OUT_DIR
(writes PNGs), child processes (the ``rerun`` CLI serving on 127.0.0.1, Chromium driven by
Playwright), loopback ports.

``scripts/screenshot-view RUN_DIR OUT_DIR [--width W --height H --timeout S]`` writes
``layout.png`` (the default layout at the end of the run), ``map.png``, ``polar.png``,
``bow.png`` and ``status.png`` (each view alone: the run's recording drawn again, as
``shipsim replay`` does, with a layout of that view only; ``bow.png`` at ``--bow-at``
seconds, underway, the others at the end of the run). Needs Debian's ``chromium``
(``apt-get install chromium``; software WebGL through SwiftShader) and the ``screenshots``
extra (Playwright, pointed at that browser: its own browser download is never used).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Chromium flags: software WebGL (no GPU here), no sandbox (root in a container).
CHROMIUM_ARGS = [
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
    "--enable-webgl",
    "--no-sandbox",
    "--disable-dev-shm-usage",
]
SHOTS = ("layout", "map", "polar", "bow", "status")
#: The views of ``map.png`` ... ``status.png`` (names of :func:`shipsim.services.viewer.scene.views`).
EXIT_USAGE = 2


def find_chromium(given: str | None) -> str | None:
    """The Chromium executable: ``given``, else Debian's ``chromium`` on PATH."""
    if given:
        return given if Path(given).is_file() else None
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def layouts() -> dict:
    """The layout of each screenshot, as ``Scene`` takes it: the default one, and each view
    alone (maximised), built by the view's own code."""
    import rerun.blueprint as rrb

    from shipsim.services.viewer import scene

    def alone(name: str):
        def make(ids, bounds, ranges):
            return rrb.Blueprint(scene.views(ids, bounds, ranges)[name], scene.time_panel(), collapse_panels=True)

        return make

    return {"layout": scene.blueprint, **{name: alone(name) for name in SHOTS[1:]}}


def draw(run_dir: Path, layout, out: Path, until: float | None = None) -> Path:
    """The run's recording drawn again (as ``shipsim replay`` does) into ``out`` with
    ``layout``, up to simulation time ``until`` (s; None: the whole run), its chunks merged
    for a quick load (:func:`optimized`)."""
    import rerun as rr

    from shipsim.services.viewer.replay import recorded_messages
    from shipsim.services.viewer.scene import Scene

    raw = out.with_suffix(".raw.rrd")
    stream = rr.RecordingStream("shipsim", recording_id=run_dir.name)
    stream.save(str(raw))
    scene = Scene(stream, layout=layout)
    for m in recorded_messages(run_dir / "recording.mcap"):
        if until is None or m.stamp <= until:
            scene.handle(m)
    scene.finish()
    stream.flush()
    stream.disconnect()
    return optimized(raw, out)


def optimized(rrd: Path, out: Path) -> Path:
    """The recording with its chunks merged (``rerun rrd optimize``): the same data in far
    fewer chunks, which a software-rendered browser loads in a fraction of the time; the
    file itself when that fails."""
    p = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "optimize", str(rrd), "-o", str(out)],
        stdin=subprocess.DEVNULL,
        capture_output=True,
        timeout=300,
    )
    return out if p.returncode == 0 and out.is_file() else rrd


def serve(rrd: Path) -> tuple[subprocess.Popen, str]:
    """The ``rerun`` CLI serving ``rrd`` to its web viewer on 127.0.0.1: the process and
    the viewer's address."""
    from shipsim.common.ports import free_port, wait_for_port, web_viewer_url

    grpc, web = free_port(), free_port()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rerun",
            "--serve-web",
            "--bind",
            "127.0.0.1",
            "--port",
            str(grpc),
            "--web-viewer-port",
            str(web),
            str(rrd),
        ],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )  # its own group: `python -m rerun` runs the viewer as a child
    if not (
        wait_for_port("127.0.0.1", grpc, 30.0, alive=lambda: proc.poll() is None)
        and wait_for_port("127.0.0.1", web, 30.0, alive=lambda: proc.poll() is None)
    ):
        stop(proc)
        raise RuntimeError("the rerun web viewer did not come up")
    return proc, web_viewer_url("127.0.0.1", web, grpc)


def stop(proc: subprocess.Popen) -> None:
    """Stop the server and its child (the ``rerun`` binary, which outlives a terminated
    ``python -m rerun``): the whole process group."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=10)
            time.sleep(0.5)  # the child's own exit
        except subprocess.TimeoutExpired:
            continue


def shoot(page, url: str, path: Path, timeout: float, settle: float) -> float:
    """Open ``url`` and save a screenshot once the page has rendered: the viewer's canvas is
    there and two screenshots ``settle`` s apart are the same (data loaded, layout done).
    Returns the seconds it took."""
    t0 = time.monotonic()
    page.goto(url, wait_until="load", timeout=timeout * 1000)
    page.wait_for_selector("canvas", timeout=timeout * 1000)
    last = None
    time.sleep(settle)
    while True:
        png = page.screenshot(timeout=timeout * 1000)
        digest = hashlib.sha256(png).hexdigest()
        if digest == last or time.monotonic() - t0 > timeout:
            break
        last = digest
        time.sleep(settle)
    path.write_bytes(png)
    return time.monotonic() - t0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="scripts/screenshot-view", description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run folder (runs/<run-id>) with its recording.mcap")
    p.add_argument("out_dir", type=Path, metavar="OUT_DIR", help="where to write the PNGs (created)")
    p.add_argument("--width", type=int, default=1600, help="browser width, px (default %(default)s)")
    p.add_argument("--height", type=int, default=1000, help="browser height, px (default %(default)s)")
    p.add_argument("--timeout", type=float, default=180.0, help="longest wait per screenshot, s (default %(default)s)")
    p.add_argument(
        "--settle",
        type=float,
        default=6.0,
        help="seconds between the screenshots compared to tell that the page is still (default %(default)s)",
    )
    p.add_argument("--chromium", metavar="PATH", help="the browser (default: chromium on PATH)")
    p.add_argument(
        "--bow-at",
        type=float,
        default=30.0,
        metavar="S",
        help="simulation time of bow.png, s (default %(default)s: underway among the obstacles; "
        "the other screenshots show the end of the run)",
    )
    p.add_argument(
        "--only",
        action="append",
        choices=SHOTS,
        metavar="NAME",
        help=f"take only this screenshot (repeatable; one of {', '.join(SHOTS)})",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if not (args.run_dir / "recording.mcap").is_file():
        print(f"screenshot-view: {args.run_dir} is not a run folder (no recording.mcap in it)", file=sys.stderr)
        return EXIT_USAGE
    chromium = find_chromium(args.chromium)
    if chromium is None:
        print(
            "screenshot-view: no Chromium found: install Debian's package (apt-get install -y chromium) "
            "or give --chromium PATH",
            file=sys.stderr,
        )
        return EXIT_USAGE
    try:
        from playwright.sync_api import Error as PlaywrightError
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("screenshot-view: Playwright is missing: pip install -e '.[screenshots]'", file=sys.stderr)
        return EXIT_USAGE
    args.out_dir.mkdir(parents=True, exist_ok=True)
    failed: list[str] = []
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium, headless=True, args=CHROMIUM_ARGS)
        try:
            for name, layout in layouts().items():
                if args.only and name not in args.only:
                    continue
                until = args.bow_at if name == "bow" else None
                proc, url = serve(draw(args.run_dir, layout, Path(tmp) / f"{name}.rrd", until))
                try:
                    page = browser.new_page(viewport={"width": args.width, "height": args.height})
                    took = shoot(page, url, args.out_dir / f"{name}.png", args.timeout, args.settle)
                    page.close()
                except PlaywrightError as exc:
                    failed.append(name)
                    print(f"screenshot-view: {name}.png not taken: {str(exc).splitlines()[0]}", file=sys.stderr)
                    continue
                finally:
                    stop(proc)
                print(f"screenshot-view: {args.out_dir / (name + '.png')} ({took:.0f} s)", file=sys.stderr)
        finally:
            browser.close()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
