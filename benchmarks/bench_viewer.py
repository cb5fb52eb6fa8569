"""What the Rerun view costs: the run's real-time factor with and without the viewer, and
the scene's logging cost per message.

``python -m benchmarks.bench_viewer [--repeat N] [--scenario S] [--vessel V]``

- ``run_rtf``: ``shipsim run`` in lockstep, alternately with the viewer writing the
  ``.rrd`` and with ``--no-rrd`` (no viewer service), ``--repeat`` times each; medians of the
  summary's ``real_time_factor``; ratio = with / without (1.0: the view is free).
- ``scene_us_per_step``: the same run's recording fed to :class:`Scene` in this process,
  microseconds of logging per control step (every message of the step), against the
  recorder's decode of the same messages as baseline; ``scene_cpu_us_per_step``: the CPU
  time of this process meanwhile (Rerun's own threads included), which on a loaded machine
  says more than the wall time.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from benchmarks.bench_stack import run_once
from benchmarks.common import emit, machine


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.bench_viewer", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=3, help="runs of each kind (default %(default)s)")
    p.add_argument("--scenario", default="scenario1")
    p.add_argument("--vessel", default="otter", choices=("onrt", "otter"))
    args = p.parse_args(argv)
    params = {"scenario": args.scenario, "vessel": args.vessel, "repeat": args.repeat, **machine()}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        with_view, without = [], []
        for i in range(args.repeat):  # alternate, so that load drifts hit both alike
            with_view.append(run_once(out, f"view-{i}", args.scenario, args.vessel)["real_time_factor"])
            without.append(run_once(out, f"bare-{i}", args.scenario, args.vessel, "--no-rrd")["real_time_factor"])
        base, value = statistics.median(without), statistics.median(with_view)
        emit(
            "viewer",
            "run_rtf_with_viewer",
            value,
            "x real time",
            params=params | {"without_viewer": base, "ratio_with_over_without": round(value / base, 3)},
        )
        import rerun as rr

        from shipsim.common import codec
        from shipsim.common.mcapfile import read
        from shipsim.services.viewer.replay import recorded_messages
        from shipsim.services.viewer.scene import Scene

        recording = out / "view-0" / "recording.mcap"
        msgs = recorded_messages(recording)
        steps = max(1, len({m.stamp for m in msgs if type(m).__name__ == "VesselState"}))  # whatever the window
        raw = [m.data for m in read(recording)]
        t0 = time.perf_counter()
        for data in raw:
            codec.decode(data)
        decode = (time.perf_counter() - t0) / steps * 1e6
        stream = rr.RecordingStream("shipsim", recording_id="bench")
        stream.save(str(out / "bench.rrd"))
        scene = Scene(stream)
        t0, c0 = time.perf_counter(), time.process_time()
        for m in msgs:
            scene.handle(m)
        scene.finish()
        stream.flush()
        logging = (time.perf_counter() - t0) / steps * 1e6
        cpu = (time.process_time() - c0) / steps * 1e6
        stream.disconnect()
        emit(
            "viewer",
            "scene_us_per_step",
            logging,
            "us",
            baseline=decode,
            params=params | {"steps": steps, "baseline_is": "decoding the step's messages"},
        )
        emit("viewer", "scene_cpu_us_per_step", cpu, "us", params=params | {"steps": steps})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
