"""Principal dimensions of the vessel kinds, for hull footprints (world judge, LiDAR).

May touch: nothing. The numbers are the models' own (paper Tables 1 and 2; Yasukawa &
Yoshimura 2015 for KVLCC2); ``tests/test_params.py`` checks they equal the dynamics
parameter files, so the two can never drift apart.
"""

from __future__ import annotations

#: kind -> (length L, beam B), m.
DIMENSIONS: dict[str, tuple[float, float]] = {
    "onrt": (3.147, 0.384),
    "otter": (2.0, 1.08),
    "kvlcc2": (7.0, 1.27),
}
