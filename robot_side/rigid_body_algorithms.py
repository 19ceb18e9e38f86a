"""The rigid-body algorithms, compiled: ABA, gravity, energies, CRBA.

Each follows the LOCAL-convention algorithm of Pinocchio (aba.hxx, rnea.hxx,
energy.hxx, crba.hxx) over ``m`` (:class:`robot_side.rigid_body.Arrays`) with
the scratch ``w`` (:class:`robot_side.rigid_body.Work`); outputs go into
caller-owned arrays. Spatial vectors: (linear, angular), in each joint's frame.

ABA (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, Table 7.1), per
joint i with parent λ(i), motion subspace S_i, placement ᵢXλ:

    pass 1 (i = 1..n):  v_i = ᵢXλ v_λ + S_i q̇_i;  c_i = v_i × S_i q̇_i;
                        I^A_i = I_i;  p^A_i = v_i ×* I_i v_i
    pass 2 (i = n..1):  U_i = I^A_i S_i;  D_i = S_iᵀ U_i (+ armature);
                        u_i = τ_i − S_iᵀ p^A_i;
                        I^a = I^A_i − U_i D_i⁻¹ U_iᵀ;  p^a = p^A_i + I^a c_i + U_i D_i⁻¹ u_i;
                        I^A_λ += λX*_i I^a ᵢXλ;  p^A_λ += λX*_i p^a
    pass 3 (i = 1..n):  a'_i = ᵢXλ a_λ + c_i  (a_0 = −a_g, gravity as a base acceleration);
                        q̈_i = D_i⁻¹ (u_i − U_iᵀ a'_i);  a_i = a'_i + S_i q̈_i

Units: q rad (m for prismatic joints), q̇ rad/s, τ N·m (N), q̈ rad/s², g(q) N·m,
energies J, M(q) kg·m² (kg for prismatic rows).
"""

from __future__ import annotations

from numba import njit

from robot_side.rigid_body_kernels import (
    force_act_add,
    inertia_act_add,
    inertia_matrix,
    inertia_times,
    joint_motion,
    joint_placement,
    motion_act_inv,
    motion_cross_force,
    motion_cross_joint,
    mv,
    s_transpose,
)


@njit(cache=True, error_model="numpy")
def _dot6(x, y):
    """x·y in the order of Eigen's vectorized reduction (pairs of lanes, then the two lanes)."""
    even = x[0] * y[0] + (x[2] * y[2] + x[4] * y[4])
    return even + (x[1] * y[1] + (x[3] * y[3] + x[5] * y[5]))


@njit(cache=True, error_model="numpy")
def _forward_velocities(m, w, q, v):
    """Pass 1 of ABA: placements, body velocities, c_i, I^A_i = I_i, p^A_i."""
    for j in range(1, m.kind.shape[0]):
        parent = m.parent[j]
        joint_placement(m, j, q[j - 1], w.rot, w.pos)
        joint_motion(m, j, v[j - 1], w.jv)
        vel = w.vel[j]
        if parent > 0:
            motion_act_inv(w.rot[j], w.pos[j], w.vel[parent], w.tmp)
            for k in range(6):
                vel[k] = w.jv[k] + w.tmp[k]
        else:
            vel[:] = w.jv
        motion_cross_joint(m, j, vel, v[j - 1], w.acc[j])
        inertia_matrix(m, j, w.ia[j])
        inertia_times(m, j, vel, w.h[j])
        motion_cross_force(vel, w.h[j], w.f[j])


@njit(cache=True, error_model="numpy")
def _calc_aba(m, j, w, update):
    """U_j = I^A_j S_j, D_j⁻¹, U_j D_j⁻¹; I^A_j −= U D⁻¹ Uᵀ when ``update``."""
    kind, ax, ia, u = m.kind[j], m.axis[j], w.ia[j], w.U[j]
    if kind == 3 or kind == 7:
        o = 3 if kind == 3 else 0
        for r in range(6):
            u[r] = ia[r, o] * ax[0] + ia[r, o + 1] * ax[1] + ia[r, o + 2] * ax[2]
        d = ax[0] * u[o] + ax[1] * u[o + 1] + ax[2] * u[o + 2]
    else:
        col = kind - 4 if kind >= 4 else 3 + kind
        u[:] = ia[:, col]
        d = ia[col, col]
    dinv = 1.0 / (d + m.armature[j - 1])
    w.dinv[j] = dinv
    for r in range(6):
        w.udinv[j, r] = u[r] * dinv
    if update:
        for r in range(6):
            for c in range(6):
                ia[r, c] -= w.udinv[j, r] * u[c]


@njit(cache=True, error_model="numpy")
def _backward(m, w):
    """Pass 2 of ABA: articulated inertias and bias forces, leaf to root."""
    for j in range(m.kind.shape[0] - 1, 0, -1):
        parent = m.parent[j]
        w.u[j - 1] -= s_transpose(m, j, w.f[j])
        _calc_aba(m, j, w, parent > 0)
        if parent > 0:
            pa, ia, a = w.f[j], w.ia[j], w.acc[j]
            for r in range(6):
                s = ia[r, 0] * a[0]
                for c in range(1, 6):
                    s += ia[r, c] * a[c]
                pa[r] += s
            for r in range(6):
                pa[r] += w.udinv[j, r] * w.u[j - 1]
            inertia_act_add(w.rot[j], w.pos[j], ia, w.ia[parent], w.tmp66)
            force_act_add(w.rot[j], w.pos[j], pa, w.f[parent])


@njit(cache=True, error_model="numpy")
def aba(m, w, q, v, tau, out):
    """q̈ = ABA(q, q̇, τ) into ``out`` (rad/s², m/s²), as pinocchio.aba (LOCAL)."""
    w.u[:] = tau
    _forward_velocities(m, w, q, v)
    _backward(m, w)
    for k in range(6):
        w.acc[0, k] = -m.gravity[k]
    for j in range(1, m.kind.shape[0]):
        a = w.acc[j]
        motion_act_inv(w.rot[j], w.pos[j], w.acc[m.parent[j]], w.tmp)
        for k in range(6):
            a[k] += w.tmp[k]
        s = _dot6(w.udinv[j], a)
        qdd = w.dinv[j] * w.u[j - 1] - s
        out[j - 1] = qdd
        joint_motion(m, j, qdd, w.jv)
        kind = m.kind[j]
        if kind == 3 or kind == 7:
            for k in range(6):
                a[k] += w.jv[k]
        else:
            col = kind - 4 if kind >= 4 else 3 + kind
            a[col] += qdd
    return out


@njit(cache=True, error_model="numpy")
def gravity(m, w, q, out):
    """g(q) into ``out`` (N·m), RNEA with q̇ = q̈ = 0, as computeGeneralizedGravity."""
    for k in range(6):
        w.acc[0, k] = -m.gravity[k]
    n = m.kind.shape[0]
    for j in range(1, n):
        joint_placement(m, j, q[j - 1], w.rot, w.pos)
        motion_act_inv(w.rot[j], w.pos[j], w.acc[m.parent[j]], w.acc[j])
        inertia_times(m, j, w.acc[j], w.f[j])
    for j in range(n - 1, 0, -1):
        out[j - 1] = s_transpose(m, j, w.f[j])
        if m.parent[j] > 0:
            force_act_add(w.rot[j], w.pos[j], w.f[j], w.f[m.parent[j]])
    return out


@njit(cache=True, error_model="numpy")
def _forward_kinematics(m, w, q, v):
    """Placements, world poses (oMi) and body velocities, as forwardKinematics."""
    for j in range(1, m.kind.shape[0]):
        parent = m.parent[j]
        joint_placement(m, j, q[j - 1], w.rot, w.pos)
        joint_motion(m, j, v[j - 1], w.jv)
        r, p, orot, opos = w.rot[j], w.pos[j], w.orot[j], w.opos[j]
        if parent > 0:
            pr, pp = w.orot[parent], w.opos[parent]
            for b in range(3):
                orot[0, b], orot[1, b], orot[2, b] = mv(pr, r[0, b], r[1, b], r[2, b])
            t0, t1, t2 = mv(pr, p[0], p[1], p[2])
            opos[0], opos[1], opos[2] = pp[0] + t0, pp[1] + t1, pp[2] + t2
            motion_act_inv(r, p, w.vel[parent], w.tmp)
            for k in range(6):
                w.vel[j, k] = w.jv[k] + w.tmp[k]
        else:
            orot[:, :] = r
            opos[:] = p
            w.vel[j, :] = w.jv


@njit(cache=True, error_model="numpy")
def kinetic_energy(m, w, q, v):
    """½ q̇ᵀ M(q) q̇ (J), as computeKineticEnergy: Σ_i ½ v_iᵀ I_i v_i + ½ armature q̇²."""
    _forward_kinematics(m, w, q, v)
    ke = 0.0
    for j in range(1, m.kind.shape[0]):
        x, c, sym, mass = w.vel[j], m.lever[j], m.inertia[j], m.mass[j]
        k0 = c[1] * x[5] - c[2] * x[4]
        k1 = c[2] * x[3] - c[0] * x[5]
        k2 = c[0] * x[4] - c[1] * x[3]
        res = mass * (
            (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) - 2.0 * (x[0] * k0 + x[1] * k1 + x[2] * k2)
        )
        nm = -mass
        d0 = nm * (c[1] * k2 - c[2] * k1)
        d1 = nm * (c[2] * k0 - c[0] * k2)
        d2 = nm * (c[0] * k1 - c[1] * k0)
        res += x[3] * d0 + x[4] * d1 + x[5] * d2
        w0, w1, w2 = x[3], x[4], x[5]
        res += (sym[0, 0] * (w0 * w0) + sym[1, 1] * (w1 * w1) + sym[2, 2] * (w2 * w2)) + 2.0 * (
            sym[1, 0] * (w0 * w1) + sym[2, 0] * (w0 * w2) + sym[2, 1] * (w1 * w2)
        )
        ke += res
        ke += m.armature[j - 1] * (v[j - 1] * v[j - 1])
    return ke * 0.5


@njit(cache=True, error_model="numpy")
def potential_energy(m, w, q):
    """−Σ_i m_i g·c_i (J), c_i each body's centre of mass in the world, as
    computePotentialEnergy (zero at the model's origin heights)."""
    _forward_kinematics(m, w, q, w.zero_v)
    g, pe = m.gravity, 0.0
    for j in range(1, m.kind.shape[0]):
        p, c = w.opos[j], m.lever[j]
        t0, t1, t2 = mv(w.orot[j], c[0], c[1], c[2])
        pe -= m.mass[j] * ((p[0] + t0) * g[0] + (p[1] + t1) * g[1] + (p[2] + t2) * g[2])
    return pe


@njit(cache=True, error_model="numpy")
def mass_matrix(m, w, q, out):
    """M(q) into ``out`` (n x n, both triangles), the composite-rigid-body algorithm
    (Featherstone 2008, Table 6.2; Pinocchio's crba adds the armature on the diagonal)."""
    n = m.kind.shape[0]
    for j in range(1, n):
        joint_placement(m, j, q[j - 1], w.rot, w.pos)
        inertia_matrix(m, j, w.ia[j])
    out[:, :] = 0.0
    for i in range(n - 1, 0, -1):
        joint_motion(m, i, 1.0, w.jv)
        ic, fc = w.ia[i], w.tmp
        for r in range(6):
            s = ic[r, 0] * w.jv[0]
            for c in range(1, 6):
                s += ic[r, c] * w.jv[c]
            fc[r] = s
        out[i - 1, i - 1] = s_transpose(m, i, fc) + m.armature[i - 1]
        j = i
        while m.parent[j] > 0:
            w.h[0, :] = 0.0
            force_act_add(w.rot[j], w.pos[j], fc, w.h[0])
            fc[:] = w.h[0]
            j = m.parent[j]
            out[i - 1, j - 1] = out[j - 1, i - 1] = s_transpose(m, j, fc)
        if m.parent[i] > 0:
            inertia_act_add(w.rot[i], w.pos[i], ic, w.ia[m.parent[i]], w.tmp66)
    return out
