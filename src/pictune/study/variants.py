"""The PIC variants of a study: which options a variant (or a sweep's ``pic:``) may set, and the
check of the options it sets and of how they combine with a sweep's.

The options come from :data:`pictune.params.PIC`: every PIC parameter but the sweep's axes (h,
tau, the adaptive step's Courant number, ppc) and the run limits (the study's ``limits:``). So a
PIC option the solver gains is a variant option at once, here, in the schema
(:func:`pictune.study.schema.complete`) and in the checks.
"""

from __future__ import annotations

import re

from ..params import LIMITS, PIC, ParameterError, resolve
from .errors import ConfigError, invalid

NAME = re.compile(r"^[A-Za-z0-9_-]+$")
SWEEP_AXES = ("h", "tau", "courant", "ppc")
VARIANT_OPTIONS = tuple(k for k in PIC if k not in SWEEP_AXES and k not in LIMITS)


def check_option(key: str, name: str, value):
    """``value`` of PIC option ``name`` as the solver takes it; ``key`` names where it was given."""
    if name not in VARIANT_OPTIONS:
        raise invalid(key, name, f"a PIC option: {', '.join(VARIANT_OPTIONS)}")
    if name == "grid":
        raise invalid(
            f"{key}.grid", value, "not set here: the grid is a scene's key (scenes.<scene>.grid), for all its variants"
        )
    if name == "threads":  # a sweep's parallelism is its points side by side, one core each
        raise invalid(
            f"{key}.threads",
            value,
            "not set in a study: each run of a sweep takes one core (the jobs run side by side); "
            "threads is for a single large run (pictune run --threads)",
        )
    try:
        return PIC[name].check(value)
    except ParameterError as exc:
        raise ConfigError(f"config key '{key}.{name}': {exc}") from None


def resolves(options: dict) -> None:
    """Check that ``options`` combine (as a run would resolve them); raises ParameterError."""
    step = {"courant": 1.0} if options.get("timestep") == "adaptive" else {"tau": 1.0}
    resolve("pic", {"h": 1.0, "ppc": 1, **step, **options})


def check_variants(given: dict) -> dict:
    """The study's variants, {name: sorted (key, value) options}, checked; 'pic' (the paper's
    method, no options) is always one of them unless the config defines it otherwise."""
    out = {"pic": ()}
    for name, opts in given.items():
        key = f"variants.{name}"
        if not NAME.match(str(name)):
            raise invalid(key, name, "a variant name of letters, digits, '_' and '-' (it becomes part of file names)")
        checked = {k: check_option(key, k, v) for k, v in dict(opts or {}).items()}
        try:
            resolves(checked)
        except ParameterError as exc:
            raise ConfigError(f"config key '{key}.{exc.key}': {exc}") from None
        out[name] = tuple(sorted(checked.items()))
    return out


def sweep_options(key: str, fixed: dict, variant: str, options: tuple) -> tuple:
    """The options of ``variant``'s points in a sweep whose ``pic:`` is ``fixed`` (checked): both
    together, refused where they set one option differently or do not combine."""
    clash = [k for k, v in options if k in fixed and fixed[k] != v]
    if clash:
        raise invalid(f"{key}.pic", clash[0], f"not also set, differently, by variant {variant!r}")
    opts = tuple(sorted({**fixed, **dict(options)}.items()))
    try:
        resolves(dict(opts))
    except ParameterError as exc:
        raise ConfigError(f"config key '{key}' with variant {variant!r}: {exc}") from None
    return opts


__all__ = ["NAME", "SWEEP_AXES", "VARIANT_OPTIONS", "check_option", "check_variants", "sweep_options"]
