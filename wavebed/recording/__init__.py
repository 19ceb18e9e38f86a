"""wavebed.recording."""
