"""wavebed.analysis."""
