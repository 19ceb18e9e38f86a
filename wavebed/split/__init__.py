"""wavebed.split."""
