"""The checks of a URDF's numbers before Pinocchio reads it: physical, or refused in one line.

urdfdom (Pinocchio's URDF reader) takes a mass it cannot parse (``nan``) as 0
and only prints an error on the process's stderr; a negative mass or inertia
it keeps. So :func:`check_physical` reads every number of the parsed XML first:
each must be finite; a mass >= 0 kg; an inertia tensor positive semi-definite
(the triangle inequality of the principal moments is not asked: many published
URDFs break it slightly, example-robot-data's pr2 and go1 among them); joint
limits with lower <= upper, effort and velocity >= 0; dynamics damping and
friction >= 0. :func:`quiet_build` builds the model with urdfdom's stderr
captured: what it says becomes the one-line refusal, not noise on the terminal.
"""

from __future__ import annotations

import math
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable
from typing import Any

import numpy as np

from wavebed.core.schema import ScenarioError

INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
# relative tolerance of the inertia checks (URDFs round their moments)
INERTIA_RTOL = 1e-6


def check_physical(root: ET.Element, name: str) -> None:
    """ScenarioError ``robot.urdf NAME: ...`` on the first non-physical number."""
    where = f"robot.urdf {name}"
    for element in root.iter():
        for attr in ("xyz", "rpy"):
            if element.tag == "origin" and attr in element.attrib:
                _numbers(element, attr, 3, where)
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is not None:
            _check_inertial(inertial, f"{where}: link {link.get('name', '?')!r}")
    for joint in root.iter("joint"):
        _check_joint(joint, f"{where}: joint {joint.get('name', '?')!r}")


def _check_inertial(inertial: ET.Element, where: str) -> None:
    mass = inertial.find("mass")
    if mass is not None:
        (m,) = _numbers(mass, "value", 1, where)
        if m < 0:
            raise ScenarioError(f"{where}: mass {m:g} kg; a mass is >= 0")
    tensor = inertial.find("inertia")
    if tensor is None:
        return
    values = dict(zip(INERTIA_KEYS, (_attr(tensor, k, where) for k in INERTIA_KEYS), strict=True))
    ixx, iyy, izz = values["ixx"], values["iyy"], values["izz"]
    matrix = np.array(
        [
            [ixx, values["ixy"], values["ixz"]],
            [values["ixy"], iyy, values["iyz"]],
            [values["ixz"], values["iyz"], izz],
        ]
    )
    scale = max(float(np.abs(matrix).max()), 1e-300)
    moments = np.linalg.eigvalsh(matrix)
    if moments.min() < -INERTIA_RTOL * scale:
        raise ScenarioError(
            f"{where}: inertia not positive semi-definite (principal moments "
            f"{', '.join(f'{x:g}' for x in moments)} kg·m²)"
        )


def _check_joint(joint: ET.Element, where: str) -> None:
    limit = joint.find("limit")
    if limit is not None:
        got = {k: _attr(limit, k, where) for k in ("lower", "upper", "effort", "velocity")}
        for key in ("effort", "velocity"):
            if key in limit.attrib and got[key] < 0:
                raise ScenarioError(f"{where}: limit {key} {got[key]:g}; it is >= 0")
        if {"lower", "upper"} <= set(limit.attrib) and got["lower"] > got["upper"]:
            raise ScenarioError(f"{where}: limit lower {got['lower']:g} > upper {got['upper']:g}")
    dynamics = joint.find("dynamics")
    if dynamics is not None:
        for key in ("damping", "friction"):
            if key in dynamics.attrib and _attr(dynamics, key, where) < 0:
                raise ScenarioError(f"{where}: dynamics {key} is negative")


def _attr(element: ET.Element, key: str, where: str) -> float:
    """The attribute as one finite number (0 when absent, as urdfdom reads it)."""
    if key not in element.attrib:
        return 0.0
    return _numbers(element, key, 1, where)[0]


def _numbers(element: ET.Element, key: str, count: int, where: str) -> list[float]:
    text = element.get(key, "")
    try:
        values = [float(x) for x in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        what = "a finite number" if count == 1 else f"{count} finite numbers"
        raise ScenarioError(f"{where}: <{element.tag} {key}={text!r}>: expected {what}")
    return values


def quiet_build(build: Callable[[], Any], where: str) -> Any:
    """``build()`` with the process's stderr (fd 2) captured; ScenarioError naming
    ``where`` with urdfdom's first error line if it failed or reported an error."""
    with tempfile.TemporaryFile() as capture:
        saved = os.dup(2)
        os.dup2(capture.fileno(), 2)
        failure = ""
        try:
            model = build()
        except (ValueError, RuntimeError) as err:
            model, failure = None, " ".join(str(err).split())
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        capture.seek(0)
        said = capture.read(65536).decode("utf-8", "replace")
    errors = [line.strip() for line in said.splitlines() if line.strip().startswith("Error")]
    if errors or model is None:
        detail = errors[0].removeprefix("Error:").strip() if errors else failure
        raise ScenarioError(f"{where}: cannot read it: {detail or 'rejected by urdfdom'}")
    return model
