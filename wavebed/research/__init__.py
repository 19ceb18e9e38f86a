"""wavebed.research."""
