"""Numeric array fields for messages.

May touch: numpy, pydantic. No Zenoh, no files.

On the wire an array is a msgpack map ``{"dtype": "<f4", "shape": [720], "data": <bin>}``
with ``data`` the raw little-endian bytes (docs/concepts/messages.md). In Python the field
holds a read-only :class:`numpy.ndarray`. Decoding checks everything before it trusts the
bytes: the dtype string against a per-field whitelist (never ``np.dtype(user_string)``),
the number of dimensions and fixed trailing sizes, an element budget, the byte count, and
finiteness where the field asks for it.

Use :func:`ndarray_field` in a message annotation::

    ranges: ndarray_field(dtypes=("<f4", "<f8"), shape=(None,), allow_inf=True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
from pydantic import GetCoreSchemaHandler, GetJsonSchemaHandler
from pydantic_core import PydanticCustomError, core_schema

#: Every dtype string a shipsim array may carry, with its numpy dtype. A field narrows
#: this set further. ``|u1`` and ``<u1`` both name one byte (numpy writes ``|u1``).
WIRE_DTYPES: dict[str, np.dtype] = {
    "<f4": np.dtype("<f4"),
    "<f8": np.dtype("<f8"),
    "|u1": np.dtype("u1"),
    "<u1": np.dtype("u1"),
    "<i4": np.dtype("<i4"),
    "<u4": np.dtype("<u4"),
}

#: Default element budget of one array (a 3600-ray scan is 3600 elements).
DEFAULT_MAX_ELEMENTS = 1_000_000


@dataclass(frozen=True)
class ArraySpec:
    """What one array field accepts.

    Parameters
    ----------
    dtypes : tuple of str
        Allowed wire dtype strings (keys of :data:`WIRE_DTYPES`); the first is preferred.
    shape : tuple of (int or None)
        One entry per dimension; ``None`` is free, an int fixes that dimension's size.
    max_elements : int
        Largest number of elements accepted (guards against oversized payloads).
    allow_inf : bool
        Whether +/-inf may appear (e.g. LiDAR "no return"). NaN is never accepted for
        floating-point arrays.
    max_abs : float or None
        Largest absolute value of an element (finite arrays only), None for no bound.
    min_elements : int
        Fewest elements accepted (1: never empty).
    """

    dtypes: tuple[str, ...]
    shape: tuple[int | None, ...]
    max_elements: int = DEFAULT_MAX_ELEMENTS
    allow_inf: bool = False
    max_abs: float | None = None
    min_elements: int = 0

    def __post_init__(self) -> None:
        unknown = [d for d in self.dtypes if d not in WIRE_DTYPES]
        if unknown or not self.dtypes:
            raise ValueError(f"unsupported dtypes {unknown or self.dtypes}")

    # -- validation ----------------------------------------------------------------------
    def _fail(self, reason: str) -> PydanticCustomError:
        return PydanticCustomError("ndarray", "{reason}", {"reason": reason})

    def _check_shape(self, shape: tuple[int, ...]) -> None:
        if len(shape) != len(self.shape):
            raise self._fail(f"expected {len(self.shape)} dimension(s), got {len(shape)}")
        if self.shape != (None,):  # (a free 1-D array, the common case, has nothing to match)
            for i, (got, want) in enumerate(zip(shape, self.shape)):
                if want is not None and got != want:
                    raise self._fail(f"dimension {i} must be {want}, got {got}")
        n = shape[0] if len(shape) == 1 else math.prod(shape)
        if n > self.max_elements:
            raise self._fail(f"{n} elements exceed the limit {self.max_elements}")
        if n < self.min_elements:
            raise self._fail(f"{n} elements, fewer than {self.min_elements}")

    def _check_values(self, arr: np.ndarray) -> None:
        if arr.dtype.kind == "f" and arr.size:
            if self.allow_inf:  # min and max propagate NaN: one pass, no temporary array
                if math.isnan(arr.min()):
                    raise self._fail("NaN is not allowed")
            elif not (math.isfinite(lo := arr.min()) and math.isfinite(hi := arr.max())):
                raise self._fail("NaN or Inf is not allowed")
            elif self.max_abs is not None and max(-float(lo), float(hi)) > self.max_abs:
                raise self._fail(f"values beyond +/-{self.max_abs:g} are not allowed")

    def from_wire(self, value: dict) -> np.ndarray:
        """Build a read-only array from the wire map, or raise a validation error."""
        if len(value) != 3 or "dtype" not in value or "shape" not in value or "data" not in value:
            raise self._fail("array map must have exactly the keys dtype, shape, data")
        dtype_s, shape, data = value["dtype"], value["shape"], value["data"]
        if not isinstance(dtype_s, str) or dtype_s not in self.dtypes:
            raise self._fail(f"dtype must be one of {list(self.dtypes)}, got {dtype_s!r:.40}")
        if not isinstance(shape, (list, tuple)) or not all(type(n) is int and 0 <= n < 2**63 for n in shape):
            raise self._fail("shape must be a list of non-negative integers")
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise self._fail("data must be msgpack bin (raw bytes)")
        shape = tuple(shape)
        self._check_shape(shape)
        dtype = WIRE_DTYPES[dtype_s]
        n = shape[0] if len(shape) == 1 else math.prod(shape)
        if len(data) != n * dtype.itemsize:
            raise self._fail(
                f"data holds {len(data)} bytes, shape {list(shape)} of {dtype_s} needs {n * dtype.itemsize}"
            )
        arr = np.frombuffer(bytes(data), dtype=dtype)
        if len(shape) != 1:
            arr = arr.reshape(shape)
        self._check_values(arr)
        return arr  # a view on immutable bytes: read-only

    def from_python(self, value: np.ndarray) -> np.ndarray:
        """Accept an ndarray built in Python: right dtype and shape; returns a read-only copy."""
        wire = _wire_dtype(value.dtype)
        if wire not in self.dtypes:
            raise self._fail(f"dtype must be one of {list(self.dtypes)}, got {value.dtype.str}")
        self._check_shape(value.shape)
        self._check_values(value)
        arr = np.array(value, dtype=WIRE_DTYPES[wire], copy=True, order="C")
        arr.setflags(write=False)
        return arr

    def validate(self, value: Any) -> np.ndarray:
        if isinstance(value, np.ndarray):
            return self.from_python(value)
        if isinstance(value, dict):
            return self.from_wire(value)
        raise self._fail(f"expected an array map {{dtype, shape, data}}, got {type(value).__name__}")

    # -- pydantic hooks ------------------------------------------------------------------
    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> core_schema.CoreSchema:
        return core_schema.no_info_plain_validator_function(
            self.validate,
            serialization=core_schema.plain_serializer_function_ser_schema(to_wire),
        )

    def __get_pydantic_json_schema__(
        self, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler
    ) -> dict[str, Any]:
        fixed = ", ".join("N" if n is None else str(n) for n in self.shape)
        values = ("+/-inf allowed, NaN never" if self.allow_inf else "finite values") + (
            f" within +/-{self.max_abs:g}" if self.max_abs is not None else ""
        )
        fixed_size = math.prod(n for n in self.shape if n is not None)
        one_free = sum(n is None for n in self.shape) == 1  # then its size alone sets the count
        least = -(-self.min_elements // fixed_size) if one_free and fixed_size else 0
        free = {"type": "integer", "minimum": least, "maximum": self.max_elements}
        return {
            "type": "object",
            "description": (
                f"numeric array, shape [{fixed}], "
                + (f"at least {self.min_elements} and " if self.min_elements else "")
                + f"at most {self.max_elements} elements; "
                f"data is raw little-endian bytes (msgpack bin); {values}"
            ),
            "properties": {
                "dtype": {"enum": list(self.dtypes)},
                "shape": {  # the fixed sizes as consts (a field's own description replaces the one above)
                    "type": "array",
                    "prefixItems": [free if n is None else {"const": n} for n in self.shape],
                    "items": False,
                    "minItems": len(self.shape),
                    "maxItems": len(self.shape),
                },
                "data": {"x-msgpack": "bin", "description": f"raw little-endian bytes; {values}"},
            },
            "required": ["dtype", "shape", "data"],
            "additionalProperties": False,
        }


_WIRE_OF: dict[np.dtype, str] = {}


def _wire_dtype(dtype: np.dtype) -> str:
    """The wire string of a numpy dtype, little-endian, e.g. ``<f4`` or ``|u1``."""
    wire = _WIRE_OF.get(dtype)
    if wire is None:
        little = dtype.newbyteorder("<") if dtype.byteorder == ">" else dtype
        wire = little.str
        if len(_WIRE_OF) < 256:  # (numpy has few dtypes; structured ones are refused anyway)
            _WIRE_OF[dtype] = wire
    return wire


def to_wire(arr: np.ndarray) -> dict[str, Any]:
    """Encode an array as the wire map ``{dtype, shape, data}`` (little-endian bytes)."""
    dtype = arr.dtype
    wire = _wire_dtype(dtype)
    if dtype.byteorder == ">":
        arr = arr.astype(WIRE_DTYPES[wire])
    return {"dtype": wire, "shape": list(arr.shape), "data": arr.tobytes(order="C")}


def ndarray_field(
    dtypes: tuple[str, ...] = ("<f8",),
    shape: tuple[int | None, ...] = (None,),
    *,
    max_elements: int = DEFAULT_MAX_ELEMENTS,
    allow_inf: bool = False,
    max_abs: float | None = None,
    min_elements: int = 0,
) -> Any:
    """An annotation for a numpy array message field (see :class:`ArraySpec`)."""
    return Annotated[np.ndarray, ArraySpec(tuple(dtypes), tuple(shape), max_elements, allow_inf, max_abs, min_elements)]
