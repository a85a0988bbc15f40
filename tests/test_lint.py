"""Developer habits, checked with the tests: ruff (lint and format) and Snakemake's linter."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

# Snakemake recommends a conda environment or container per rule. This project deploys its software
# as a pinned virtual environment (requirements.lock, installed by `make`), the same on every
# machine that runs a job; that is the one lint accepted.
ACCEPTED = {"Specify a conda environment or container for each rule."}


def _run(*cmd):
    return subprocess.run([str(c) for c in cmd], cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_ruff_finds_nothing():
    out = _run(BIN / "ruff", "check", ".")
    assert out.returncode == 0, out.stdout[-3000:]


def test_code_is_formatted():
    out = _run(BIN / "ruff", "format", "--check", ".")
    assert out.returncode == 0, out.stdout[-3000:]


def test_snakemake_lint_is_clean(tmp_path):
    out = _run(
        BIN / "snakemake",
        "--lint",
        "-s",
        ROOT / "Snakefile",
        "-d",
        tmp_path,
        "--configfile",
        ROOT / "config" / "test.yaml",
    )
    text = out.stdout + out.stderr
    titles = set(re.findall(r"^\s*\* (.+?):$", text, flags=re.M))
    assert titles <= ACCEPTED, text[-3000:]
