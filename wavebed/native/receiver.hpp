// What a receiver of the compiled tick (tick_kernel.cpp) does with the samples of its
// channel: the playout buffer (wavebed/core/playout.py) and the loss policy of a port
// (wavebed/core/loss.py), with the float helpers they share; each operation the Python
// one's, in its order (docs/decisions/0002-compiled-tick.md).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <queue>
#include <vector>

namespace wavebed {

enum LossPolicy { ZERO = 0, HOLD = 1, PASSIVE_HOLD = 2 };

using Vec = std::vector<double>;

// aᵀb summed left to right (wavebed.core.scattering.dot).
inline double dot(const double* a, const double* b, int n) {
  double total = 0.0;
  for (int i = 0; i < n; ++i) total += a[i] * b[i];
  return total;
}

inline bool finite(const Vec& x) {
  for (double e : x)
    if (!std::isfinite(e)) return false;
  return true;
}

// Python's min(a, b) and max(a, b) for floats: the first unless the second is smaller/larger.
inline double py_min(double a, double b) { return b < a ? b : a; }
inline double py_max(double a, double b) { return b > a ? b : a; }

// One receiver's playout buffer (wavebed.core.playout.PlayoutBuffer).
struct Pending {
  int64_t release, send, pushed;
  Vec payload;
  bool operator>(const Pending& o) const {
    if (release != o.release) return release > o.release;
    if (send != o.send) return send > o.send;
    return pushed > o.pushed;
  }
};

struct Sample {
  const Vec* value;
  bool fresh;
  double unused_energy;
};

struct Playout {
  Vec value;
  int64_t send_tick = -1, pushed = 0, stale_dropped = 0;
  int wave_width;
  std::priority_queue<Pending, std::vector<Pending>, std::greater<Pending>> pending;

  Playout(int width, int wave) : value(width, 0.0), wave_width(wave) {}

  void push(int64_t release, int64_t send, const Vec& payload) {
    pending.push(Pending{release, send, pushed++, payload});
  }

  Sample take(int64_t tick) {
    const int64_t before = send_tick;
    double unused = 0.0;
    while (!pending.empty() && pending.top().release <= tick) {
      Pending top = pending.top();
      pending.pop();
      if (top.send > send_tick) {
        if (send_tick != before && wave_width)  // adopted now, never used
          unused += 0.5 * dot(value.data(), value.data(), wave_width);
        value = std::move(top.payload);
        send_tick = top.send;
      } else {
        ++stale_dropped;
      }
    }
    return Sample{&value, send_tick != before, unused};
  }
};

// A port's loss policy, as wavebed.core.loss.LossPolicy; out_of(x, out) is the port's
// returned wave for the incoming x.
struct Reconstructor {
  int policy;
  double budget = 0.0;

  void feed(double unused) {
    if (std::isfinite(unused)) budget += unused;
  }

  template <class Out>
  void wave(Vec& held, Out out_of) {
    const int n = static_cast<int>(held.size());
    if (policy == ZERO) {
      std::fill(held.begin(), held.end(), 0.0);
      return;
    }
    if (policy == HOLD) return;
    const double energy = 0.5 * dot(held.data(), held.data(), n);
    double alpha = port_scale(held, out_of);
    if (energy > 0.0) alpha = py_min(alpha, std::sqrt(budget / energy));
    budget = py_max(0.0, budget - alpha * alpha * energy);
    for (double& x : held) x = alpha * x;
  }

  // wavebed.core.loss.port_scale: the largest α in [0, 1] that gives away no energy.
  template <class Out>
  static double port_scale(const Vec& held, Out out_of) {
    const int n = static_cast<int>(held.size());
    Vec zero(n, 0.0), c(n), u(n);
    out_of(zero, c);
    out_of(held, u);
    for (int i = 0; i < n; ++i) u[i] = u[i] - c[i];
    const double a = dot(u.data(), u.data(), n) - dot(held.data(), held.data(), n);
    const double b = 2.0 * dot(u.data(), c.data(), n);
    const double cc = dot(c.data(), c.data(), n);
    if (a + b + cc >= 0.0) return 1.0;
    const double s = std::sqrt(py_max(b * b - 4.0 * a * cc, 0.0));
    const double root = b <= 0.0 ? 2.0 * cc / (s - b) : (b + s) / (-2.0 * a);
    return py_max(0.0, py_min(1.0, root));
  }
};

}  // namespace wavebed
