"""The robot side: plant (Pinocchio), gravity compensation, robot wave end."""

import wavebed  # noqa: F401  (keys numba's cache folder before a compiled function is defined)
