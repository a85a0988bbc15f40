"""numba kernels: plain arrays and scalars in, no Python objects, ``cache=True`` everywhere."""
