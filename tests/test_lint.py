"""Developer habits, checked with the tests: ruff (lint and format), snakefmt on the Snakemake files,
Snakemake's linter through workflow/lint.py (which accepts the lints it names, each with its
reason), and `make lint`, which runs them all. Each check is also run where it must fail."""

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
SNAKEFILES = [ROOT / "Snakefile", *sorted((ROOT / "workflow" / "rules").glob("*.smk"))]

spec = importlib.util.spec_from_file_location("workflow_lint", ROOT / "workflow" / "lint.py")
lint = importlib.util.module_from_spec(spec)
spec.loader.exec_module(lint)

# A rule with two real lints (an output by index in a shell command, no log directive).
REAL_LINT = '\n\nrule extra:\n    output:\n        "x.txt",\n    shell:\n        "echo {output[0]} > x.txt"\n'


def _run(*cmd, cwd=ROOT):
    return subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=600)


@pytest.fixture
def workflow_copy(tmp_path):
    """The Snakefile and workflow/ (with pyproject.toml, the Makefile and the configs) in a temporary
    folder, to break without touching the tree."""
    for name in ("Snakefile", "Makefile", "pyproject.toml"):
        shutil.copy(ROOT / name, tmp_path / name)
    for name in ("workflow", "config"):
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def test_ruff_finds_nothing():
    out = _run(BIN / "ruff", "check", ".")
    assert out.returncode == 0, out.stdout[-3000:]


def test_code_is_formatted():
    out = _run(BIN / "ruff", "format", "--check", ".")
    assert out.returncode == 0, out.stdout[-3000:]


def test_snakemake_files_are_formatted():
    out = _run(BIN / "snakefmt", "--check", *SNAKEFILES)
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]


def test_snakefmt_finds_an_unformatted_rule(workflow_copy):
    rules = workflow_copy / "workflow" / "rules" / "reference.smk"
    rules.write_text(rules.read_text().replace("    output:\n", "    output :\n", 1))
    out = _run(BIN / "snakefmt", "--check", rules, cwd=workflow_copy)
    assert out.returncode == 1, out.stdout + out.stderr


def test_snakemake_lint_is_clean():
    """Exit 0: no lint but the accepted ones (their reasons are in workflow/lint.py)."""
    out = _run(sys.executable, ROOT / "workflow" / "lint.py", "--configfile", ROOT / "config" / "test.yaml")
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]


def test_a_snakefile_that_does_not_parse_fails_the_lint(workflow_copy):
    with open(workflow_copy / "workflow" / "rules" / "sweep.smk", "a") as fh:
        fh.write("\nrule broken:\n    input: [\n")
    out = _run(sys.executable, workflow_copy / "workflow" / "lint.py", "-s", workflow_copy / "Snakefile")
    assert out.returncode == 1, out.stdout
    assert "does not load" in out.stdout and "SyntaxError" in out.stdout + out.stderr


def test_a_real_lint_fails_the_lint(workflow_copy):
    with open(workflow_copy / "workflow" / "rules" / "sweep.smk", "a") as fh:
        fh.write(REAL_LINT)
    out = _run(sys.executable, workflow_copy / "workflow" / "lint.py", "-s", workflow_copy / "Snakefile")
    assert out.returncode == 1, out.stdout
    assert "LINT: rule extra" in out.stdout and "No log directive defined" in out.stdout


def test_mixed_rules_and_functions_is_accepted_only_without_rules(tmp_path):
    """Snakemake's text search also matches "rule ...:" in a docstring; a file that really defines
    a rule beside a function is not accepted."""
    title = "Mixed rules and functions in same snakefile."
    only_functions = tmp_path / "common.smk"
    only_functions.write_text('def f(w):\n    """Input of the rule whose batch: a path."""\n    return "x"\n')
    both = tmp_path / "both.smk"
    both.write_text('def f(w):\n    return "x"\n\n\nrule a:\n    output:\n        "y",\n')
    assert lint.ACCEPTED[title](f"snakefile {only_functions}")
    assert lint.ACCEPTED[title](f"snakefile {both}") is None


def test_the_verdict_reads_the_return_code_and_the_text():
    accepted = "Lints for rule a (line 1, x.smk):\n    * Specify a conda environment or container for each rule.:\n"
    assert lint.judge(0, "") == (True, [])
    assert lint.judge(1, accepted)[0]
    assert not lint.judge(1, "")[0]  # a failure with no lint: the workflow did not load
    assert not lint.judge(1, accepted + "Traceback (most recent call last):\n")[0]
    assert not lint.judge(1, accepted.replace("Specify a conda environment or container", "Another thing"))[0]


def test_make_lint_passes_here_and_fails_on_a_broken_snakefile(workflow_copy):
    """`make lint` on this tree exits 0; on a copy whose Snakefile does not parse, non-zero. (-o: the
    set-up stamp counts as made, so make does not reinstall the venv; BIN: this venv's tools.)"""
    make = ["make", "--no-print-directory", "-o", ".venv/.installed", f"BIN={BIN}", "lint"]
    out = _run(*make)
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]
    with open(workflow_copy / "Snakefile", "a") as fh:
        fh.write("\nrule broken:\n    input: [\n")
    out = _run(*make, cwd=workflow_copy)
    assert out.returncode != 0, out.stdout[-3000:]
