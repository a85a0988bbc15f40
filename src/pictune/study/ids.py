"""Ids and rerun keys: names that change exactly when what they name changes."""

from __future__ import annotations

import hashlib
import json


def exact_id(readable: str, *values) -> str:
    """``readable`` plus a hash of the exact ``values``: two different values never share an id,
    however they print (floats are hashed by ``repr``, which round-trips exactly)."""
    blob = json.dumps(values, sort_keys=True, default=repr)
    return f"{readable}-{hashlib.sha256(blob.encode()).hexdigest()[:10]}"


def short(v) -> str:
    """A value as it appears in an id's readable part: floats to 4 significant digits."""
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def job_key(*parts) -> str:
    """A short hash of a job's inputs that are not files (for Snakemake's params rerun trigger)."""
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:16]


__all__ = ["exact_id", "short", "job_key"]
