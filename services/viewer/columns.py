"""Rows of Rerun entities kept as flat numbers and sent as ready-made Arrow columns.

May touch: the Rerun SDK (its archetypes' component descriptors, ``send_columns``), pyarrow
(which the SDK brings), numpy. No Zenoh, no files, no messages.

Rerun's own column builders (``Archetype.columns``) convert their input value by value in
Python (a line strip at a time, each through a validator) and cost more than the drawing
they carry; here the values of every row of an entity are kept as numpy rows and turned
into one Arrow array per component at :meth:`Rows.send`: the same arrays (same component
descriptors and Arrow types, checked against ``Archetype.columns`` in the tests), built at
once from a flat float32 buffer and its offsets.

Field kinds (:data:`FIELDS`): ``strips`` (a row is a list of polylines of 2-D points),
``vec`` (a row is a (k, width) array: k instances), ``f64`` (a row is a sequence of k
floats), ``str`` (a row is a list of k strings).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pyarrow as pa
import rerun as rr

#: (archetype, field) -> (kind, width): what each batched field holds (see the module text).
FIELDS: dict[tuple[type, str], tuple[str, int]] = {
    (rr.LineStrips2D, "strips"): ("strips", 2),
    (rr.Points2D, "positions"): ("vec", 2),
    (rr.Points3D, "positions"): ("vec", 3),
    (rr.Arrows2D, "origins"): ("vec", 2),
    (rr.Arrows2D, "vectors"): ("vec", 2),
    (rr.Transform3D, "translation"): ("vec", 3),
    (rr.Transform3D, "quaternion"): ("vec", 4),
    (rr.Scalars, "scalars"): ("f64", 1),
    (rr.TextDocument, "text"): ("str", 1),
}

_SCHEMA: dict[tuple[type, str], tuple[rr.ComponentDescriptor, pa.DataType]] = {}


def schema(archetype: type, name: str) -> tuple[rr.ComponentDescriptor, pa.DataType]:
    """The component descriptor and Arrow type of ``archetype``'s field ``name``, as Rerun's
    own ``archetype.columns`` makes them (asked once, with one sample value)."""
    key = (archetype, name)
    if key not in _SCHEMA:
        kind, width = FIELDS[key]
        sample = {
            "strips": [np.zeros((2, width))],
            "vec": np.zeros((1, width)),
            "f64": [0.0],
            "str": [""],
        }[kind]
        (column,) = archetype.columns(**{name: sample})
        _SCHEMA[key] = column.descriptor, column.component_batch.as_arrow_array().type
    return _SCHEMA[key]


class _Column:
    """A component column as ``send_columns`` reads it (what ``rr.ComponentColumn`` gives:
    its descriptor, and a list array of one entry per row), the Arrow array made already."""

    def __init__(self, descriptor: rr.ComponentDescriptor, array: pa.Array) -> None:
        self._descriptor, self._array = descriptor, array

    def component_descriptor(self) -> rr.ComponentDescriptor:
        return self._descriptor

    def as_arrow_array(self) -> pa.Array:
        return self._array


class _Times:
    """A time column as ``send_columns`` reads it (``rr.TimeColumnLike``)."""

    def __init__(self, timeline: str, array: pa.Array) -> None:
        self._timeline, self._array = timeline, array

    def timeline_name(self) -> str:
        return self._timeline

    def as_arrow_array(self) -> pa.Array:
        return self._array


_I32 = pa.int32()
_NS = pa.duration("ns")


def _primitive(arrow_type: pa.DataType, values: np.ndarray) -> pa.Array:
    """A numpy array (contiguous, of ``arrow_type``'s width) as an Arrow array, no copy."""
    values = np.ascontiguousarray(values)
    return pa.Array.from_buffers(arrow_type, len(values), [None, pa.py_buffer(values)])


def _offsets(ends: list[int]) -> pa.Array:
    """Arrow offsets (int32) from the running ends of the entries, 0 first."""
    return _primitive(_I32, np.array(ends, dtype=np.int32))


def _floats(parts: list, width: int) -> np.ndarray:
    """The rows' values as one flat float32 array (``width`` values per instance)."""
    if not parts:
        return np.zeros(0, dtype=np.float32)
    return np.concatenate(parts, axis=0).astype(np.float32).reshape(-1)


@dataclass
class _Field:
    kind: str
    width: int
    parts: list = field(default_factory=list)
    """Values, one entry per row (``strips``: one per polyline)."""
    row_ends: list = field(default_factory=lambda: [0])
    """Offsets of the rows: instances so far at the end of each row, 0 first."""
    strip_ends: list = field(default_factory=lambda: [0])
    """Offsets of the polylines: points so far at the end of each (``strips`` only)."""

    def add(self, values) -> None:
        if self.kind == "strips":
            self.parts.extend(values)
            ends, n = self.strip_ends, self.strip_ends[-1]
            for s in values:
                n += len(s)
                ends.append(n)
        elif self.kind == "vec":
            values = np.asarray(values, dtype=float).reshape(-1, self.width)
            self.parts.append(values)
        else:
            self.parts.extend(values)
        self.row_ends.append(self.row_ends[-1] + len(values))

    def array(self, arrow_type: pa.DataType) -> pa.Array:
        if self.kind == "f64":
            return _primitive(arrow_type, np.asarray(self.parts, dtype=np.float64))
        if self.kind == "str":
            return pa.array(self.parts, type=arrow_type)
        if self.kind == "vec":
            return pa.FixedSizeListArray.from_arrays(_floats(self.parts, self.width), type=arrow_type)
        points = pa.FixedSizeListArray.from_arrays(_floats(self.parts, self.width), type=arrow_type.value_type)
        return pa.ListArray.from_arrays(_offsets(self.strip_ends), points, type=arrow_type)


class Rows:
    """The rows of one entity waiting to be sent: a time per row and, per field, its values.

    Parameters
    ----------
    archetype : type
        The Rerun archetype the rows are (``rr.LineStrips2D``, ``rr.Scalars``, ...); its
        batched fields must be in :data:`FIELDS`. Styles that never change (colours, radii,
        labels) are not rows: they are logged once, static, beside them.
    """

    def __init__(self, archetype: type) -> None:
        self.archetype = archetype
        self.times: list[float] = []
        self.fields: dict[str, _Field] = {}

    def __len__(self) -> int:
        return len(self.times)

    def add(self, t: float, **values) -> None:
        """One row at time ``t`` (s): each field's values, one entry per instance (``strips``:
        one polyline per instance), the same number of instances in every field."""
        self.times.append(t)
        for name, v in values.items():
            f = self.fields.get(name)
            if f is None:
                if self.times[:-1]:
                    raise ValueError(f"{self.archetype.__name__}.{name}: a field every row has, or none")
                f = self.fields[name] = _Field(*FIELDS[(self.archetype, name)])
            f.add(v)

    def columns(self) -> list[_Column]:
        """The rows as component columns: per field, a list array of one entry per row (what
        ``Archetype.columns(...).partition(lengths)`` gives ``send_columns``)."""
        out = []
        for name, f in self.fields.items():
            if len(f.row_ends) != len(self.times) + 1:
                raise ValueError(f"{self.archetype.__name__}.{name}: a field every row has, or none")
            descriptor, arrow_type = schema(self.archetype, name)
            out.append(_Column(descriptor, pa.ListArray.from_arrays(_offsets(f.row_ends), f.array(arrow_type))))
        return out

    def time_column(self, timeline: str) -> _Times:
        """The rows' times (s) on ``timeline``: durations in nanoseconds, rounded as
        ``set_time`` rounds them."""
        ns = np.round(np.asarray(self.times, dtype=np.float64) * 1e9).astype(np.int64)
        return _Times(timeline, _primitive(_NS, ns))

    def send(self, stream: rr.RecordingStream, path: str, timeline: str = "sim") -> None:
        """Send every row to ``path`` in one ``send_columns`` call, then forget them."""
        if self.times:
            stream.send_columns(path, indexes=[self.time_column(timeline)], columns=self.columns())
        self.times, self.fields = [], {}
