"""Rigid-body dynamics in numba: a model's arrays, taken once from a ``pin.Model``.

:func:`arrays_of` copies what the algorithms read (parents, joint kinds and
axes, joint placements, body inertias, gravity, armature) into :class:`Arrays`,
a tuple of numpy arrays that compiled code takes as an argument; :func:`work_for`
makes the scratch they write (:class:`Work`). The algorithms, compiled with
``@njit(cache=True)`` and no fastmath (:mod:`robot_side.rigid_body_algorithms`),
take ``(arrays, work, ...)`` and can be called from another compiled loop;
:class:`RigidBody` wraps them for Python callers, with preallocated outputs.

Joints: Pinocchio's vector-space ones, each one q and one q̇ (kind codes):
JointModelRX/RY/RZ (0/1/2), RevoluteUnaligned (3), PX/PY/PZ (4/5/6),
PrismaticUnaligned (7). Any other joint (free flyer, spherical, planar,
continuous RUB*, ...) is a ValueError naming it.

Ports (RigidBody): ``aba(q, v, tau)`` q̈ (rad/s², m/s²); ``gravity(q)`` g(q)
(N·m, N); ``kinetic_energy(q, v)`` ½q̇ᵀM(q)q̇ (J); ``potential_energy(q)`` (J,
zero at the model's origin heights); ``mass_matrix(q)`` M(q) (kg·m²). q in rad
(m), q̇ in rad/s (m/s), τ in N·m (N). Array results are the object's own
buffers, overwritten by the next call (pass ``out`` to keep one). A call from
Python spends most of its time unboxing the two tuples (bench/dynamics_speed.py:
several times ``pinocchio.aba``'s whole call); compiled code calls
:mod:`robot_side.rigid_body_algorithms` with ``(arrays, work, ...)`` directly.
A massless chain (M(q) singular) gives inf or nan, as Pinocchio does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numba import njit

from robot_side import rigid_body_algorithms as alg

if TYPE_CHECKING:
    import pinocchio as pin

KINDS = {
    "JointModelRX": 0,
    "JointModelRY": 1,
    "JointModelRZ": 2,
    "JointModelRevoluteUnaligned": 3,
    "JointModelPX": 4,
    "JointModelPY": 5,
    "JointModelPZ": 6,
    "JointModelPrismaticUnaligned": 7,
}
_UNIT = np.eye(3)


class Arrays(NamedTuple):
    """A model as arrays; index j = 1..n is joint j (index 0, the universe, unused)."""

    parent: np.ndarray  # (n+1,) int64, parent joint (0: the base)
    kind: np.ndarray  # (n+1,) int64, KINDS code
    axis: np.ndarray  # (n+1, 3) unit joint axis, in the joint frame
    rot: np.ndarray  # (n+1, 3, 3) jointPlacements R (parent frame <- joint frame)
    pos: np.ndarray  # (n+1, 3) jointPlacements p, m
    mass: np.ndarray  # (n+1,) kg
    lever: np.ndarray  # (n+1, 3) centre of mass in the joint frame, m
    inertia: np.ndarray  # (n+1, 3, 3) rotational inertia about the centre of mass, kg·m²
    gravity: np.ndarray  # (6,) model.gravity (linear m/s², angular)
    armature: np.ndarray  # (n,) rotor inertia added to M's diagonal, kg·m²


class Work(NamedTuple):
    """Scratch of the algorithms for one model (not shared between threads)."""

    rot: np.ndarray  # (n+1, 3, 3) liMi rotations
    pos: np.ndarray  # (n+1, 3) liMi translations
    orot: np.ndarray  # (n+1, 3, 3) oMi rotations
    opos: np.ndarray  # (n+1, 3) oMi translations
    vel: np.ndarray  # (n+1, 6) body velocities
    acc: np.ndarray  # (n+1, 6) c_i, then accelerations with gravity (a_gf)
    f: np.ndarray  # (n+1, 6) bias forces
    h: np.ndarray  # (n+1, 6) momenta
    ia: np.ndarray  # (n+1, 6, 6) articulated (or composite) inertias
    U: np.ndarray  # (n+1, 6)
    udinv: np.ndarray  # (n+1, 6)
    dinv: np.ndarray  # (n+1,)
    u: np.ndarray  # (n,)
    jv: np.ndarray  # (6,)
    tmp: np.ndarray  # (6,)
    tmp66: np.ndarray  # (6, 6)
    s33: np.ndarray  # (3, 3)
    zero_v: np.ndarray  # (n,) zeros


def _kind(model: pin.Model, j: int) -> tuple[int, np.ndarray]:
    joint = model.joints[j]
    name = joint.shortname()
    if name not in KINDS or joint.nq != 1 or joint.nv != 1 or joint.idx_v != j - 1:
        raise ValueError(
            f"robot_side.rigid_body: joint {model.names[j]!r} is a {name}; only "
            f"{', '.join(KINDS)} (one q each, in tree order) are supported"
        )
    code = KINDS[name]
    if code in (3, 7):
        return code, np.array(joint.extract().axis, dtype=float)
    return code, _UNIT[code % 4 if code >= 4 else code].copy()


def arrays_of(model: pin.Model) -> Arrays:
    """The model's arrays (copies: later edits of ``model`` do not reach them)."""
    nj = model.njoints
    kinds = [(0, np.zeros(3))] + [_kind(model, j) for j in range(1, nj)]
    inertias = list(model.inertias)
    places = list(model.jointPlacements)
    return Arrays(
        parent=np.array(model.parents, dtype=np.int64),
        kind=np.array([k for k, _ in kinds], dtype=np.int64),
        axis=np.array([a for _, a in kinds], dtype=float),
        rot=np.array([p.rotation for p in places], dtype=float),
        pos=np.array([p.translation for p in places], dtype=float),
        mass=np.array([y.mass for y in inertias], dtype=float),
        lever=np.array([y.lever for y in inertias], dtype=float),
        inertia=np.array([y.inertia for y in inertias], dtype=float),
        gravity=np.concatenate([model.gravity.linear, model.gravity.angular]).astype(float),
        armature=np.array(model.armature, dtype=float),
    )


def work_for(arrays: Arrays) -> Work:
    """Fresh scratch sized for ``arrays``."""
    nj, n = arrays.kind.shape[0], arrays.kind.shape[0] - 1
    return Work(
        rot=np.zeros((nj, 3, 3)),
        pos=np.zeros((nj, 3)),
        orot=np.zeros((nj, 3, 3)),
        opos=np.zeros((nj, 3)),
        vel=np.zeros((nj, 6)),
        acc=np.zeros((nj, 6)),
        f=np.zeros((nj, 6)),
        h=np.zeros((nj, 6)),
        ia=np.zeros((nj, 6, 6)),
        U=np.zeros((nj, 6)),
        udinv=np.zeros((nj, 6)),
        dinv=np.zeros(nj),
        u=np.zeros(n),
        jv=np.zeros(6),
        tmp=np.zeros(6),
        tmp66=np.zeros((6, 6)),
        s33=np.zeros((3, 3)),
        zero_v=np.zeros(n),
    )


# Packed: a model as one float and one int array, its scratch as one float array; the
# compiled ticks take these (three arguments from Python, not 27) and view them as
# Arrays and Work (:func:`unpack`, :func:`work_in`): no copy.
ARRAY_FLOATS = (("axis", 3), ("rot", 9), ("pos", 3), ("mass", 1), ("lever", 3), ("inertia", 9))
WORK_FLOATS = (("rot", 9), ("pos", 3), ("orot", 9), ("opos", 3), ("vel", 6), ("acc", 6),
               ("f", 6), ("h", 6), ("ia", 36), ("U", 6), ("udinv", 6), ("dinv", 1))  # fmt: skip


def pack(arrays: Arrays) -> tuple[np.ndarray, np.ndarray]:
    """(floats, ints) of a model: what :func:`unpack` views as its Arrays."""
    floats = [getattr(arrays, name).ravel() for name, _ in ARRAY_FLOATS]
    floats += [arrays.gravity, arrays.armature]
    return np.concatenate(floats), np.concatenate([arrays.parent, arrays.kind])


def work_size(arrays: Arrays) -> int:
    """Floats of a packed scratch for ``arrays`` (:func:`work_in`)."""
    nj = arrays.kind.shape[0]
    return sum(width for _, width in WORK_FLOATS) * nj + 2 * (nj - 1) + 6 + 6 + 36 + 9


@njit(cache=True)
def _take(buf, at, count):
    return buf[at : at + count], at + count


@njit(cache=True)
def unpack(floats, ints):
    """The Arrays that :func:`pack` packed (views)."""
    nj = ints.shape[0] // 2
    axis, at = _take(floats, 0, 3 * nj)
    rot, at = _take(floats, at, 9 * nj)
    pos, at = _take(floats, at, 3 * nj)
    mass, at = _take(floats, at, nj)
    lever, at = _take(floats, at, 3 * nj)
    inertia, at = _take(floats, at, 9 * nj)
    gravity, at = _take(floats, at, 6)
    armature, at = _take(floats, at, nj - 1)
    return Arrays(
        ints[:nj], ints[nj:], axis.reshape((nj, 3)), rot.reshape((nj, 3, 3)),
        pos.reshape((nj, 3)), mass, lever.reshape((nj, 3)), inertia.reshape((nj, 3, 3)),
        gravity, armature,
    )  # fmt: skip


@njit(cache=True)
def work_in(buf, nj):
    """A Work of views into ``buf`` (:func:`work_size` floats, zeros: ``zero_v`` is
    never written) for a model of nj − 1 joints."""
    rot, at = _take(buf, 0, 9 * nj)
    pos, at = _take(buf, at, 3 * nj)
    orot, at = _take(buf, at, 9 * nj)
    opos, at = _take(buf, at, 3 * nj)
    vel, at = _take(buf, at, 6 * nj)
    acc, at = _take(buf, at, 6 * nj)
    f, at = _take(buf, at, 6 * nj)
    h, at = _take(buf, at, 6 * nj)
    ia, at = _take(buf, at, 36 * nj)
    u6, at = _take(buf, at, 6 * nj)
    udinv, at = _take(buf, at, 6 * nj)
    dinv, at = _take(buf, at, nj)
    u, at = _take(buf, at, nj - 1)
    jv, at = _take(buf, at, 6)
    tmp, at = _take(buf, at, 6)
    tmp66, at = _take(buf, at, 36)
    s33, at = _take(buf, at, 9)
    zero_v, at = _take(buf, at, nj - 1)
    return Work(
        rot.reshape((nj, 3, 3)), pos.reshape((nj, 3)), orot.reshape((nj, 3, 3)),
        opos.reshape((nj, 3)), vel.reshape((nj, 6)), acc.reshape((nj, 6)), f.reshape((nj, 6)),
        h.reshape((nj, 6)), ia.reshape((nj, 6, 6)), u6.reshape((nj, 6)),
        udinv.reshape((nj, 6)), dinv, u, jv, tmp, tmp66.reshape((6, 6)), s33.reshape((3, 3)),
        zero_v,
    )  # fmt: skip


class RigidBody:
    """One model's arrays, scratch and output buffers; the algorithms as methods."""

    def __init__(self, model: pin.Model):
        self.arrays = arrays_of(model)
        self.work = work_for(self.arrays)
        self.nv = model.nv
        self._qdd, self._g = np.zeros(self.nv), np.zeros(self.nv)
        self._m = np.zeros((self.nv, self.nv))

    def model(self) -> tuple[Arrays, Work]:
        """(arrays, scratch): what compiled code takes."""
        return self.arrays, self.work

    def packed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(floats, ints, scratch): the model packed (:func:`pack`) and a scratch buffer."""
        return (*pack(self.arrays), np.zeros(work_size(self.arrays)))

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, out=None) -> np.ndarray:
        """q̈ (rad/s²) under τ (N·m), as ``pinocchio.aba``."""
        return alg.aba(self.arrays, self.work, q, v, tau, self._qdd if out is None else out)

    def gravity(self, q: np.ndarray, out=None) -> np.ndarray:
        """g(q) (N·m), as ``pinocchio.computeGeneralizedGravity``."""
        return alg.gravity(self.arrays, self.work, q, self._g if out is None else out)

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """½ q̇ᵀM(q)q̇ (J), as ``pinocchio.computeKineticEnergy``."""
        return float(alg.kinetic_energy(self.arrays, self.work, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy (J), as ``pinocchio.computePotentialEnergy``."""
        return float(alg.potential_energy(self.arrays, self.work, q))

    def mass_matrix(self, q: np.ndarray, out=None) -> np.ndarray:
        """M(q) (kg·m², both triangles), as ``pinocchio.crba`` made symmetric."""
        return alg.mass_matrix(self.arrays, self.work, q, self._m if out is None else out)
