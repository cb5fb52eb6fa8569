"""The repository's own papers: the license pyproject names, a citation of shipsim and of the
paper it rebuilds, a changelog."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).parents[1]


def test_the_license_file_is_the_full_apache_2_text_pyproject_names():
    assert tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["license"] == {"text": "Apache-2.0"}
    text = (ROOT / "LICENSE").read_text()
    assert text.lstrip().startswith("Apache License") and "Version 2.0, January 2004" in text
    sections = re.findall(r"^\s+(\d)\. [A-Z][a-z]+", text, flags=re.M)
    assert sections == [str(i) for i in range(1, 10)]  # definitions .. accepting warranty
    assert "END OF TERMS AND CONDITIONS" in text


def test_the_citation_names_shipsim_and_the_paper_it_rebuilds():
    text = (ROOT / "CITATION.cff").read_text()
    assert text.startswith("cff-version: 1.2.0")
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert f"version: {version}" in text
    assert "Development of Autonomous Navigation System Using Simulation Based on Unity-ROS" in text
    for name in ("Kim", "Bang", "Seo", "Youn"):
        assert f"family-names: {name}" in text


def test_the_changelog_has_an_unreleased_section_and_the_current_version():
    text = (ROOT / "CHANGELOG.md").read_text()
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert "## [Unreleased]" in text and f"## [{version}]" in text
