"""wavebed.core."""
