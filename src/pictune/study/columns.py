"""Units, long names and axis labels of the metrics table's columns, and which columns each metric
writes: one home for what each column is (the measured quantities themselves are defined in
:mod:`pictune.metrics` and docs/metrics.md).

Lengths, times and densities are in the scene's units (the paper's problem is dimensionless);
errors are relative (dimensionless, "1")."""

from __future__ import annotations

COLUMNS = {
    "variant": ("", "PIC variant (a named set of PIC options of the study's config)"),
    "h": ("length", "cell size"),
    "tau": ("time", "time step (nominal sigma h / c0 for an adaptive step)"),
    "sigma": ("1", "Courant number on the ambient sound speed c0 (on max(c + |v|) for an adaptive step)"),
    "ppc": ("1", "particles per cell at t = 0"),
    "status": ("", "verdict: ok, unstable (energy bound or a limit) or nonphysical"),
    "failure_time": ("time", "time of the failing step (empty for ok runs)"),
    "failure_reason": ("", "why the run stopped early"),
    "wall_seconds": ("s", "wall time of the solver"),
    "steps": ("1", "time steps taken"),
    "particles": ("1", "particles at t = 0"),
    "run_file": ("", "the run's result file, relative to the study folder"),
    "mass_err": ("1", "relative change of total mass over the run"),
    "energy_err": ("1", "relative change of total energy over the run"),
    "shock_radius": ("length", "shock radius at the end time"),
    "shock_radius_err": ("1", "largest relative error of the shock radius over the snapshots from shock_from"),
    "front_speed": ("length / time", "speed of the leading front, fitted over the snapshots"),
    "cavity_radius": ("length", "hot-cavity radius at the end time"),
    "central_density": ("mass / length^3", "mean density of the core at the end time"),
    "central_temperature": ("energy / mass", "mass-weighted temperature P / rho of the core at the end time"),
    "central_entropy": ("pressure / density^gamma", "entropy function P / rho^gamma of the core at the end time"),
    "density_jump": ("1", "peak density over ambient density at the end time"),
    "l1_density": ("1", "relative L1 error of the density profile at the end time"),
    "l1_velocity": ("1", "relative L1 error of the velocity profile at the end time"),
    "l1_pressure": ("1", "relative L1 error of the pressure profile at the end time"),
    "velocity_noise": ("1", "RMS grid-scale velocity noise inside the cavity, over the local sound speed"),
    "density_noise": ("1", "relative RMS grid-scale density noise inside the cavity"),
    "noisy": ("1", "1 if an ok run's noise is above the threshold (docs/metrics.md), else 0"),
}


def at_column(column: str, t: float) -> str:
    """The name of ``column`` measured at the earlier snapshot time t (``metric_options.also_at``):
    ``<column>_at_t<t>`` with the decimal point written p (``front_speed_err_at_t0p1``), so that the
    name is a CF variable name of the cube (letters, digits and underscores)."""
    return f"{column}_at_t{t:g}".replace(".", "p").replace("-", "m")


def _parse_at(name: str):
    """(column, t) of an :func:`at_column` name, or None."""
    base, sep, when = name.rpartition("_at_t")
    if not (sep and base):
        return None
    try:
        return base, float(when.replace("p", ".").replace("m", "-"))
    except ValueError:
        return None


def describe(name: str) -> tuple[str, str]:
    """(units, long_name) of a metrics-table column: the table above, a relative error ``X_err`` of
    a quantity X, either measured at an earlier time (:func:`at_column`), or a PIC option
    (pictune.params.PIC) that a variant sets."""
    at = _parse_at(name)
    if at is not None:
        units, long_name = describe(at[0])
        return units, f"{long_name.replace(' at the end time', '')}, measured on the run up to t = {at[1]:g}"
    if name in COLUMNS:
        return COLUMNS[name]
    if name.endswith("_err") and name[: -len("_err")] in COLUMNS:
        return "1", f"relative error of the {COLUMNS[name[: -len('_err')]][1]} against the reference"
    from ..params import PIC

    if name in PIC:
        return ("1" if PIC[name].kind in (int, float) else ""), f"PIC option {name}: {PIC[name].description}"
    return "", name


# The quantities each metric of the config writes (pictune.problems.METRICS), each with its relative
# error X_err, except the noise columns, which are errors as they stand: the run's grid-scale noise,
# relative and dimensionless, against references whose own is below 5e-5 (2000 zones and more;
# docs/metrics.md). 'profiles' writes l1_<field> for the fields its reference provides.
METRIC_QUANTITIES = {
    "shock_radius": ("shock_radius",),
    "front_speed": ("front_speed",),
    "cavity": ("cavity_radius", "central_density", "central_temperature", "central_entropy"),
    "density_jump": ("density_jump",),
}
NOISE_COLUMNS = ("velocity_noise", "density_noise")
# The quantities of "agreement in detail" (the paper's claim made a test): each within the tuning's
# `agreement` of the reference, the run not noisy (pictune.study.analysis.variants_table); with
# metric_options.also_at, also at each of those times.
AGREEMENT = tuple(f"{q}_err" for m in ("shock_radius", "front_speed", "cavity") for q in METRIC_QUANTITIES[m])


def metric_columns(metric: str, problem: str, reference_method: str) -> list:
    """The error columns that ``metric`` writes in a scene of ``problem`` judged against a
    reference of ``reference_method`` (each gets an accuracy map)."""
    if metric == "profiles":
        from ..problems import PROBLEMS

        return [f"l1_{f}" for f in PROBLEMS[problem].profile_fields(reference_method)]
    if metric == "noise":
        return list(NOISE_COLUMNS)
    return [f"{q}_err" for q in METRIC_QUANTITIES.get(metric, (metric,))]


def error_columns(metrics, problem: str, reference_method: str) -> list:
    """The error columns of a scene's ``metrics``, in order (:func:`metric_columns`)."""
    return [c for m in metrics for c in metric_columns(m, problem, reference_method)]


# Axis and colour-bar labels of the error columns (the figures').
LABELS = {
    "shock_radius_err": "shock radius, max relative error",
    "front_speed_err": "front speed, relative error",
    "cavity_radius_err": "cavity radius, relative error",
    "central_density_err": "central density, relative error",
    "central_temperature_err": "central temperature, relative error",
    "central_entropy_err": r"central entropy $P/\rho^\gamma$, relative error",
    "velocity_noise": "velocity noise in the cavity, RMS / c",
    "density_noise": "density noise in the cavity, relative RMS",
    "density_jump_err": "density jump, relative error",
    "l1_density": "density, relative L1 error",
    "l1_velocity": "velocity, relative L1 error",
    "l1_pressure": "pressure, relative L1 error",
    "energy_err": "total energy, relative change",
    # multi-D scenes (pictune.views): the spread of a radius over the rays, the grid's imprint
    "anisotropy_shock_radius": "shock radius, (max - min) / mean over the rays",
    "anisotropy_cavity_radius": "cavity radius, (max - min) / mean over the rays",
}


def label(column: str) -> str:
    """The axis label of a metrics-table column (its name where it has none)."""
    return LABELS.get(column, column)
