"""Key expressions: one module builds them all; ids can never widen a key."""

from __future__ import annotations

import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from shipsim.cli import key_table
from shipsim.common import keys


def test_keys_of_the_design_contract():
    assert keys.state("r1", "otter1") == "shipsim/r1/vessel/otter1/state"
    assert keys.cmd("r1", "v") == "shipsim/r1/vessel/v/cmd"
    assert keys.scan("r1", "v") == "shipsim/r1/vessel/v/scan"
    assert keys.guidance("r1", "v") == "shipsim/r1/vessel/v/guidance"
    assert keys.clearance("r1", "v") == "shipsim/r1/vessel/v/clearance"
    assert keys.geometry("r1") == "shipsim/r1/world/geometry"
    assert keys.mission("r1", "v") == "shipsim/r1/mission/v"
    assert keys.tick("r1") == "shipsim/r1/clock/tick"
    assert keys.done("r1", "lidar") == "shipsim/r1/clock/done/lidar"
    assert keys.health("r1", "lidar") == "shipsim/r1/svc/lidar/health"
    assert keys.any_vessel("r1", "state") == "shipsim/r1/vessel/*/state"
    assert keys.run_all("r1") == "shipsim/r1/**"


@pytest.mark.parametrize("bad", ["", "*", "**", "a/b", "a*", "$x", "a?b", "a b", "v1\n", "é", "x" * 65, None, 3])
def test_ids_that_could_widen_a_key_are_rejected(bad):
    with pytest.raises(keys.InvalidIdError):
        keys.state("r1", bad)
    with pytest.raises(keys.InvalidIdError):
        keys.tick(bad)


@given(st.text(max_size=70))
def test_an_accepted_id_is_exactly_one_plain_chunk(text):
    try:
        key = keys.state("run", text)
    except keys.InvalidIdError:
        assert not re.fullmatch(r"[A-Za-z0-9_-]{1,64}", text)
        return
    assert key.split("/")[3] == text and "*" not in key and key.count("/") == 4


def test_parsing_service_names_back_from_keys():
    assert keys.service_of_alive_key(keys.alive("r1", "lidar")) == "lidar"
    assert keys.service_of_done_key(keys.done("r1", "autonomy")) == "autonomy"
    assert keys.service_of_alive_key("shipsim/r1/vessel/v/state") is None
    assert keys.service_of_done_key("other/r1/clock/done/x") is None


def test_unknown_vessel_topic_is_refused():
    with pytest.raises(ValueError):
        keys.any_vessel("r1", "nope")


def test_the_sites_key_tables_are_generated_from_the_registry_and_list_every_key():
    """The site's key tables (the reference page and the one the concepts page has inserted) are
    generated from KEYS at build time, so they cannot drift; this checks the generator covers every key."""
    from helpers.docs_pages import pages

    gen = pages()
    concepts = gen.fill_generated((gen.ROOT / "docs" / "concepts" / "keys.md").read_text())
    for text in (gen.keys_page(), concepts):
        assert keys.markdown_table() in text
        for key, _ in key_table():
            assert f"`{key}`" in text, f"the site's key table lacks {key}"
    assert "<!-- generated:" not in concepts


def test_every_registry_entry_is_what_its_builder_builds():
    from shipsim.common import messages

    assert len({spec.builder for spec in keys.KEYS}) == len(keys.KEYS)
    for spec in keys.KEYS:
        ids = [{"vid": "v1", "svc": "s1"}[name] for name in ("vid", "svc") if f"{{{name}}}" in spec.pattern]
        assert getattr(keys, spec.builder)("r1", *ids) == spec.key("r1", vid="v1", svc="s1"), spec
        assert spec.message is None or issubclass(getattr(messages, spec.message), messages.Message), spec
    assert set(keys.VESSEL_TOPICS) == {s.pattern.split("/")[2] for s in keys.KEYS if s.pattern.startswith("vessel/")}


def test_shipsim_keys_prints_the_registry_filled_in():
    rows = keys.table("r7", "otter1", "lidar")
    assert len(rows) == len(keys.KEYS)
    assert ("shipsim/r7/vessel/otter1/cmd", "ActuatorCommand: autonomy (or a joystick, hardware) -> dynamics") in rows
    assert ("shipsim/r7/svc/lidar/alive", keys.KEYS[-1].description) in rows
    with pytest.raises(keys.InvalidIdError):
        keys.table("", None, None)  # an empty id is invalid, never "not given"


def test_a_concrete_key_is_found_in_the_registry():
    for spec in keys.KEYS:
        assert keys.spec_of(spec.key("r1", vid="v1", svc="s1")) is spec
    assert keys.spec_of("shipsim/r1/vessel/v1/state").message == "VesselState"
    for other in (
        "shipsim/r1/vessel/v1/nope",
        "shipsim/r*/world/geometry",
        "other/r1/clock/tick",
        "shipsim/r1/vessel/v*/state",
        "shipsim/r1/clock/tick/extra",
        "shipsim",
    ):
        assert keys.spec_of(other) is None, other
