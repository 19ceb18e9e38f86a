// The in-process tick, compiled: wavebed.core.loop.run_loop over the shipped
// RobotSide and ControllerSide and two LoopbackChannels, written once more in C++
// (docs/decisions/0002-compiled-tick.md). Each line is the float operation the Python
// blocks perform, on the same operands in the same order (built with
// -ffp-contract=off, no fast-math: IEEE-754 doubles as Python's and numpy's), so
// the signals have the Python path's bits; tests/native/test_loop.py compares
// every signal of every shipped scenario bit for bit.
//
// Per tick k (robot_side/side.py, controller_side/side.py, wavebed/core/loop.py):
//   robot:      z1 = d2·z2(t − T2) (21); τs = √(2b)·z1 + b·q̇, v1 = z1 + √(2b)·q̇ (4)
//               (direct: τs = yc(t − T2)); τ = sat(g_c(q) − τs) + τe; RK4 on (34)
//   controller: v2 = d1·v1(t − T1) (21); w = K2(xc − qd) (3) or K2(q(t − T1) − qd) (24);
//               uc = (√(2b)·v2 − w)/(K1 + b), yc = K1·uc + w, z2 = (yc − b·uc)/√(2b)
//   channels:   each send released at its planned ticks (netem.link.Plan), the newest
//               released sample in use (wavebed/core/playout.py)
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <queue>
#include <vector>

#include "dynamics.hpp"
#include "receiver.hpp"

namespace wavebed {
namespace {

enum Architecture { DIRECT = 0, SCATTERING = 1, SCATTERING_GAINS = 2, POSITION_FEEDBACK = 3 };
enum Gravity { NO_GRAVITY = 0, EXACT = 1, PAPER36 = 2 };
constexpr int ROBOT_SIGNALS = 9, CONTROLLER_SIGNALS = 5;  // the columns of RobotSignals, …

}  // namespace

// The scenario as the blocks hold it (mirrored by wavebed/native/kernel.py's KernelConfig).
struct KernelConfig {
  int32_t n, architecture, substeps, gravity;
  int32_t robot_loss, controller_loss, limited, push_active, follows_reference;
  int64_t push_first, push_last, watchdog_ticks, divergence_every;
  double dt, h, damping, b, root, d1, d2, forearm, upper_arm, divergence_limit;
  const double *K1, *K2, *qd, *inv_gain, *xc0, *q0, *v0, *limit, *push;
};

struct Kernel {
  KernelConfig c;
  Dynamics* dynamics;
  Vec K1, K2, qd, inv_gain, limit, push;
  Vec q, v, xc;  // the plant's state at t_k, the controller's xc
  Playout uplink, downlink;  // the controller's and the robot's buffers
  Reconstructor robot_loss, controller_loss;
  bool armed = false, received_any = false;
  int64_t stale_ticks = 0, rejected_commands = 0;
  // scratch, one per quantity of a tick
  Vec z1, tau_s, v1, gravity, motor, applied, sent_up, v2, w, uc, yc, z2, received_q;
  Vec qb, vb, tb, acc;

  Kernel(const KernelConfig& config, Dynamics* d)
      : c(config),
        dynamics(d),
        K1(c.K1, c.K1 + c.n),
        K2(c.K2, c.K2 + c.n),
        qd(c.qd, c.qd + c.n),
        inv_gain(c.inv_gain, c.inv_gain + c.n),
        limit(c.limit, c.limit + c.n),
        push(c.push, c.push + c.n),
        q(c.q0, c.q0 + c.n),
        v(c.v0, c.v0 + c.n),
        xc(c.xc0, c.xc0 + c.n),
        uplink(c.architecture == POSITION_FEEDBACK ? 2 * c.n : c.n,
               c.architecture == DIRECT ? 0 : c.n),
        downlink(c.n, c.architecture == DIRECT ? 0 : c.n),
        robot_loss{c.robot_loss},
        controller_loss{c.controller_loss} {
    for (Vec* x : {&z1, &tau_s, &v1, &gravity, &motor, &applied, &v2, &w, &uc, &yc, &z2,
                   &received_q, &qb, &vb, &tb, &acc})
      x->assign(c.n, 0.0);
  }

  bool watch(bool fresh) {  // RobotSide._watch: safe mode after watchdog_ticks stale
    if (fresh) {
      armed = true;
      stale_ticks = 0;
      return false;
    }
    ++stale_ticks;
    return armed && stale_ticks > c.watchdog_ticks;
  }

  void velocity_end() {  // WaveImpedance.velocity_end: τs, v1 from z1, q̇
    for (int i = 0; i < c.n; ++i) {
      tau_s[i] = c.root * z1[i] + c.b * v[i];
      v1[i] = z1[i] + c.root * v[i];
    }
  }

  void compensation() {  // robot_side/gravity.py
    if (c.gravity == EXACT) {
      dynamics_gravity(dynamics, q.data(), gravity.data());
    } else if (c.gravity == PAPER36) {
      const double s23 = c.forearm * std::sin(q[1] + q[2]);
      gravity[1] = s23 + c.upper_arm * std::cos(q[1]);
      gravity[2] = s23;
    }
  }

  // RobotSide.step: the uplink into sent_up, the robot's signals into row k of cols.
  void robot_step(const Sample& down, double** cols, int64_t row) {
    const int n = c.n;
    const Vec& received = *down.value;
    robot_loss.feed(c.d2 * c.d2 * down.unused_energy);
    bool safe = watch(down.fresh);
    if (c.architecture == DIRECT) {
      std::fill(z1.begin(), z1.end(), 0.0);
      std::fill(v1.begin(), v1.end(), 0.0);
      tau_s = received;
      sent_up = v;
      if (!finite(tau_s)) {
        ++rejected_commands;
        safe = true;
        velocity_end();  // z1 = 0: damping only (v1 is the direct path's zero again)
        std::fill(v1.begin(), v1.end(), 0.0);
      }
    } else {
      for (int i = 0; i < n; ++i) z1[i] = c.d2 != 1.0 ? received[i] * c.d2 : received[i];
      if (safe) {
        std::fill(z1.begin(), z1.end(), 0.0);
      } else if (!down.fresh && armed) {
        robot_loss.wave(z1, [this, n](const Vec& x, Vec& out) {
          for (int i = 0; i < n; ++i) out[i] = x[i] + c.root * v[i];
        });
      }
      velocity_end();
      if (!finite(tau_s)) {
        ++rejected_commands;
        safe = true;
        std::fill(z1.begin(), z1.end(), 0.0);
        velocity_end();
      }
      sent_up = v1;
      if (c.architecture == POSITION_FEEDBACK) sent_up.insert(sent_up.end(), q.begin(), q.end());
    }
    compensation();
    for (int i = 0; i < n; ++i) {
      double m = gravity[i] - tau_s[i];
      if (c.limited) m = py_min(py_max(m, -limit[i]), limit[i]);  // np.clip's value
      motor[i] = m;
    }
    const double kinetic = dynamics_kinetic_energy(dynamics, q.data(), v.data());
    write_row(cols, row, {&q, &v, &tau_s, &motor, &z1, &v1});
    cols[6][row] = kinetic;
    cols[7][row] = down.fresh ? 1.0 : 0.0;
    cols[8][row] = safe ? 1.0 : 0.0;
    const int64_t tick = row_tick;
    const bool pushed = c.push_active && c.push_first <= tick && tick < c.push_last;
    for (int i = 0; i < n; ++i) applied[i] = pushed ? motor[i] + push[i] : motor[i];
    for (int s = 0; s < c.substeps; ++s) rk4();
  }

  // ABA at (q, v) under τ − Bn·v (Plant.acceleration), into acc.
  void acceleration(const Vec& qs, const Vec& vs) {
    for (int i = 0; i < c.n; ++i) tb[i] = c.damping ? applied[i] - c.damping * vs[i] : applied[i];
    dynamics_aba(dynamics, qs.data(), vs.data(), tb.data(), acc.data());
  }

  // One RK4 step of h under the held τ (robot_side/rk4_scalar.py, Plant._rk4).
  void rk4() {
    const int n = c.n;
    const double h = c.h, half = 0.5 * h, sixth = h / 6.0;
    Vec a(n), b(n), cc(n), d(n), ws(n), x(n), y(n);
    acceleration(q, v);
    a = acc;
    for (int i = 0; i < n; ++i) ws[i] = v[i] + half * a[i], qb[i] = q[i] + half * v[i];
    acceleration(qb, ws);
    b = acc;
    for (int i = 0; i < n; ++i) x[i] = v[i] + half * b[i], qb[i] = q[i] + half * ws[i];
    acceleration(qb, x);
    cc = acc;
    for (int i = 0; i < n; ++i) y[i] = v[i] + h * cc[i], qb[i] = q[i] + h * x[i];
    acceleration(qb, y);
    d = acc;
    for (int i = 0; i < n; ++i) {
      q[i] = q[i] + sixth * (v[i] + 2.0 * (ws[i] + x[i]) + y[i]);
      v[i] = v[i] + sixth * (a[i] + 2.0 * (b[i] + cc[i]) + d[i]);
    }
  }

  // ControllerSide.step: the downlink into z2 (yc for direct), signals into row k.
  void controller_step(const Sample& up, double** cols, int64_t row) {
    const int n = c.n;
    const Vec& received = *up.value;
    controller_loss.feed(c.d1 * c.d1 * up.unused_energy);
    if (c.architecture == DIRECT) {  // uc = q̇(t − T1); yc = K1·uc + K2(xc − qd)
      for (int i = 0; i < n; ++i) {
        uc[i] = received[i];
        yc[i] = K1[i] * uc[i] + K2[i] * (xc[i] - qd[i]);
      }
      std::fill(v2.begin(), v2.end(), 0.0);
      std::fill(z2.begin(), z2.end(), 0.0);
      write_row(cols, row, {&v2, &uc, &yc, &z2, &xc});
      for (int i = 0; i < n; ++i) xc[i] = xc[i] + uc[i] * c.dt;
      z2 = yc;  // sent as is
      return;
    }
    received_any = received_any || up.fresh;
    const bool feedback = c.architecture == POSITION_FEEDBACK;
    for (int i = 0; i < n; ++i) {
      v2[i] = c.d1 != 1.0 ? received[i] * c.d1 : received[i];
      if (feedback) received_q[i] = received[n + i];
      w[i] = K2[i] * ((feedback ? received_q[i] : xc[i]) - qd[i]);
    }
    if (!up.fresh && received_any) {
      controller_loss.wave(v2, [this, n](const Vec& x, Vec& out) {
        for (int i = 0; i < n; ++i) {
          const double u = (c.root * x[i] - w[i]) * inv_gain[i], y = K1[i] * u + w[i];
          out[i] = (y - c.b * u) / c.root;
        }
      });
    }
    for (int i = 0; i < n; ++i) {  // WaveImpedance.affine_end
      uc[i] = (c.root * v2[i] - w[i]) * inv_gain[i];
      yc[i] = K1[i] * uc[i] + w[i];
      z2[i] = (yc[i] - c.b * uc[i]) / c.root;
    }
    write_row(cols, row, {&v2, &uc, &yc, &z2, feedback ? &received_q : &xc});
    if (!feedback)
      for (int i = 0; i < n; ++i) xc[i] = xc[i] + uc[i] * c.dt;
  }

  void write_row(double** cols, int64_t row, std::initializer_list<const Vec*> signals) {
    int column = 0;
    for (const Vec* s : signals) std::memcpy(cols[column++] + row * c.n, s->data(), 8 * c.n);
  }

  bool diverged() const {  // RobotSide.diverged on the state of the tick's signals
    double largest = 0.0;
    for (double x : logged_q) {
      if (std::isnan(x)) return true;
      largest = std::fabs(x) > largest ? std::fabs(x) : largest;
    }
    return !(largest <= c.divergence_limit);
  }

  int64_t row_tick = 0;
  Vec logged_q;
};

}  // namespace wavebed

using wavebed::Kernel;

extern "C" {

void* wb_dynamics_load(const char* text, long length, char* error, long error_size) {
  return wavebed::dynamics_load(text, length, error, error_size);
}
void wb_dynamics_free(void* d) { wavebed::dynamics_free(static_cast<wavebed::Dynamics*>(d)); }
int wb_dynamics_nv(void* d) { return wavebed::dynamics_nv(static_cast<wavebed::Dynamics*>(d)); }
int wb_dynamics_nq(void* d) { return wavebed::dynamics_nq(static_cast<wavebed::Dynamics*>(d)); }
void wb_aba(void* d, const double* q, const double* v, const double* tau, double* out) {
  wavebed::dynamics_aba(static_cast<wavebed::Dynamics*>(d), q, v, tau, out);
}
void wb_gravity(void* d, const double* q, double* out) {
  wavebed::dynamics_gravity(static_cast<wavebed::Dynamics*>(d), q, out);
}
double wb_kinetic_energy(void* d, const double* q, const double* v) {
  return wavebed::dynamics_kinetic_energy(static_cast<wavebed::Dynamics*>(d), q, v);
}
const char* wb_pinocchio_version() { return wavebed::dynamics_pinocchio_version(); }

void* wb_kernel_new(const wavebed::KernelConfig* config, void* dynamics) {
  return new Kernel(*config, static_cast<wavebed::Dynamics*>(dynamics));
}
void wb_kernel_free(void* kernel) { delete static_cast<Kernel*>(kernel); }

// Ticks first … first + count − 1. up/down: the release ticks of each tick's send,
// CSR (send i's copies are releases[offsets[i] … offsets[i+1] − 1]). cols: the 9 robot,
// 5 controller (6 following a reference: q_d, filled in by the caller) and 2 send-tick
// columns of the segment (row i = tick first + i).
// Returns the rows written: count, or fewer when |q| diverged (the last row included).
int64_t wb_kernel_run(void* handle, int64_t first, int64_t count, const int64_t* up_offsets,
                      const int64_t* up_releases, const int64_t* down_offsets,
                      const int64_t* down_releases, double** cols, int32_t* diverged) {
  Kernel& k = *static_cast<Kernel*>(handle);
  double** robot = cols;
  double** controller = cols + wavebed::ROBOT_SIGNALS;
  // following q_d(t) (ReferenceFeed), the controller's sixth column holds each tick's q_d:
  // the set point of that tick, and its logged signal
  const int32_t follows = k.c.follows_reference;
  double** used = controller + wavebed::CONTROLLER_SIGNALS + follows;
  *diverged = 0;
  for (int64_t i = 0; i < count; ++i) {
    const int64_t tick = first + i;
    k.row_tick = tick;
    k.logged_q = k.q;
    const wavebed::Sample down = k.downlink.take(tick);
    k.robot_step(down, robot, i);
    for (int64_t j = up_offsets[i]; j < up_offsets[i + 1]; ++j)
      k.uplink.push(up_releases[j], tick, k.sent_up);
    const wavebed::Sample up = k.uplink.take(tick);
    if (follows) std::memcpy(k.qd.data(), controller[wavebed::CONTROLLER_SIGNALS] + i * k.c.n,
                             8 * k.c.n);  // controller.set_qd(q_d(k·dt)), then its step
    k.controller_step(up, controller, i);
    for (int64_t j = down_offsets[i]; j < down_offsets[i + 1]; ++j)
      k.downlink.push(down_releases[j], tick, k.z2);
    used[0][i] = static_cast<double>(k.uplink.send_tick);
    used[1][i] = static_cast<double>(k.downlink.send_tick);
    if (tick % k.c.divergence_every == 0 && k.diverged()) {
      *diverged = 1;
      return i + 1;
    }
  }
  return count;
}

int64_t wb_kernel_rejected_commands(void* kernel) {
  return static_cast<Kernel*>(kernel)->rejected_commands;
}
int64_t wb_kernel_stale_dropped(void* kernel, int32_t uplink) {
  Kernel& k = *static_cast<Kernel*>(kernel);
  return uplink ? k.uplink.stale_dropped : k.downlink.stale_dropped;
}
void wb_kernel_state(void* kernel, double* q, double* v, double* xc) {
  Kernel& k = *static_cast<Kernel*>(kernel);
  std::memcpy(q, k.q.data(), 8 * k.c.n);
  std::memcpy(v, k.v.data(), 8 * k.c.n);
  std::memcpy(xc, k.xc.data(), 8 * k.c.n);
}

}  // extern "C"
