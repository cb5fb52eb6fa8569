"""Vessel colours shared by every view (the Rerun view, the Foxglove export), in fleet order.

May touch: nothing (constants and pure functions). A vessel keeps one colour in every view:
the ``index``-th vessel of the run's Fleet takes ``PALETTE[index % len(PALETTE)]``.

The hues are six of the classic Tableau 10 palette (Tableau Software; matplotlib calls it
``tab10``), red first, as 8-bit sRGB: mid-saturation hues told apart on white and on dark
backgrounds, and from the polar view's zone colours by their role (lines of one vessel).
"""

from __future__ import annotations

#: Vessel colours, 8-bit sRGB, in fleet order; the palette repeats past its end.
PALETTE: tuple[tuple[int, int, int], ...] = (
    (214, 39, 40),
    (31, 119, 180),
    (44, 160, 44),
    (255, 127, 14),
    (148, 103, 189),
    (23, 190, 207),
)


def color_of(index: int) -> tuple[int, int, int]:
    """The colour of the ``index``-th vessel of the fleet, 8-bit sRGB."""
    return PALETTE[index % len(PALETTE)]


def color01(index: int) -> tuple[float, float, float]:
    """The same colour as :func:`color_of`, channels 0..1 (Foxglove's convention)."""
    return tuple(round(c / 255.0, 4) for c in color_of(index))


def tint(color: tuple[int, int, int], amount: float) -> tuple[int, int, int]:
    """``color`` blended toward white by ``amount`` (0: unchanged, 1: white): a second line
    of the same vessel (desired vs actual) told apart from the first at a glance."""
    return tuple(int(round(c + (255 - c) * amount)) for c in color)
