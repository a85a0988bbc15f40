"""The plan made once and looked up by key: the plan file, the lookups that replace walks over the
sweep, and the single homes of the facts the plan derives (variant options, error columns, the
grid's rule for h, the reading of the noisy flag)."""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from pictune.grid import GridError, cell_count
from pictune.params import LIMITS, PIC
from pictune.study import planfile, resources
from pictune.study.analysis import noisy_flags
from pictune.study.configfile import load
from pictune.study.errors import ConfigError
from pictune.study.guard import snakemake_study
from pictune.study.headline import _counts
from pictune.study.plan import plan
from pictune.study.schema import load_schema, validate
from pictune.study.variants import VARIANT_OPTIONS

ROOT = Path(__file__).resolve().parents[1]


def _config(name="test.yaml") -> dict:
    return validate(load(ROOT / "config" / name), root=ROOT)


@pytest.fixture(scope="module")
def default():
    config = _config("config.yaml")
    return config, plan(copy.deepcopy(config), root=ROOT)


def test_plan_file_gives_back_the_plan(tmp_path, default):
    """Written and read back, every scene's settings, batches, bisection jobs and pairs are the
    plan's; a batch is read only when it is looked up."""
    config, plans = default
    path = planfile.write(plans, config, tmp_path / "plan.sqlite")
    back = planfile.read(path)
    assert list(back) == list(plans)
    for name, p in plans.items():
        q = back[name]
        assert isinstance(q.batches, planfile.StoredBatches) and list(q.batches) == list(p.batches)
        assert {b: q.batches[b] for b in q.batches} == dict(p.batches)
        for field in ("boundary_pairs", "boundary_batches", "extras", "variants", "snapshots", "reference", "limits"):
            assert getattr(q, field) == getattr(p, field), (name, field)
        assert q.point_count == len(p.points) and q.error_columns == p.error_columns
        assert q.fingerprint() == p.fingerprint()
    with pytest.raises(KeyError):
        back[next(iter(back))].batches["no-such-batch"]


def test_plan_file_is_found_only_for_its_config(tmp_path, default, monkeypatch):
    """A job takes the plan file the workflow names only if it is of the job's own config."""
    config, plans = default
    path = planfile.write(plans, config, tmp_path / "plan.sqlite")
    monkeypatch.setenv(planfile.ENV, str(path))
    assert planfile.of(config) == path
    other = copy.deepcopy(config)
    other["batch_seconds"] = config["batch_seconds"] + 1
    assert planfile.of(other) is None
    monkeypatch.setenv(planfile.ENV, str(tmp_path / "gone.sqlite"))
    assert planfile.of(config) is None
    # named by the config and the planning code: another config, another file
    assert planfile.path_for(config) != planfile.path_for(other)


class _NoWalk(Mapping):
    """Batches that may be looked up by id but not walked: the plan's questions must be lookups."""

    def __init__(self, batches):
        self._b = dict(batches)

    def __getitem__(self, key):
        return self._b[key]

    def __iter__(self):
        raise AssertionError("the sweep was walked")

    def __len__(self):
        return len(self._b)


def test_resources_and_bisections_are_lookups(default):
    """What a rule asks of the plan (a batch's and a bisection job's resources, a bisection's
    options) reads only the entries it names: no walk over every point."""
    _, plans = default
    for p in plans.values():
        expected = {b: resources.batch(p, b) for b in p.batches}
        jobs = {j: resources.boundary_batch(p, j) for j in p.boundary_batches}
        walked = copy.copy(p)
        walked.batches = _NoWalk(p.batches)
        assert {b: resources.batch(walked, b) for b in p.batches} == expected
        assert {j: resources.boundary_batch(walked, j) for j in p.boundary_batches} == jobs
        assert resources.table(walked) == resources.table(p)
        for variant in p.variants:
            assert walked.extra_of(variant) == next(q.extra for q in p.points if q.variant == variant)


def test_variant_options_come_from_the_solver():
    """The options a variant or a sweep's pic: may set: every PIC parameter but the sweep's axes
    and the limits, here and in the completed schema alike."""
    assert set(VARIANT_OPTIONS) == set(PIC) - {"h", "tau", "courant", "ppc"} - set(LIMITS)
    schema = load_schema(ROOT)
    assert list(schema["properties"]["variants"]["additionalProperties"]["properties"]) == list(VARIANT_OPTIONS)
    scene = schema["$defs"]["scene"]["properties"]
    assert list(scene["sweep"]["properties"]["pic"]["properties"]) == list(VARIANT_OPTIONS)


@pytest.mark.parametrize("length, h, cells", [(1.0, 0.005, 200), (1.0, 1 / 30, 30), (2.0, 0.1, 20), (1.0, 1.0, 1)])
def test_cell_count_of_a_dividing_h(length, h, cells):
    assert cell_count(length, h) == cells


@pytest.mark.parametrize("h", [0.3, 0.0, -0.1, 2.0, float("nan"), 0.0051])
def test_cell_count_refuses_an_h_that_does_not_divide(h):
    with pytest.raises(GridError, match="does not divide the domain length"):
        cell_count(1.0, h)


def test_plan_refuses_an_h_that_does_not_divide():
    """The plan's check is the grid's (pictune.grid.cell_count), named by its config key."""
    config = _config()
    name = next(iter(config["scenes"]))
    config["scenes"][name]["sweep"]["h"] = [0.3]
    with pytest.raises(ConfigError, match=rf"scenes\.{name}\.sweep\.h.*0\.3"):
        plan(config, root=ROOT)


def test_a_missing_noisy_flag_counts_as_noisy_everywhere():
    """A run whose noise could not be measured (the flag is empty in the CSV) is never counted as
    clean: the summary's agreement and the front page's counts read the flag the same way."""
    csv = "status,noisy\nok,True\nok,False\nok,\nunstable,\n"
    from io import StringIO

    m = pd.read_csv(StringIO(csv))
    assert list(noisy_flags(m)) == [True, False, True, True]
    assert _counts(m) == "4 PIC runs: 3 ok (2 noisy), 1 unstable"
    assert not noisy_flags(m.drop(columns="noisy")).any()  # a scene that does not measure noise


def test_the_guard_reads_every_configfile(tmp_path):
    """The guard reads Snakemake's arguments as Snakemake does: each --configfile (several files
    after one flag, the flag repeated, or --configfile=...) merged in order, and -d."""
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    a.write_text(yaml.safe_dump({"batch_seconds": 3, "limits": {"max_steps": 10}}))
    b.write_text(yaml.safe_dump({"batch_seconds": 5, "limits": {"max_wall_seconds": 7}}))
    for args in (
        ["--configfile", str(a), str(b), "-c2"],
        ["--configfile", str(a), "--configfile", str(b)],
        ["all", f"--configfile={a}", "-c", "2", "--configfiles", str(b)],
    ):
        config, folder = snakemake_study(args)
        assert config == {"batch_seconds": 5, "limits": {"max_steps": 10, "max_wall_seconds": 7}}, args
        assert folder == Path(".")
    assert snakemake_study(["-d", str(tmp_path)])[1] == tmp_path


def test_set_resources_is_read_through_snakemakes_settings():
    """--set-resources as Snakemake 9 parses and stores it is read; any other shape of its private
    settings is an error, not a silent fallback to the plan's figures."""
    from types import SimpleNamespace

    from snakemake.cli import parse_set_resources
    from snakemake.settings.types import ResourceSettings

    from pictune.study.snakemake_api import SnakemakeAPIError, given_resource

    settings = ResourceSettings(overwrite_resources=parse_set_resources(["sweep_batch:runtime=120"]))
    workflow = SimpleNamespace(resource_settings=settings)
    assert given_resource(workflow, "sweep_batch", "runtime") == 120
    assert given_resource(workflow, "sweep_batch", "mem_mb") is None
    assert given_resource(SimpleNamespace(resource_settings=ResourceSettings()), "sweep_batch", "runtime") is None
    with pytest.raises(SnakemakeAPIError, match="overwrite_resources"):
        given_resource(SimpleNamespace(resource_settings=SimpleNamespace()), "sweep_batch", "runtime")
    odd = SimpleNamespace(resource_settings=SimpleNamespace(overwrite_resources={"sweep_batch": {"runtime": "2h"}}))
    with pytest.raises(SnakemakeAPIError, match="give a number"):
        given_resource(odd, "sweep_batch", "runtime")


def test_each_rule_hashes_the_job_its_script_calls():
    """A rule's code trigger (code("<job>")) names the pictune.study.jobs function its script calls."""
    called = {}
    for script in (ROOT / "workflow" / "scripts").glob("*.py"):
        (call,) = re.findall(r"^jobs\.(\w+)\(snakemake\)", script.read_text(), re.M)
        called[script.name] = call
    checked = 0
    for smk in (ROOT / "workflow" / "rules").glob("*.smk"):
        for block in re.split(r"\n\s*rule\b", "\n" + smk.read_text())[1:]:
            script = re.search(r'"\.\./scripts/(\w+\.py)"', block)
            code = re.search(r'code=code\("(\w+)"\)', block)
            if script:
                assert code and code.group(1) == called[script.group(1)], block[:200]
                checked += 1
    assert checked == len(called)


def test_summary_html_is_rendered_by_docutils():
    """The summary's blocks as Markdown (tables by pandas) and as HTML (docutils), markup
    characters of the text kept as text."""
    from pictune.study.analysis import _markdown, _table, summary_html

    table = _table(pd.DataFrame({"variant": ["pic", "blend"], "h": [0.005, np.nan], "fails": ["a | b", "x_*"]}))
    blocks = ["# Scene s", "", "**Bold.** max(c + |v|) and tau_max_", "", "## Part", "", table]
    md = _markdown(blocks)
    assert "| pic " in md and r"a \| b" in md and "0.005" in md
    html = summary_html(blocks)
    assert "<h2>Scene s</h2>" in html and "<h3>Part</h3>" in html and "<strong>Bold.</strong>" in html
    assert "max(c + |v|) and tau_max_" in html and "a | b" in html and "x_*" in html
    assert html.count("<tr>") == 3 and "System Message" not in html
