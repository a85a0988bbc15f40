"""Return codes of the solver kernels, shared by both kernels and decoded by pictune.status."""

OK = 0
NONFINITE = 1
ENERGY_GROWTH = 2
NEGATIVE_ENERGY = 3
ESCAPED = 4
TANGLED = 5
