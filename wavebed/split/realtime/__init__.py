"""Real time (docs/ARCHITECTURE.md "The three modes"): the tick clock, scheduling, the RT
budget, the default margin, tick timing, and ``wavebed rtcheck``."""
