// Pinocchio behind dynamics.hpp: the one translation unit that includes its headers
// (they take minutes to compile; the tick itself, tick_kernel.cpp, takes seconds).
#include "dynamics.hpp"

#include <cstring>
#include <exception>
#include <string>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/energy.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>

namespace wavebed {

struct Dynamics {
  pinocchio::Model model;
  pinocchio::Data dynamics, gravity, energy;  // separate, as the Python blocks keep them
};

Dynamics* dynamics_load(const char* text, long length, char* error, long error_size) {
  try {
    pinocchio::Model model;
    model.loadFromString(std::string(text, static_cast<size_t>(length)));
    pinocchio::Data data(model);
    return new Dynamics{model, data, data, data};
  } catch (const std::exception& e) {
    std::strncpy(error, e.what(), static_cast<size_t>(error_size) - 1);
    error[error_size - 1] = '\0';
    return nullptr;
  }
}

void dynamics_free(Dynamics* dynamics) { delete dynamics; }
int dynamics_nv(const Dynamics* d) { return d->model.nv; }
int dynamics_nq(const Dynamics* d) { return d->model.nq; }

// Pinocchio's explicitly instantiated algorithms take Eigen::Ref<const VectorXd>: with
// these argument types the calls below are the library's own code, the very functions the
// Python bindings call (nothing of them is compiled here).
using Vector = Eigen::Ref<const Eigen::VectorXd>;
using Map = Eigen::Map<const Eigen::VectorXd>;

void dynamics_aba(Dynamics* d, const double* q, const double* v, const double* tau, double* out) {
  const int nv = d->model.nv;
  const Eigen::VectorXd& a = pinocchio::aba(
      d->model, d->dynamics, Vector(Map(q, d->model.nq)), Vector(Map(v, nv)), Vector(Map(tau, nv)));
  std::memcpy(out, a.data(), sizeof(double) * nv);
}

void dynamics_gravity(Dynamics* d, const double* q, double* out) {
  const Eigen::VectorXd& g =
      pinocchio::computeGeneralizedGravity(d->model, d->gravity, Vector(Map(q, d->model.nq)));
  std::memcpy(out, g.data(), sizeof(double) * d->model.nv);
}

double dynamics_kinetic_energy(Dynamics* d, const double* q, const double* v) {
  return pinocchio::computeKineticEnergy(
      d->model, d->energy, Vector(Map(q, d->model.nq)), Vector(Map(v, d->model.nv)));
}

const char* dynamics_pinocchio_version() { return PINOCCHIO_VERSION; }

}  // namespace wavebed
