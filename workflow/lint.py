"""Snakemake's linter with the project's accepted lints: `make lint` and tests/test_lint.py run it.

    python workflow/lint.py [-s SNAKEFILE] [-d WORKDIR] [--configfile CONFIG]

Runs ``snakemake --lint`` and exits 0 when it finds nothing, or only the lints accepted below, each
with its reason; otherwise 1, printing Snakemake's output. A Snakefile that does not parse (or any
other failure of Snakemake: no lint is printed then, or text outside the lints) fails too, since
``snakemake --lint`` exits non-zero both for a lint and for an error. (``--lint json`` would be
easier to read, but Snakemake 9.27's command line ignores the ``json`` and prints text.)
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# A rule or checkpoint defined at the start of a line of a Snakemake file.
RULE = re.compile(r"^\s*(rule|checkpoint)\s+\w+\s*:", re.M)


def _no_software_definition(item: str) -> str | None:
    # Snakemake recommends a conda environment or container per rule. This project deploys its
    # software as one pinned virtual environment (requirements.lock, installed by `make`), the same
    # on every machine that runs a job, including a cluster's nodes (README, "On a SLURM cluster").
    return "the software is the pinned virtual environment of requirements.lock"


def _mixed_rules_and_functions(item: str) -> str | None:
    # Snakemake's check is a text search for "rule ...:" and "def ...:" anywhere in a file (a
    # docstring or a comment that reads "the rule whose ...: ..." counts). Accepted only where the
    # file defines no rule: then it is that false match; a file with rules and functions fails.
    path = Path(item.removeprefix("snakefile ").strip())
    if path.is_file() and not RULE.search(path.read_text()):
        return f"{path.name} defines functions only; the lint's text search matched words in a docstring or comment"
    return None


ACCEPTED = {
    "Specify a conda environment or container for each rule.": _no_software_definition,
    "Mixed rules and functions in same snakefile.": _mixed_rules_and_functions,
}

_HEADER = re.compile(r"^Lints for (.+?):$")
_TITLE = re.compile(r"^    \* (.+?):$")


def parse(text: str) -> tuple[list[tuple[str, str]], list[str]]:
    """(item, title) of every lint in ``snakemake --lint``'s output, and the lines that belong to no
    lint (an error, a traceback, a warning of the workflow itself)."""
    lints, other = [], []
    item = None
    for line in text.splitlines():
        header = _HEADER.match(line)
        if header:
            item = header.group(1)
            continue
        title = _TITLE.match(line)
        if title and item is not None:
            lints.append((item, title.group(1)))
        elif line.startswith("      ") and item is not None:
            continue  # a lint's body and its links
        elif line.strip():
            item = None
            other.append(line)
    return lints, other


def judge(returncode: int, text: str) -> tuple[bool, list[str]]:
    """Whether the linter's run is clean under :data:`ACCEPTED`, with one line per lint or problem."""
    if returncode == 0:
        return True, []
    lints, other = parse(text)
    report, clean = [], True
    if not lints:
        return False, ["snakemake --lint failed without a lint (the workflow does not load):", *other]
    if other := [line for line in other if not line.startswith("Congratulations")]:
        clean = False
        report += ["text outside any lint (an error?):", *other]
    accepted = {}
    for item, title in lints:
        reason = ACCEPTED[title](item) if title in ACCEPTED else None
        if reason is None:
            clean = False
            report.append(f"LINT: {item}: {title}")
        else:
            accepted.setdefault((title, reason), []).append(item)
    for (title, reason), items in accepted.items():
        report.append(f"accepted {len(items)}x: {title} ({reason})")
    return clean, report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-s", "--snakefile", default=str(ROOT / "Snakefile"))
    ap.add_argument("-d", "--directory", help="working folder (default: a fresh temporary one)")
    ap.add_argument("--configfile", default=str(ROOT / "config" / "test.yaml"))
    args = ap.parse_args(argv)
    snakemake = Path(sys.executable).parent / "snakemake"
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(snakemake), "--lint", "-s", args.snakefile, "-d", args.directory or tmp]
        out = subprocess.run([*cmd, "--configfile", args.configfile], capture_output=True, text=True, timeout=600)
    clean, report = judge(out.returncode, out.stdout + out.stderr)
    print("\n".join(report) or "snakemake --lint: no lint")
    if not clean:
        print(out.stdout + out.stderr, file=sys.stderr)
    return 0 if clean else 1


if __name__ == "__main__":
    sys.exit(main())
