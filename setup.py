"""The optional compiled tick (wavebed/native, docs/decisions/0002-compiled-tick.md).

Built by ``pip install`` against the Pinocchio of the ``pin`` wheel (its headers
and ``libpinocchio_default.so``, with Eigen from ``cmeel-eigen``: both are build
requirements in pyproject.toml). Optional: without a C++ compiler, or with
``WAVEBED_NO_KERNEL=1``, the install goes on without it and ``wavebed sim``
steps the Python blocks (the same bits, ~10x slower).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from setuptools import Extension, setup

NATIVE = "wavebed/native"
DEFINES = [  # what Pinocchio's CMake targets ask of their users (pinocchioTargets.cmake)
    ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None),
    ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
    ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
    ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
    ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
]
# IEEE-754 doubles as Python's and numpy's: no fused multiply-add, no fast-math
FLAGS = ["-std=c++17", "-O2", "-g0", "-ffp-contract=off", "-Wno-deprecated-declarations"]


def cmeel_prefix() -> Path | None:
    """The cmeel prefix that holds Pinocchio's headers (the build environment's)."""
    for entry in sys.path:
        prefix = Path(entry) / "cmeel.prefix"
        if (prefix / "include" / "pinocchio").is_dir():
            return prefix
    return None


def extensions() -> list[Extension]:
    if os.environ.get("WAVEBED_NO_KERNEL") == "1":
        return []
    prefix = cmeel_prefix()
    if prefix is None:
        print("wavebed: no Pinocchio headers: the compiled tick is not built", file=sys.stderr)
        return []
    include = prefix / "include"
    kernel = Extension(
        "wavebed.native._tick_kernel",  # a plain shared library, loaded with ctypes
        sources=[f"{NATIVE}/tick_kernel.cpp", f"{NATIVE}/dynamics.cpp"],
        depends=[f"{NATIVE}/dynamics.hpp", f"{NATIVE}/receiver.hpp"],
        include_dirs=[str(include), str(include / "eigen3")],
        library_dirs=[str(prefix / "lib")],
        libraries=["pinocchio_default", "boost_serialization"],
        define_macros=DEFINES,
        extra_compile_args=FLAGS,
        language="c++",
        optional=True,
    )
    return [kernel]


setup(ext_modules=extensions())
