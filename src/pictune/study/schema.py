"""The study config's JSON schema, completed from the package's tables, and validation with it.

``workflow/schemas/config.schema.yaml`` documents every key. Facts that have a home in the package
are not written there a second time; :func:`complete` fills them in when the schema is loaded:

- the list of problems and of metrics (:mod:`pictune.problems`), and of a scene's grids
  (:data:`pictune.params.PIC`'s ``grid``),
- the run limits' defaults and ranges (:data:`pictune.params.LIMITS`),
- the defaults and ranges of the Lagrangian reference's options (:data:`pictune.params.LAGRANGIAN`)
  and the names and ranges of the PIC options a variant or a sweep's ``pic:`` may set
  (:data:`pictune.study.variants.VARIANT_OPTIONS`, from :data:`pictune.params.PIC`).

:func:`validate` checks a config against the completed schema and fills in the defaults; an error
names the key, the value and what is valid.
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path

import yaml

from .. import params
from ..problems import METRICS, PROBLEMS
from .errors import ConfigError
from .variants import VARIANT_OPTIONS

SCHEMA_FILE = Path("workflow") / "schemas" / "config.schema.yaml"


def _param_schema(p: params.Param) -> dict:
    """JSON schema of one solver parameter (its default, kind, range or choices, description)."""
    out: dict = {"description": p.description}
    if p.choices:
        out.update(type="string", enum=list(p.choices))
    else:
        out["type"] = "integer" if p.kind is int else "number"
        if p.minimum is not None:
            out["exclusiveMinimum" if p.exclusive_minimum else "minimum"] = p.minimum
        if p.maximum is not None:
            out["maximum"] = p.maximum
    if p.default is not params.REQUIRED:
        out["default"] = p.default
    return out


def complete(schema: dict) -> dict:
    """A copy of ``schema`` with the package's facts filled in (see the module docstring)."""
    s = copy.deepcopy(schema)
    scene = s["$defs"]["scene"]["properties"]
    scene["problem"]["enum"] = list(PROBLEMS)
    scene["grid"]["enum"] = list(params.PIC["grid"].choices)
    scene["metrics"]["items"]["enum"] = list(METRICS)
    s["properties"]["limits"]["properties"] = {k: _param_schema(p) for k, p in params.LIMITS.items()}
    ref = scene["reference"]["properties"]
    for name, p in params.LAGRANGIAN.items():
        if name not in params.LIMITS:
            ref[name] = {**_param_schema(p), **ref.get(name, {})}  # the study's own default (cells) wins
    # No defaults here: a sweep's fixed options are only those it names (the solver fills the rest).
    options = {k: {n: v for n, v in _param_schema(params.PIC[k]).items() if n != "default"} for k in VARIANT_OPTIONS}
    scene["sweep"]["properties"]["pic"].update(properties=options, additionalProperties=False)
    s["properties"]["variants"]["additionalProperties"].update(properties=options, additionalProperties=False)
    return s


@functools.lru_cache(maxsize=4)
def _load(path: str) -> dict:
    with open(path) as fh:
        return complete(yaml.safe_load(fh))


def load_schema(root=".") -> dict:
    """The completed schema of the project at ``root``."""
    return _load(str((Path(root) / SCHEMA_FILE).resolve()))


def _validator(schema):
    from jsonschema import Draft202012Validator, validators

    def set_defaults(validator, properties, instance, sch):
        if isinstance(instance, dict):
            for key, sub in properties.items():
                if "default" in sub:
                    instance.setdefault(key, copy.deepcopy(sub["default"]))
        yield from Draft202012Validator.VALIDATORS["properties"](validator, properties, instance, sch)

    return validators.extend(Draft202012Validator, {"properties": set_defaults})(schema)


def _key(path) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def validate(config: dict, root=".") -> dict:
    """Check ``config`` against the completed schema and fill in the defaults (in place).

    Raises :class:`ConfigError` naming the key, the value and what is valid.
    """
    schema = load_schema(root)
    # A scene without a reference gets its problem's (the registry's): the exact solution where
    # there is one, else a Lagrangian run; the schema then fills in that reference's defaults.
    for sc in (config.get("scenes") or {}).values() if isinstance(config.get("scenes"), dict) else ():
        if isinstance(sc, dict) and "reference" not in sc and sc.get("problem") in PROBLEMS:
            sc["reference"] = {"method": PROBLEMS[sc["problem"]].default_reference}
    errors = sorted(_validator(schema).iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        e = min(errors, key=lambda e: -len(e.absolute_path))  # the most specific error
        valid = e.schema.get("description", "").strip()
        raise ConfigError(f"config key '{_key(e.absolute_path)}': {e.message}" + (f" ({valid})" if valid else ""))
    return config


__all__ = ["complete", "load_schema", "validate", "SCHEMA_FILE"]
