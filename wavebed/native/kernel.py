"""The compiled tick (``tick_kernel.cpp``, docs/decisions/0002-compiled-tick.md) through ctypes.

:func:`load` finds the library that ``pip install`` built next to this file
(``_tick_kernel*.so``; the build is optional: without a C++ compiler the
install goes on and ``wavebed sim`` runs the Python blocks), checks that it
was built against the Pinocchio this process imported, and :meth:`Library.
dynamics` checks, on the run's own model, that its ABA, gravity and kinetic
energy give pin.aba's bits: a kernel that would not reproduce the Python
blocks bit for bit is never used (:class:`Unavailable` says why).

The library links ``libpinocchio_default.so`` by name: importing
``pinocchio`` first loads the very copy the Python bindings use.
"""

from __future__ import annotations

import ctypes
import importlib.machinery
from pathlib import Path

import numpy as np
import pinocchio as pin

NAME = "_tick_kernel"
ADDRESS = ctypes.c_void_p  # arrays go in by address (``ndarray.ctypes.data``: cheap)
CHECK_STATES = 16  # random states on which the kernel's dynamics must equal Pinocchio's


class Unavailable(RuntimeError):
    """The compiled tick cannot run this scenario here (the reason is the message)."""


class KernelConfig(ctypes.Structure):
    """tick_kernel.cpp's ``KernelConfig``, field for field (units as the blocks hold them)."""

    _fields_ = [
        *((name, ctypes.c_int32) for name in ("n", "architecture", "substeps", "gravity")),
        *(
            (name, ctypes.c_int32)
            for name in (
                "robot_loss",
                "controller_loss",
                "limited",
                "push_active",
                "follows_reference",
            )
        ),
        *(
            (name, ctypes.c_int64)
            for name in ("push_first", "push_last", "watchdog_ticks", "divergence_every")
        ),
        *(
            (name, ctypes.c_double)
            for name in (
                "dt",
                "h",
                "damping",
                "b",
                "root",
                "d1",
                "d2",
                "forearm",
                "upper_arm",
                "divergence_limit",
            )
        ),
        *(
            (name, ADDRESS)
            for name in ("K1", "K2", "qd", "inv_gain", "xc0", "q0", "v0", "limit", "push")
        ),
    ]


def library_path() -> Path | None:
    """The built library beside this module, or None."""
    here = Path(__file__).parent
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = here / f"{NAME}{suffix}"
        if path.is_file():
            return path
    return None


def pointer(array: np.ndarray) -> int:
    """The address of a contiguous float64 or int64 array (the caller keeps it alive)."""
    assert array.dtype in (np.float64, np.int64) and array.flags.c_contiguous
    return array.ctypes.data


class Library:
    """The loaded kernel library and its C signatures."""

    def __init__(self, path: Path):
        lib = self.lib = ctypes.CDLL(str(path))
        vp, c_long, c_int32 = ctypes.c_void_p, ctypes.c_long, ctypes.c_int32
        signatures = {
            "wb_dynamics_load": (vp, [ctypes.c_char_p, c_long, ctypes.c_char_p, c_long]),
            "wb_dynamics_free": (None, [vp]),
            "wb_dynamics_nv": (ctypes.c_int, [vp]),
            "wb_aba": (None, [vp, ADDRESS, ADDRESS, ADDRESS, ADDRESS]),
            "wb_gravity": (None, [vp, ADDRESS, ADDRESS]),
            "wb_kinetic_energy": (ctypes.c_double, [vp, ADDRESS, ADDRESS]),
            "wb_pinocchio_version": (ctypes.c_char_p, []),
            "wb_kernel_new": (vp, [ctypes.POINTER(KernelConfig), vp]),
            "wb_kernel_free": (None, [vp]),
            "wb_kernel_run": (
                ctypes.c_int64,
                [
                    vp,
                    ctypes.c_int64,
                    ctypes.c_int64,
                    ADDRESS,
                    ADDRESS,
                    ADDRESS,
                    ADDRESS,
                    ADDRESS,
                    ctypes.POINTER(c_int32),
                ],
            ),
            "wb_kernel_rejected_commands": (ctypes.c_int64, [vp]),
            "wb_kernel_stale_dropped": (ctypes.c_int64, [vp, c_int32]),
            "wb_kernel_state": (None, [vp, ADDRESS, ADDRESS, ADDRESS]),
        }
        for name, (restype, argtypes) in signatures.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = restype, argtypes
        self.pinocchio_version = lib.wb_pinocchio_version().decode()
        self._checked: dict[str, Dynamics] = {}  # by the model's text: loaded and checked once

    def dynamics(self, model: pin.Model) -> Dynamics:
        """The model in the kernel, checked bit for bit against Pinocchio (Unavailable if not)."""
        text = model.saveToString()
        if text not in self._checked:
            self._checked[text] = Dynamics(self, model, text)
        return self._checked[text]


class Dynamics:
    """A model loaded into the kernel (freed with the object)."""

    def __init__(self, library: Library, model: pin.Model, text: str):
        self.library, lib = library, library.lib
        encoded, error = text.encode(), ctypes.create_string_buffer(512)
        self.handle = lib.wb_dynamics_load(encoded, len(encoded), error, len(error))
        if not self.handle:
            raise Unavailable(f"the kernel could not read the model: {error.value.decode()}")
        mismatch = first_mismatch(self, model)
        if mismatch:
            raise Unavailable(f"the kernel's {mismatch} differs from Pinocchio's in the last bits")

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        out = np.zeros(len(v))
        self.library.lib.wb_aba(self.handle, pointer(q), pointer(v), pointer(tau), pointer(out))
        return out

    def gravity(self, q: np.ndarray) -> np.ndarray:
        out = np.zeros(self.library.lib.wb_dynamics_nv(self.handle))
        self.library.lib.wb_gravity(self.handle, pointer(q), pointer(out))
        return out

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        return float(self.library.lib.wb_kinetic_energy(self.handle, pointer(q), pointer(v)))

    def __del__(self):
        if getattr(self, "handle", None):
            self.library.lib.wb_dynamics_free(self.handle)


def first_mismatch(dynamics: Dynamics, model: pin.Model) -> str:
    """'' when the kernel's ABA, g(q) and kinetic energy equal Pinocchio's on
    CHECK_STATES seeded random states, else the name of the first that does not."""
    data, rng = model.createData(), np.random.default_rng(20261223)
    for _ in range(CHECK_STATES):
        q = rng.uniform(-3.0, 3.0, size=model.nq)
        v, tau = rng.normal(size=model.nv), rng.normal(size=model.nv) * 10.0
        if not np.array_equal(dynamics.aba(q, v, tau), pin.aba(model, data, q, v, tau)):
            return "ABA"
        if not np.array_equal(dynamics.gravity(q), pin.computeGeneralizedGravity(model, data, q)):
            return "gravity"
        if dynamics.kinetic_energy(q, v) != float(pin.computeKineticEnergy(model, data, q, v)):
            return "kinetic energy"
    return ""


_LIBRARY: Library | None = None


def load() -> Library:
    """The kernel library (loaded once), or Unavailable: not built, or built
    against another Pinocchio than the one imported."""
    global _LIBRARY
    if _LIBRARY is None:
        path = library_path()
        if path is None:
            raise Unavailable("not built (pip install -e . builds it when g++ is present)")
        library = Library(path)
        if library.pinocchio_version != pin.__version__:
            raise Unavailable(
                f"built against Pinocchio {library.pinocchio_version}, "
                f"this process has {pin.__version__}: reinstall wavebed to rebuild it"
            )
        _LIBRARY = library
    return _LIBRARY
