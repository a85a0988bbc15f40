"""pictune: tune a particle-in-cell gas-dynamics method against a Lagrangian reference.

The public entry point is :func:`pictune.run.run`; scenes live in :mod:`pictune.scenes`.
"""

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

try:
    __version__ = _version("pictune")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["__version__"]
