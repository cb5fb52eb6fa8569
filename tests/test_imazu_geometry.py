"""The Imazu cases' geometry on the COLREG scores' length scale (pure geometry, no run): the
table's 6 NM is 111.1 own lengths, so every target of the 22 cases and of their seeded
variants starts about 2 r_min or more from the own ship, inside the AIS range."""

from __future__ import annotations

import math

import pytest

from shipsim.common import encounters, vessels
from shipsim.services.world import imazu
from shipsim.services.world import scenario as sc


def test_the_table_distance_is_on_the_scores_reference_length():
    ref = encounters.load_params().reference_length_m
    assert ref == 100.0  # the sources' ranges: r_min 1000 m = 10 L, stage 4 400 m = four ship lengths
    assert imazu.start_lengths() == pytest.approx(6 * 1852.0 / ref)  # 111.1 L


def start_ranges(doc: dict, length: float) -> list[float]:
    """Each target's range from the own ship at t = 0, own lengths."""
    own = doc["vessels"][0]["start"]
    return [math.hypot(t["start"][0] - own[0], t["start"][1] - own[1]) / length for t in doc["traffic"]]


@pytest.mark.parametrize("kind", ["otter", "onrt"])
def test_every_target_starts_beyond_about_two_r_min_and_within_ais_range(kind):
    L = vessels.get(kind).length
    r_min = encounters.load_params().r_min_lengths
    d = imazu.start_lengths()
    nearest_case, nearest_variant = math.inf, math.inf
    for case in range(1, 23):
        for seed in (None, *range(1, 16)):
            doc = imazu.document(case, kind, seed)
            ranges = start_ranges(doc, L)
            ais = doc["ais"]["range"] / L
            assert max(ranges) < ais, (case, seed)  # every target is reported from the start
            assert doc["vessels"][0]["mission"]["goal"][0] / L == pytest.approx(2 * d, rel=1e-6)  # beyond the CPA point
            if seed is None:
                nearest_case = min(nearest_case, min(ranges))
            else:
                nearest_variant = min(nearest_variant, min(ranges))
    # the nearest targets of the 22 cases (cases 6, 12-14, 17: 10 deg apart on the 6 NM circle) start 19.4 L away
    assert nearest_case == pytest.approx(2 * 6 * math.sin(math.radians(5.0)) * d / 6, rel=1e-3)
    assert nearest_case >= 1.9 * r_min
    # a variant's rotation toward the own ship is mirrored below min_start_lengths; the sideways shift is 1 L
    jit = imazu.table()["jitter"]
    assert nearest_variant >= jit["min_start_lengths"] - jit["cpa_offset_lengths"] - 1e-6
    assert nearest_variant >= 1.8 * r_min


def test_a_compressed_case_scales_every_distance_and_survives_a_rebuild_for_another_kind():
    full, short = imazu.document(6, "otter"), imazu.document(6, "otter", start=20.0)
    f = 20.0 / imazu.start_lengths()
    for a, b in zip(full["traffic"], short["traffic"]):
        assert b["start"] == pytest.approx([f * a["start"][0], f * a["start"][1]], abs=1e-3)
        assert b["speed"] == a["speed"]  # the same arrival at the CPA point: speeds do not scale
    assert short["time_limit"] == pytest.approx(f * full["time_limit"], rel=1e-3)
    s = imazu.scenario(6, "otter", start=20.0).with_kind("onrt")
    assert s.spec.vessels[0].mission.goal[0] == pytest.approx(40.0 * vessels.get("onrt").length, abs=1e-3)
    assert sc.load("imazu06").with_kind("onrt").spec.vessels[0].mission.goal[0] > 200 * vessels.get("onrt").length
