"""What the workflow reads of Snakemake beyond its public API, in one place, failing loudly when
Snakemake changes it.

``--set-resources RULE:RESOURCE=VALUE`` is visible to a Snakefile only through
``workflow.resource_settings.overwrite_resources`` (Snakemake's settings object, not a documented
API). A sweep batch's params carry its runtime and memory so that a rerun with more of either
reruns it (Snakemake does not compare resources); were that attribute renamed or its values
changed type, those params would silently keep the plan's figures and ``--set-resources`` would
no longer rerun a batch. So anything but the shape read here is an error naming the Snakemake
version.
"""

from __future__ import annotations

from collections.abc import Mapping


class SnakemakeAPIError(RuntimeError):
    """Snakemake no longer has the (private) shape this workflow reads."""


def _version() -> str:
    try:
        from snakemake import __version__
    except ImportError:
        return "unknown"
    return __version__


def given_resource(workflow, rule: str, resource: str) -> float | int | None:
    """The value of ``resource`` given for ``rule`` by ``--set-resources`` (None when not given).

    Raises :class:`SnakemakeAPIError` when ``workflow`` does not hold the settings where Snakemake 9
    keeps them, or holds a value that is not a number (an expression, a string)."""
    settings = getattr(workflow, "resource_settings", None)
    given = getattr(settings, "overwrite_resources", None)
    if not isinstance(given, Mapping):
        raise SnakemakeAPIError(
            f"Snakemake {_version()} has no workflow.resource_settings.overwrite_resources mapping (found "
            f"{type(given).__name__}): --set-resources can no longer be read, so a rerun with more "
            "resources would not rerun its batches; update pictune.study.snakemake_api for this Snakemake"
        )
    value = (given.get(rule) or {}).get(resource)
    value = getattr(value, "value", value)  # a snakemake.resources.Resource, or a plain number
    if value is None or (isinstance(value, (int, float)) and not isinstance(value, bool)):
        return value
    raise SnakemakeAPIError(
        f"--set-resources {rule}:{resource} gave {value!r} ({type(value).__name__}) under Snakemake {_version()}; "
        "give a number (minutes for runtime, MB for mem_mb)"
    )


__all__ = ["SnakemakeAPIError", "given_resource"]
