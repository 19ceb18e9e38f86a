// The robot model's dynamics for the compiled tick (tick_kernel.cpp): Pinocchio's own
// algorithms on the Python model's serialized copy, so the kernel's q̈, g(q) and
// kinetic energy are the bits pin.aba / computeGeneralizedGravity / computeKineticEnergy
// give the Python blocks (wavebed/native/kernel.py checks it each time it loads).
#pragma once

namespace wavebed {

struct Dynamics;  // a Pinocchio Model and one Data per use (ABA, gravity, energy)

// The model from pin.Model.saveToString(); nullptr (and a message in error) if unreadable.
Dynamics* dynamics_load(const char* text, long length, char* error, long error_size);
void dynamics_free(Dynamics* dynamics);
int dynamics_nv(const Dynamics* dynamics);
int dynamics_nq(const Dynamics* dynamics);
// q̈ = ABA(q, v, tau) (rad/s²), eq. (34) solved for q̈.
void dynamics_aba(Dynamics* d, const double* q, const double* v, const double* tau, double* out);
// g(q) (N·m), Pinocchio's generalized gravity.
void dynamics_gravity(Dynamics* d, const double* q, double* out);
// ½ q̇ᵀM(q)q̇ (J).
double dynamics_kinetic_energy(Dynamics* d, const double* q, const double* v);
const char* dynamics_pinocchio_version();

}  // namespace wavebed
