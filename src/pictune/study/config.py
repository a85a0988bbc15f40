"""Former home of the study's plan, split into the modules that now hold each part: ids
(:mod:`~pictune.study.ids`), the data model (:mod:`~pictune.study.model`), YAML loading
(:mod:`~pictune.study.configfile`), the errors (:mod:`~pictune.study.errors`), the plan
(:mod:`~pictune.study.plan`) and the cutting into jobs (:mod:`~pictune.study.batching`). Nothing in
the package, the workflow or the tests imports it any more but tests/test_integrity.py's list of
table modules that load no solver; remove it with that entry."""

from .batching import BISECTIONS_PER_JOB
from .configfile import load
from .errors import ConfigError
from .ids import exact_id, job_key
from .model import Pair, Point, ScenePlan
from .plan import plan
from .variants import VARIANT_OPTIONS

__all__ = [
    "BISECTIONS_PER_JOB",
    "ConfigError",
    "Pair",
    "Point",
    "ScenePlan",
    "VARIANT_OPTIONS",
    "exact_id",
    "job_key",
    "load",
    "plan",
]
