"""The view's batched rows: the Arrow columns built here are Rerun's own, and a run's .rrd
has every step's row of every per-step entity, however the batches were cut."""

from __future__ import annotations

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from shipsim.common.geometry import hull_footprint, hull_outline
from shipsim.services.viewer import draw
from shipsim.services.viewer import scene as scene_module
from shipsim.services.viewer.columns import Rows
from shipsim.services.viewer.scene import Scene

from test_viewer import _messages

RNG = np.random.default_rng(7)

CASES = [
    (rr.LineStrips2D, [{"strips": [RNG.random((5, 2)), RNG.random((3, 2))]}, {"strips": [RNG.random((4, 2))]}]),
    (rr.Points2D, [{"positions": RNG.random((1, 2))}, {"positions": RNG.random((3, 2))}]),
    (
        rr.Points3D,
        [{"positions": RNG.random((4, 3))}, {"positions": np.zeros((0, 3))}, {"positions": RNG.random((2, 3))}],
    ),
    (
        rr.Arrows2D,
        [
            {"origins": np.zeros((2, 2)), "vectors": [np.array([1.0, 2.0]), np.array([3.0, 4.0])]},
            {"origins": np.ones((1, 2)), "vectors": [np.array([5.0, 6.0])]},
        ],
    ),
    (rr.Transform3D, [{"translation": [(1.0, 2.0, 0.0)], "quaternion": [(0.0, 0.0, 0.6, 0.8)]}] * 3),
    (rr.Scalars, [{"scalars": [1.5]}, {"scalars": [-2.5]}]),
    (rr.TextDocument, [{"text": ["**a**"]}, {"text": ["b | c"]}]),
]


@pytest.mark.parametrize("archetype, rows", CASES, ids=[c[0].__name__ for c in CASES])
def test_the_columns_are_those_rerun_builds_from_the_same_rows(archetype, rows):
    times = [0.1 * k for k in range(len(rows))]
    mine = Rows(archetype)
    for t, row in zip(times, rows):
        mine.add(t, **row)
    fields: dict[str, list] = {}
    for row in rows:
        for name, values in row.items():
            fields.setdefault(name, []).extend(values)
    lengths = [len(next(iter(row.values()))) for row in rows]
    theirs = archetype.columns(**fields).partition(lengths)
    got = {c.component_descriptor(): c.as_arrow_array() for c in mine.columns()}
    want = {c.component_descriptor(): c.as_arrow_array() for c in theirs}
    assert got.keys() == want.keys()
    for descriptor, array in want.items():
        assert got[descriptor].type == array.type, descriptor
        assert got[descriptor].equals(array), descriptor
    # the times as set_time would give them (0.1 * 3 is not 0.3: rounded to the nanosecond alike)
    assert mine.time_column("sim").as_arrow_array().equals(rr.TimeColumn("sim", duration=times).as_arrow_array())


def test_a_field_that_only_some_rows_have_is_refused():
    rows = Rows(rr.Arrows2D)
    rows.add(0.0, origins=np.zeros((1, 2)), vectors=np.ones((1, 2)))
    with pytest.raises(ValueError, match="every row"):
        rows.add(0.1, origins=np.zeros((1, 2)))
        rows.columns()


def test_the_hull_and_heading_in_map_axes_are_the_world_ones_turned():
    outline = draw.closed(hull_outline(2.0, 1.08))
    for x, y, psi in ((0.0, 0.0, 0.0), (12.5, -3.0, 0.7), (-4.0, 9.0, -2.9)):
        want = draw.to_map(draw.closed(hull_footprint(x, y, psi, 2.0, 1.08)))
        assert np.allclose(draw.outline_map(outline, x, y, psi), want)
        vectors = draw.heading_vectors_map([psi, psi + 1.0], 5.0)
        assert np.allclose(vectors, [draw.heading_vector_map(a, 5.0) for a in (psi, psi + 1.0)])


def _rows_and_times(path) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for chunk in RrdReader(path).stream():
        if chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if "sim" in batch.schema.names:
            out.setdefault(str(chunk.entity_path), []).extend(batch.column("sim").cast("int64").to_pylist())
    return out


def test_every_step_is_in_the_rrd_once_however_the_batches_are_cut(tmp_path, monkeypatch):
    """Batches close on simulation time, on wall time (a live view's lag) and on the host's
    timer: each step's row is in the file once, at its own time, and nothing is left behind."""
    steps = 75  # 7.4 s of simulation: two batches by simulation time and a part one at the end
    monkeypatch.setattr(scene_module, "BATCH_SECONDS", 3.0)
    wall = iter(np.arange(0.0, 1e3, 0.013))  # a slow machine: wall-time flushes come between them
    monkeypatch.setattr(scene_module.time, "monotonic", lambda: next(wall))
    rrd = tmp_path / "s.rrd"
    stream = rr.RecordingStream("shipsim", recording_id="batches")
    stream.save(str(rrd))
    scene = Scene(stream)
    flushes = 0
    for k, msg in enumerate(_messages(steps)):
        scene.handle(msg)
        if k % 37 == 0:
            scene.flush()  # the component's timer, at any moment
            flushes += 1
    scene.finish()
    stream.flush()
    stream.disconnect()
    found = _rows_and_times(rrd)
    want = [round(k * 0.1 * 1e9) for k in range(steps)]
    for vid in ("a", "b"):
        for path in (
            "map/{v}/hull",
            "map/{v}/marker",
            "map/{v}/heading",
            "map/{v}/scan",
            "world3d/{v}",
            "world3d/lidar/{v}",
            "polar/{v}/rays",
            "polar/{v}/arrows",
            "polar/{v}/arrow_labels",
            "ts/speed/{v}",
            "ts/actuators/{v}/port_rpm",
            "ts/heading/{v}/psi",
            "ts/heading/{v}/psi_d",
            "ts/min_distance/{v}/ground_truth",
            "ts/min_distance/{v}/lidar",
        ):
            p = "/" + path.format(v=vid)
            assert sorted(found[p]) == want, p  # every step once, at its stamp
        track = [p for p in found if p.startswith(f"/map/{vid}/track/")]
        assert len(track) >= 3  # batches of >= 1 s of simulation, the last one at the finish
    assert flushes > 3
