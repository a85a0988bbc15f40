"""CF conventions for the netCDF files pictune writes: the run files (:mod:`pictune.results`) and the
metrics cube (:mod:`pictune.study.cube`).

The problems are posed without physical units (:mod:`pictune.scenes`: a domain of length 1, an
ambient density of 1, temperature in units of pressure per density): CF's ``units`` of such a
quantity is ``"1"``. The quantity's dimension in the scene's unit system (``"length / time"``,
``"mass / length^3"``) is kept beside it in the attribute ``scene_units``, so a reader still knows
what a number measures. Quantities in real units keep them (``wall_seconds``: ``"s"``). String
variables (verdicts, reasons, file names) have no ``units``.

No ``standard_name`` is set: CF's standard names for these quantities (``time``, ``air_density``,
...) carry canonical SI units (``time`` also a reference epoch) that a nondimensional value does
not have. tests/test_cf.py runs the IOOS compliance checker's CF suite on both kinds of file.
"""

from __future__ import annotations

# The newest CF version that compliance-checker 6.1.0 (requirements.lock) checks (1.6 to 1.11); 1.9
# is the first to allow the netCDF-4 type int64 that the cube's counts (steps, particles) have.
CONVENTIONS = "CF-1.11"

# Units that UDUNITS parses as they stand: real units, and the dimensionless "1".
_REAL = {"1", "s"}


def attrs(scene_units: str, long_name: str) -> dict:
    """The CF attributes of a variable whose unit is ``scene_units`` in the scene's unit system (see
    the module docstring): ``units`` (``"1"`` for a scene unit), ``long_name`` and, for a scene unit,
    ``scene_units``. An empty ``scene_units`` (a string variable) gives no ``units``."""
    if not scene_units:
        return {"long_name": long_name}
    if scene_units in _REAL:
        return {"units": scene_units, "long_name": long_name}
    return {"units": "1", "scene_units": scene_units, "long_name": long_name}


def coordinate_encoding(ds) -> dict:
    """netCDF encoding that writes no ``_FillValue`` on the float coordinate variables (CF 2.5.1: a
    coordinate variable has no missing values; xarray adds a NaN fill value to floats by default)."""
    return {name: {"_FillValue": None} for name, v in ds.coords.items() if v.dtype.kind == "f"}


__all__ = ["CONVENTIONS", "attrs", "coordinate_encoding"]
