"""wavebed.transport."""
