"""The docs against the tree: docs/verification.md's table lists every test file, every test the docs
name exists, and every figure under docs/img/ is written by `make docs-figures` from a study's
results (none is kept by hand)."""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_the_verification_table_lists_every_test_file():
    text = (ROOT / "docs" / "verification.md").read_text()
    listed = set(re.findall(r"`(tests/(?:cluster/)?test_\w+\.py)`", text))
    files = {str(p.relative_to(ROOT)) for p in [*ROOT.glob("tests/test_*.py"), *ROOT.glob("tests/cluster/test_*.py")]}
    assert files - listed == set(), "test files docs/verification.md does not list"
    assert listed - files == set(), "files docs/verification.md lists that do not exist"


def test_every_test_the_docs_name_exists():
    named = {m for doc in DOCS for m in re.findall(r"(tests/[\w/]+\.py)::(\w+)", doc.read_text())}
    missing = [f"{f}::{t}" for f, t in named if not re.search(rf"^def {t}\(", (ROOT / f).read_text(), re.M)]
    assert not missing


def test_every_docs_figure_is_written_by_make_docs_figures():
    """`make -n docs-figures` (the set-up stamp counted as made) writes each image under docs/img/
    with a command of its own, from a study's output under reports/."""
    out = subprocess.run(
        ["make", "-n", "--no-print-directory", "-o", ".venv/.installed", "docs-figures"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    images = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs" / "img").iterdir())
    assert images
    for image in images:
        writers = [line for line in out.stdout.splitlines() if line.split()[-1:] == [image]]
        assert writers, f"no command of make docs-figures writes {image}"
        assert all(re.search(r"\breports/\S+", line) for line in writers), writers
    # the study outputs it copies are made first, by Snakemake, for the study it names
    first = out.stdout.splitlines()[0]
    assert "snakemake" in first and "--configfile config/paper.yaml" in first, first


def test_every_docs_image_is_shown_somewhere():
    shown = {m for doc in DOCS for m in re.findall(r"\]\(((?:docs/)?img/[\w.-]+)\)", doc.read_text())}
    shown = {m if m.startswith("docs/") else f"docs/{m}" for m in shown}
    images = {p.relative_to(ROOT).as_posix() for p in (ROOT / "docs" / "img").iterdir()}
    assert images <= shown and shown <= images
