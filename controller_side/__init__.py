"""The controller side: controllers (3) and (24) and the controller wave end."""

import wavebed  # noqa: F401  (keys numba's cache folder before a compiled function is defined)
