"""Screenshots of a run's Rerun view in a real browser (not in CI): the default layout and
each main view maximised, as a user sees them in Rerun's web viewer.

May touch: the run folder (read), OUT_DIR (writes PNGs and, in a temporary folder, one .rbl
blueprint per view), child processes (the ``rerun`` CLI serving on 127.0.0.1, Chromium
driven by Playwright), loopback ports.

``scripts/screenshot-view RUN_DIR OUT_DIR [--width W --height H --timeout S]`` writes
``layout.png`` (the default layout at the end of the run), ``map.png``, ``polar.png``,
``bow.png`` and ``status.png`` (each view alone: its blueprint served with the run's
``.rrd``). Needs Debian's ``chromium`` (``apt-get install chromium``; software WebGL through
SwiftShader) and the ``screenshots`` extra (Playwright, pointed at that browser: its own
browser download is never used).
"""

from __future__ import annotations

import argparse
import hashlib
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Chromium flags: software WebGL (no GPU here), no sandbox (root in a container).
CHROMIUM_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
                 "--enable-webgl", "--no-sandbox", "--disable-dev-shm-usage"]
SHOTS = ("layout", "map", "polar", "bow", "status")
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


def find_rrd(run_dir: Path) -> Path | None:
    """The run's view: ``<run-id>.rrd``, else ``replay.rrd``, else the only ``.rrd`` there."""
    for p in (run_dir / f"{run_dir.name}.rrd", run_dir / "replay.rrd"):
        if p.is_file():
            return p
    found = sorted(run_dir.glob("*.rrd"))
    return found[0] if len(found) == 1 else None


def blueprints(run_dir: Path, out: Path) -> dict[str, Path]:
    """One ``.rbl`` per screenshot: the default layout, and each view alone (maximised),
    built by the view's own code from the run's world and fleet."""
    import rerun.blueprint as rrb

    from shipsim.common.messages import Fleet, WorldGeometry
    from shipsim.services.viewer import scene
    from shipsim.services.viewer.replay import recorded_messages

    geometry = fleet = None
    for m in recorded_messages(run_dir / "recording.mcap"):
        if isinstance(m, WorldGeometry) and geometry is None:
            geometry = m
        elif isinstance(m, Fleet) and fleet is None:
            fleet = m
        if geometry is not None and fleet is not None:
            break
    ids = [v.vessel_id for v in fleet.vessels] if fleet else []
    bounds = (geometry.x_min, geometry.x_max, geometry.y_min, geometry.y_max) if geometry else None
    ranges = {v.vessel_id: v.lidar.range_max for v in fleet.vessels} if fleet else {}
    v = scene.views(ids, bounds, ranges)
    layouts = {"layout": scene.blueprint(ids, bounds, ranges)}
    for name in ("map", "polar", "bow", "status"):
        if name in v:
            layouts[name] = rrb.Blueprint(v[name], scene.time_panel(), collapse_panels=True)
    paths = {}
    for name, bp in layouts.items():
        paths[name] = out / f"{name}.rbl"
        bp.save("shipsim", str(paths[name]))
    return paths


def optimized(rrd: Path, out: Path) -> Path:
    """The recording with its chunks merged (``rerun rrd optimize``): the same data in far
    fewer chunks, which a software-rendered browser loads in a fraction of the time; the
    file itself when that fails."""
    p = subprocess.run([sys.executable, "-m", "rerun", "rrd", "optimize", str(rrd), "-o", str(out)],
                       stdin=subprocess.DEVNULL, capture_output=True, timeout=300)
    return out if p.returncode == 0 and out.is_file() else rrd


def serve(rrd: Path, rbl: Path) -> tuple[subprocess.Popen, str]:
    """The ``rerun`` CLI serving ``rrd`` with the layout ``rbl`` to its web viewer on
    127.0.0.1: the process and the viewer's address."""
    from shipsim.common.ports import free_port, wait_for_port, web_viewer_url

    grpc, web = free_port(), free_port()
    proc = subprocess.Popen([sys.executable, "-m", "rerun", "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc),
                             "--web-viewer-port", str(web), str(rrd), str(rbl)],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if not (wait_for_port("127.0.0.1", grpc, 30.0, alive=lambda: proc.poll() is None)
            and wait_for_port("127.0.0.1", web, 30.0, alive=lambda: proc.poll() is None)):
        stop(proc)
        raise RuntimeError("the rerun web viewer did not come up")
    return proc, web_viewer_url("127.0.0.1", web, grpc)


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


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
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run folder (runs/<run-id>) with its .rrd "
                                                                 "and recording.mcap")
    p.add_argument("out_dir", type=Path, metavar="OUT_DIR", help="where to write the PNGs (created)")
    p.add_argument("--width", type=int, default=1600, help="browser width, px (default %(default)s)")
    p.add_argument("--height", type=int, default=1000, help="browser height, px (default %(default)s)")
    p.add_argument("--timeout", type=float, default=180.0, help="longest wait per screenshot, s (default %(default)s)")
    p.add_argument("--settle", type=float, default=6.0,
                   help="seconds between the screenshots compared to tell that the page is still (default %(default)s)")
    p.add_argument("--chromium", metavar="PATH", help="the browser (default: chromium on PATH)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    rrd = find_rrd(args.run_dir) if args.run_dir.is_dir() else None
    if rrd is None or not (args.run_dir / "recording.mcap").is_file():
        print(f"screenshot-view: {args.run_dir} is not a run folder with one .rrd and recording.mcap", file=sys.stderr)
        return EXIT_USAGE
    chromium = find_chromium(args.chromium)
    if chromium is None:
        print("screenshot-view: no Chromium found: install Debian's package (apt-get install -y chromium) "
              "or give --chromium PATH", file=sys.stderr)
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
        layouts = blueprints(args.run_dir, Path(tmp))
        rrd = optimized(rrd, Path(tmp) / "view.rrd")
        browser = pw.chromium.launch(executable_path=chromium, headless=True, args=CHROMIUM_ARGS)
        try:
            for name in SHOTS:
                if name not in layouts:
                    continue
                proc, url = serve(rrd, layouts[name])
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
