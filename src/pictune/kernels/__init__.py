"""numba kernels: plain arrays and scalars in, no Python objects, ``cache=True`` everywhere.

numba's on-disk cache checks only the source file of the function it compiled, not the files of
the functions that function calls: a kernel of ``pic.py`` that calls one of ``transfer.py`` would
keep running the old ``transfer.py`` code from the cache after an edit. So the cache lives in a
folder named after the contents of every kernel module (:func:`cache_folder`): an edit of any of
them starts a fresh cache.
"""

import hashlib
from pathlib import Path

import numba


def cache_folder(kernels: Path, base) -> str:
    """``base`` (``NUMBA_CACHE_DIR``, or the package's ``__pycache__`` when unset) / ``kernels-<hash>``,
    the hash of the contents of every module in the folder ``kernels``."""
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in sorted(Path(kernels).glob("*.py")))).hexdigest()
    return str(Path(base or Path(kernels) / "__pycache__") / f"kernels-{digest[:12]}")


numba.config.CACHE_DIR = cache_folder(Path(__file__).parent, numba.config.CACHE_DIR)
