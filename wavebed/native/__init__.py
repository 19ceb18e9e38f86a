"""The compiled tick: the in-process loop of the shipped blocks in C++, the same bits
(docs/decisions/0002-compiled-tick.md). ``tick_kernel.cpp`` and ``dynamics.cpp`` are built by
``pip install`` (setup.py); :mod:`wavebed.native.kernel` loads and checks the library,
:mod:`wavebed.native.loop` runs it."""
