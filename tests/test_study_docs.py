"""Sentences of docs/study.md and docs/verification.md against the files they describe: the figure
formats each config asks for, and what `make test` runs (said once, as the Makefile and
pyproject.toml have it)."""

import re
import tomllib
from pathlib import Path

import yaml

from pictune.study.configfile import load
from pictune.study.schema import validate

ROOT = Path(__file__).resolve().parents[1]


def test_study_md_gives_the_figure_formats_the_configs_ask_for():
    """The default study writes PNGs only; config/paper.yaml does not set figure_formats, so the
    schema's default applies to it, PNG and PDF (workflow/rules/common.smk declares a PDF only where
    the formats list it)."""
    text = re.sub(r"\s+", " ", (ROOT / "docs" / "study.md").read_text())
    m = re.search(
        r"`config/config.yaml`, the default study, sets `(\[[^`]*\])`; a config without the key, such as "
        r"`config/paper.yaml`, gets the schema's default `(\[[^`]*\])`",
        text,
    )
    assert m, "docs/study.md no longer says which figure formats the configs ask for"
    assert yaml.safe_load(m[1]) == load(ROOT / "config" / "config.yaml")["figure_formats"]
    paper = load(ROOT / "config" / "paper.yaml")
    assert "figure_formats" not in paper
    assert yaml.safe_load(m[2]) == validate(paper, root=ROOT)["figure_formats"]


def test_verification_md_says_once_what_make_test_runs_as_the_makefile_runs_it():
    """docs/verification.md's intro: `make test` runs pytest (with its options) on `tests/`, the slow tests
    included. Said once (the intro said it twice), and true of the Makefile's test recipe and of
    pytest's settings in pyproject.toml (no marker deselects the slow tests)."""
    text = re.sub(r"\s+", " ", (ROOT / "docs" / "verification.md").read_text())
    assert len(re.findall(r"`make test` runs", text)) == 1
    ((command, folder),) = re.findall(r"`make test` runs `([^`]*)` on `([^`]*)`", text)
    makefile = (ROOT / "Makefile").read_text()
    recipe = re.search(r"^test:[^\n]*\n\t([^\n]*)", makefile, re.M)[1]
    assert recipe.split(" -m ", 1)[1] == command
    pytest_options = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert pytest_options["testpaths"] == [folder.rstrip("/")]
    assert "the tests marked `slow` included" in text
    assert "slow" not in pytest_options.get("addopts", "") and "slow" not in recipe
