"""The in-process loop compiled: :mod:`wavebed.native.segment` steps the shipped blocks'
compiled ticks (numba) in segments, :mod:`wavebed.native.loop` drives them from Python
(docs/decisions/0013-one-implementation-in-numba.md)."""
