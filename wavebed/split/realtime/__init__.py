"""Real time (DESIGN §7): the tick clock, scheduling, the RT budget, the default margin,
tick timing, and ``wavebed rtcheck``."""
