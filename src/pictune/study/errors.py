"""The error of an invalid study config, and how its message names the key."""

from __future__ import annotations


class ConfigError(ValueError):
    """An invalid study configuration; the message names the key, the value and what is valid."""


def invalid(key, value, valid) -> ConfigError:
    """The error for config key ``key`` holding ``value``; ``valid`` says what would be."""
    return ConfigError(f"config key '{key}': value {value!r} is invalid; valid: {valid}")


__all__ = ["ConfigError", "invalid"]
