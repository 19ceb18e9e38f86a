"""The controller side: controllers (3) and (24) and the controller wave end."""

from wavebed.core.compiled import ensure_cache_dir

ensure_cache_dir()  # numba's cache folder keyed before a compiled function is defined
