"""wavebed: robot control over delayed networks with scattering variables.

After Liu & Chopra, "Control of Robotic Manipulators under Input/Output
Communication Delays: Theory and Experiments".
"""

__version__ = "0.1.0"
