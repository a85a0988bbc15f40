"""Reading a study config file."""

from __future__ import annotations

import yaml


def load(path) -> dict:
    """Read a YAML config with the safe loader (nothing in it is evaluated as code)."""
    with open(path) as fh:
        return yaml.safe_load(fh) or {}


def merge(base: dict, given: dict) -> dict:
    """``base`` updated by ``given`` key by key, nested mappings merged (as Snakemake merges its
    ``--configfile`` s, in order); ``base`` is changed in place and returned."""
    for key, value in given.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            merge(base[key], value)
        else:
            base[key] = value
    return base


def study_config(config: dict, default) -> dict:
    """The study a config gives (in place): itself when it has ``scenes``, else the ``default``
    study file with the config's keys on top (keys given alone on the command line apply to the
    default study; a study given replaces it whole)."""
    if "scenes" not in config:
        given = dict(config)
        config.update(load(default))
        config.update(given)
    return config


__all__ = ["load", "merge", "study_config"]
