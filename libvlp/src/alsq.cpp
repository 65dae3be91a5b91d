// Static positioning by the paper's ALSQ (Eqs. 13-21) or Levenberg-Marquardt, with a
// global grid initial guess, HDOP (Eqs. 24-27) and chi-square outlier rejection.
#include "vlp/alsq.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <numbers>
#include <numeric>
#include <cmath>
#include <cstdio>
#include <string>

#include "vlp/config_error.hpp"
#include "vlp/lambertian.hpp"

namespace vlp {

std::string_view to_string(FixStatus s) {
  switch (s) {
    case FixStatus::ok: return "ok";
    case FixStatus::outliers_dropped: return "outliers_dropped";
    case FixStatus::ambiguous: return "ambiguous";
    case FixStatus::too_few_leds: return "too_few_leds";
    case FixStatus::no_convergence: return "no_convergence";
    case FixStatus::bad_input: return "bad_input";
    case FixStatus::inconsistent: return "inconsistent";
    case FixStatus::outside_room: return "outside_room";
  }
  return "unknown";
}

void AlsqConfig::validate() const {
  const auto fail = [](const char* key, const char* message) {
    throw ConfigError("AlsqConfig", 0, key, message);
  };
  if (!(lambda1 > 1.0) || !std::isfinite(lambda1)) fail("lambda1", "must be finite and > 1 (Eq. 21)");
  if (!(lambda2 > 0.0 && lambda2 < 1.0)) fail("lambda2", "must be in (0, 1) (Eq. 21)");
  if (!(initial_lr > 0.0) || !std::isfinite(initial_lr)) fail("initial_lr", "must be finite and > 0");
  if (!(max_lr >= initial_lr)) fail("max_lr", "must be >= initial_lr");
  if (max_iterations < 1) fail("max_iterations", "must be >= 1");
  if (!(tolerance_m > 0.0) || !std::isfinite(tolerance_m)) fail("tolerance_m", "must be finite and > 0");
  if (!(grid_step_m > 0.0) || !std::isfinite(grid_step_m)) fail("grid_step_m", "must be finite and > 0");
  if (grid_candidates < 1) fail("grid_candidates", "must be >= 1");
  if (!(default_variance > 0.0) || !std::isfinite(default_variance))
    fail("default_variance", "must be finite and > 0");
  if (!(outlier_probability > 0.0 && outlier_probability < 1.0))
    fail("outlier_probability", "must be in (0, 1)");
  if (estimate_tilt && solve_height) fail("estimate_tilt", "cannot be combined with solve_height");
  // Narrower than a micro-radian the prior's weight 1 / sigma^2 swamps the normal equations.
  if (!(tilt_prior_sigma >= 1e-6 && tilt_prior_sigma <= 1.0)) fail("tilt_prior_sigma", "must be a slope in [1e-6, 1]");
  if (!(common_gain_sigma >= 0.0 && common_gain_sigma < 1.0))
    fail("common_gain_sigma", "must be in [0, 1) (a relative standard deviation; 0: none)");
  if (!(rival_probability > 0.0 && rival_probability <= 1.0)) fail("rival_probability", "must be in (0, 1]");
  if (!(shadow_probability >= 0.0 && shadow_probability < 1.0)) fail("shadow_probability", "must be in [0, 1)");
  if (!(max_shadow_sigma_m >= 0.0 && std::isfinite(max_shadow_sigma_m)))
    fail("max_shadow_sigma_m", "must be a finite distance >= 0");
  if (!(outside_room_margin_m >= 0.0) || !std::isfinite(outside_room_margin_m))
    fail("outside_room_margin_m", "must be finite and >= 0");
  if (!(max_wall_allowance_m >= 0.0) || !std::isfinite(max_wall_allowance_m))
    fail("max_wall_allowance_m", "must be finite and >= 0");
}

namespace {

// One LED in use: its measured RSS and weight 1 / R_ii (Eqs. 15, 22).
struct Obs {
  const Led* led;
  std::size_t index;
  double rss;
  double w;
};

template <int D> using State = Eigen::Matrix<double, D, 1>;
template <int D> using Normal = Eigen::Matrix<double, D, D>;

// The measurement model over the LEDs in use; state [x, y] at the receiver height
// (2-D, the receiver's normal known), [x, y, z], or [x, y, tx, ty] (2-D with the tilt
// slopes of the normal, under a prior of weight tilt_w about the map's normal: level, or
// the roll and pitch the map gives). With gain_var > 0 a gain common to all LEDs,
// exp(gamma) with gamma ~ N(0, gain_var), is a further unknown, eliminated in closed
// form: its regressor is the measured RSS (dP/dgamma = P), so R = W^-1 + gain_var P P^T
// and R^-1 follows by Sherman-Morrison. With
// u = sum w P h, s = sum w P^2, a = sum w P dz and q = s + 1 / gain_var:
// N = sum w h h^T - u u^T / q, g = sum w h dz - u a / q, chi2 = sum w dz^2 - a^2 / q.
template <int D>
struct Problem {
  const std::vector<Obs>& obs;
  double receiver_order;
  double height_m;
  Eigen::Vector3d normal;  // D = 2, 3; D = 4: the tilt prior's mean
  double tilt_w = 0.0;     // D = 4: 1 / tilt_prior_sigma^2
  double gain_var = 0.0;   // common_gain_sigma^2; 0: no common gain

  Eigen::Vector2d prior_tilt() const { return {normal.x() / normal.z(), normal.y() / normal.z()}; }

  Eigen::Vector3d point(const State<D>& s) const {
    if constexpr (D == 3) return s;
    else return {s[0], s[1], height_m};
  }

  // H of Eq. 13 (rows from Eq. 12 via rss_with_gradient), misclosure dz of Eq. 14, whitened
  // by R^-1 and accumulated into N = H^T R^-1 H, g = H^T R^-1 dz, chi2 = dz^T R^-1 dz (the
  // tilt prior enters as two pseudo-observations tx = ty = 0). False when the receiver is
  // not below every LED in use (no model there).
  bool linearize(const State<D>& s, Normal<D>& N, State<D>& g, double& chi2) const {
    N.setZero();
    g.setZero();
    chi2 = 0.0;
    const Eigen::Vector3d r = point(s);
    if (!r.allFinite() || !s.allFinite()) return false;
    Eigen::Vector3d n = normal;
    Eigen::Matrix<double, 3, 2> dn;
    if constexpr (D == 4) {
      n = slope_normal(s[2], s[3]);
      dn = slope_normal_jacobian(s[2], s[3]);
    }
    State<D> u = State<D>::Zero();
    double s_gain = 0.0, a_gain = 0.0;
    for (const Obs& o : obs) {
      const RssGradient p = rss_with_gradient(*o.led, receiver_order, r, n);
      if (!(p.rss > 0.0)) return false;
      State<D> h;
      if constexpr (D == 4) h << p.d_position.head<2>(), dn.transpose() * p.d_normal;
      else h = p.d_position.template head<D>();
      const double dz = o.rss - p.rss;
      N.noalias() += (o.w * h) * h.transpose();
      g.noalias() += (o.w * dz) * h;
      chi2 += o.w * dz * dz;
      if (gain_var > 0.0) {
        u.noalias() += (o.w * o.rss) * h;
        s_gain += o.w * o.rss * o.rss;
        a_gain += o.w * o.rss * dz;
      }
    }
    if (gain_var > 0.0) {
      const double q = s_gain + 1.0 / gain_var;
      N.noalias() -= (u / q) * u.transpose();
      g.noalias() -= (a_gain / q) * u;
      chi2 -= a_gain * a_gain / q;
    }
    if constexpr (D == 4) {
      N(2, 2) += tilt_w;
      N(3, 3) += tilt_w;
      const Eigen::Vector2d d = s.template tail<2>() - prior_tilt();
      g.template tail<2>() -= tilt_w * d;
      chi2 += tilt_w * d.squaredNorm();
    }
    return true;
  }

  // Per LED: misclosure and redundancy number at s (Fix::residual, Fix::redundancy).
  // With a common gain, both are those of the problem with gamma as an unknown: the
  // misclosure less gamma^ P (gamma^ = a / q at the solution, where the step in s is 0),
  // the redundancy 1 - w a_i^T N_a^-1 a_i with a_i = (h_i, P_i) and N_a^-1 by blocks
  // (cov the inverse of the reduced N above).
  void residuals(const State<D>& s, const Normal<D>& cov, Fix& fix) const {
    const Eigen::Vector3d r = point(s);
    Eigen::Vector3d n = normal;
    Eigen::Matrix<double, 3, 2> dn;
    if constexpr (D == 4) {
      n = slope_normal(s[2], s[3]);
      dn = slope_normal_jacobian(s[2], s[3]);
    }
    std::vector<State<D>> hs;
    std::vector<double> dzs;
    State<D> u = State<D>::Zero();
    double s_gain = 0.0, a_gain = 0.0;
    for (const Obs& o : obs) {
      const RssGradient p = rss_with_gradient(*o.led, receiver_order, r, n);
      State<D> h;
      if constexpr (D == 4) h << p.d_position.head<2>(), dn.transpose() * p.d_normal;
      else h = p.d_position.template head<D>();
      hs.push_back(h);
      dzs.push_back(o.rss - p.rss);
      u.noalias() += (o.w * o.rss) * h;
      s_gain += o.w * o.rss * o.rss;
      a_gain += o.w * o.rss * dzs.back();
    }
    const double q = gain_var > 0.0 ? s_gain + 1.0 / gain_var : 0.0;
    const double gamma = q > 0.0 ? a_gain / q : 0.0;
    const State<D> cov_u = cov * u;
    for (std::size_t k = 0; k < obs.size(); ++k) {
      const Obs& o = obs[k];
      const State<D>& h = hs[k];
      double leverage = h.dot(cov * h);
      if (q > 0.0)
        leverage += -2.0 * o.rss * h.dot(cov_u) / q + o.rss * o.rss * (1.0 / q + u.dot(cov_u) / (q * q));
      const auto i = static_cast<Eigen::Index>(o.index);
      fix.residual[i] = dzs[k] - gamma * o.rss;
      fix.redundancy[i] = 1.0 - o.w * leverage;
    }
  }
};

template <int D>
State<D> start_state(const Eigen::Vector3d& p) {
  if constexpr (D == 4) return State<D>(p.x(), p.y(), 0.0, 0.0);
  else return p.head<D>();
}

struct Refined {
  Eigen::Vector3d position = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector2d tilt = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  double chi2 = std::numeric_limits<double>::infinity();
  int iterations = 0;
  bool converged = false;
  // The best other local minimum the race found, if distinct (a mirror image of the
  // solution across a line of symmetry of the lamps).
  Eigen::Vector3d rival = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector2d rival_tilt = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  double rival_chi2 = std::numeric_limits<double>::infinity();
};

template <int D>
bool solve_normal(const Normal<D>& N, const State<D>& g, State<D>& dx) {
  const Eigen::LDLT<Normal<D>> ldlt(N);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || !(ldlt.rcond() > 1e-15)) return false;
  dx = ldlt.solve(g);
  return dx.allFinite();
}

// One refinement from one start, resumable so that several starts can be raced.
// ALSQ: Eq. 20 divides H by lr, which by itself makes Eq. 17 return lr * dx; Eq. 19
// multiplies by lr again. We take the reading that converges: the applied step is
// lr * dx with dx the plain Gauss-Newton correction of Eq. 17 (lr entering once, i.e.
// Eq. 19 with the H of Eq. 13), lr adapted by Eq. 21 on the weighted misclosure norm
// ||R^-1/2 dz|| (the paper's ||dz|| when R = C_R I) and capped at max_lr. Where the
// Gauss-Newton curvature is poor (below an LED, whose gradient vanishes there) a fixed lr
// overshoots and the iterate oscillates about the minimum; two additions stop that:
// a step that makes the misclosure grow is undone as well as shrinking lr (the "bold
// driver" reading of Eq. 21), and a correction that reverses the previous one also
// shrinks lr (an oscillation symmetric about the minimum leaves ||dz|| unchanged).
// LM: Nielsen's damping update (Madsen, Nielsen & Tingleff 2004, Alg. 3.16), mu starting
// at 1e-3 max(diag N), a step kept when the gain ratio is > 0.
// Both stop when the applied step is below tolerance_m, or at max_iterations.
template <int D>
class Refinement {
 public:
  Refinement(const Problem<D>& P, const Eigen::Vector3d& start, const AlsqConfig& c)
      : P_(P), c_(c), s_(start_state<D>(start)), lr_(c.initial_lr) {
    if constexpr (D == 4) s_.template tail<2>() = P_.prior_tilt();
    failed_ = !P_.linearize(s_, N_, g_, chi2_);
    if (!failed_) mu_ = 1e-3 * N_.diagonal().maxCoeff();
  }

  // Iterates until converged, failed or iterations() == limit.
  void run(int limit) {
    while (!failed_ && !converged_ && iterations_ < limit) {
      ++iterations_;
      failed_ = !(c_.solver == SolverKind::lm ? lm_step() : alsq_step());
    }
  }

  Refined result() const {
    Refined r;
    r.iterations = iterations_;
    if (failed_) return r;
    r.position = P_.point(s_);
    if constexpr (D == 4) r.tilt = s_.template tail<2>();
    r.chi2 = chi2_;
    r.converged = converged_;
    return r;
  }

 private:
  bool alsq_step() {
    State<D> dx;
    if (!solve_normal<D>(N_, g_, dx)) return false;  // Eq. 17
    const State<D> step = lr_ * dx;                   // Eq. 19 with H of Eq. 13
    if (!P_.linearize(s_ + step, N_next_, g_next_, chi2_next_) || chi2_next_ > chi2_) {
      lr_ *= c_.lambda2;  // Eq. 21, misclosure grew (or the step left the model): retry shorter
    } else {
      if (dx.dot(previous_) < 0.0) lr_ *= c_.lambda2;
      else if (chi2_next_ < chi2_) lr_ = std::min(c_.lambda1 * lr_, c_.max_lr);  // Eq. 21
      previous_ = dx;
      accept(step);
    }
    converged_ = step.norm() < c_.tolerance_m;
    return true;
  }

  bool lm_step() {
    State<D> h;
    if (!solve_normal<D>(N_ + mu_ * Normal<D>::Identity(), g_, h)) return false;
    const double predicted = h.dot(mu_ * h + g_);
    const bool valid = P_.linearize(s_ + h, N_next_, g_next_, chi2_next_);
    const double rho = valid && predicted > 0.0 ? (chi2_ - chi2_next_) / predicted : -1.0;
    if (rho > 0.0) {
      accept(h);
      const double t = 2.0 * rho - 1.0;
      mu_ *= std::max(1.0 / 3.0, 1.0 - t * t * t);
      nu_ = 2.0;
    } else {
      mu_ *= nu_;
      nu_ *= 2.0;
    }
    converged_ = h.norm() < c_.tolerance_m;
    return true;
  }

  void accept(const State<D>& step) {
    s_ += step;
    N_ = N_next_;
    g_ = g_next_;
    chi2_ = chi2_next_;
  }

  const Problem<D>& P_;
  const AlsqConfig& c_;
  State<D> s_;
  Normal<D> N_, N_next_;
  State<D> g_, g_next_, previous_ = State<D>::Zero();
  double chi2_ = 0.0, chi2_next_ = 0.0;
  double lr_;
  double mu_ = 0.0, nu_ = 2.0;
  int iterations_ = 0;
  bool converged_ = false;
  bool failed_ = false;
};

// Iterations every start gets before the best of them is run to the end: enough to reach
// the bottom of its basin from a grid point, few enough that a start in a wrong basin
// (which may wander for max_iterations) costs little. 3-D needs more: convergence along
// the curved height-range valley is slow.
template <int D> constexpr int kRaceIterations = D == 3 ? 24 : 8;
// 3-D has a start per height level, most of them far from the answer: after the first
// kProbeIterations only the kKeep best starts race on (successive halving). On 24000
// noisy 3-D fixes in four rooms this was as accurate as racing every start (RMSE equal
// or lower per room, as many gross errors) and took the paper-room fix from 54 to 33 us;
// keeping one start after 4 iterations was not.
template <int D> constexpr int kProbeIterations = D == 3 ? 4 : kRaceIterations<D>;
constexpr std::size_t kKeep = 2;

}  // namespace

// Noiseless RSS of every LED at the points of a regular grid over the room: at the
// receiver height in 2-D, on a few levels from the floor to just below the lowest LED
// in 3-D. Point-major, so one point's LEDs are contiguous.
struct PositionSolver::Grid {
  int nx = 0, ny = 0, nz = 0;
  std::vector<Eigen::Vector3d> points;
  std::vector<double> rss;
  std::size_t n_leds = 0;

  Grid(const RoomMap& map, const AlsqConfig& c) : n_leds(map.leds.size()) {
    // At most kMaxPerSide points a side, so that a hall costs no more than a room; a
    // coarser step there still samples every basin, whose size follows the LED spacing.
    constexpr double kMaxPerSide = 400.0;
    const double step =
        std::max(c.grid_step_m, std::max(map.size_m.x(), map.size_m.y()) / (kMaxPerSide - 1.0));
    const auto count = [&](double extent) {
      return std::max(2, static_cast<int>(std::ceil(extent / step - 1e-9)) + 1);
    };
    nx = count(map.size_m.x());
    ny = count(map.size_m.y());
    std::vector<double> z_levels{map.receiver.height_m};
    if (c.solve_height) {
      double lowest = std::numeric_limits<double>::infinity();
      for (const Led& led : map.leds) lowest = std::min(lowest, led.position_m.z());
      // Height is less observable than x, y: levels twice as far apart.
      double top = lowest - step;
      if (!(top > 0.0)) top = 0.5 * lowest;
      const int levels = std::max(2, static_cast<int>(std::ceil(top / (2.0 * step))) + 1);
      z_levels.clear();
      for (int k = 0; k < levels; ++k) z_levels.push_back(top * k / (levels - 1));
    }
    nz = static_cast<int>(z_levels.size());
    points.reserve(static_cast<std::size_t>(nx) * ny * nz);
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i)
          points.emplace_back(map.size_m.x() * i / (nx - 1), map.size_m.y() * j / (ny - 1), z_levels[k]);
    rss.reserve(points.size() * n_leds);
    for (const Eigen::Vector3d& p : points)
      for (const Led& led : map.leds)
        rss.push_back(vlp::rss(led, map.receiver.lambertian_order, p, map.receiver.normal));
  }

  // Starting points, best first. 2-D: the up to `wanted` grid points with the smallest
  // weighted misclosure among the grid's local minima, one per basin of the cost surface.
  // 3-D: the best point of every height level; height and range trade off along a narrow
  // curved valley that coarse levels do not resolve into local minima, so each level
  // gets its own start.
  std::vector<Eigen::Vector3d> candidates(const std::vector<Obs>& obs, int wanted) const {
    std::vector<double> cost(points.size());
    for (std::size_t p = 0; p < points.size(); ++p) {
      const double* predicted = &rss[p * n_leds];
      double chi2 = 0.0;
      for (const Obs& o : obs) {
        const double dz = o.rss - predicted[o.index];
        chi2 += o.w * dz * dz;
      }
      cost[p] = chi2;
    }
    const std::size_t level = static_cast<std::size_t>(nx) * ny;
    std::vector<std::pair<double, std::size_t>> picks;
    if (nz > 1) {
      for (int k = 0; k < nz; ++k) {
        const auto first = cost.begin() + static_cast<std::ptrdiff_t>(k * level);
        const auto best = std::min_element(first, first + static_cast<std::ptrdiff_t>(level));
        picks.emplace_back(*best, static_cast<std::size_t>(best - cost.begin()));
      }
      std::sort(picks.begin(), picks.end());
    } else {
      const std::size_t sy = nx;
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          const std::size_t p = i + j * sy;
          const double v = cost[p];
          // All eight neighbours: with only the four axis neighbours, a valley running
          // diagonally to the grid yields a local "minimum" at every grid step along it, and
          // those copies of one basin crowd the true basin out of the candidates.
          bool minimum = true;
          for (int dj = -1; dj <= 1 && minimum; ++dj)
            for (int di = -1; di <= 1 && minimum; ++di) {
              const int a = i + di, b = j + dj;
              if ((di != 0 || dj != 0) && a >= 0 && a < nx && b >= 0 && b < ny &&
                  cost[static_cast<std::size_t>(a + b * nx)] < v)
                minimum = false;
            }
          if (!minimum) continue;
          picks.emplace_back(v, p);
        }
      const std::size_t keep = std::min<std::size_t>(picks.size(), wanted);
      std::partial_sort(picks.begin(), picks.begin() + static_cast<std::ptrdiff_t>(keep), picks.end());
      picks.resize(keep);
    }
    std::vector<Eigen::Vector3d> out;
    out.reserve(picks.size());
    for (const auto& pick : picks) out.push_back(points[pick.second]);
    return out;
  }
};

namespace {

// The best refinement over the starts (the given initial point, or the grid candidates):
// each start is iterated a little, then the one with the smallest misclosure is finished.
// Misclosure, not convergence, decides: a start that wanders off to where every RSS is
// nearly flat can stall there (its steps shrink below the tolerance) with a huge misclosure.
template <int D>
Refined estimate(const Problem<D>& P, const std::vector<Eigen::Vector3d>& starts, const AlsqConfig& c) {
  if (starts.size() == 1) {
    Refinement<D> only(P, starts.front(), c);
    only.run(c.max_iterations);
    return only.result();
  }
  std::vector<Refinement<D>> race;
  race.reserve(starts.size());
  for (const Eigen::Vector3d& start : starts) {
    race.emplace_back(P, start, c);
    race.back().run(std::min(kProbeIterations<D>, c.max_iterations));
  }
  const auto chi2 = [&](std::size_t i) { return race[i].result().chi2; };
  std::vector<std::size_t> order(race.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  if (kProbeIterations<D> < kRaceIterations<D> && order.size() > kKeep) {
    std::partial_sort(order.begin(), order.begin() + kKeep, order.end(),
                      [&](std::size_t a, std::size_t b) { return chi2(a) < chi2(b); });
    order.resize(kKeep);
    for (std::size_t i : order) race[i].run(std::min(kRaceIterations<D>, c.max_iterations));
  }
  const std::size_t best =
      *std::min_element(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return chi2(a) < chi2(b); });
  race[best].run(c.max_iterations);
  Refined out = race[best].result();
  for (const std::size_t i : order) {
    if (i == best) continue;
    race[i].run(c.max_iterations);
    const Refined r = race[i].result();
    if (r.converged && r.chi2 < out.rival_chi2 && (r.position - out.position).head<2>().norm() > 0.02) {
      out.rival = r.position;
      out.rival_tilt = r.tilt;
      out.rival_chi2 = r.chi2;
    }
  }
  return out;
}

// Eq. 25 at the solution, and HDOP by Eqs. 24, 26, 27 with sigma^2 = mean R_ii.
template <int D>
void finish(const Problem<D>& P, Fix& fix) {
  Normal<D> N;
  State<D> g;
  double chi2 = 0.0;
  State<D> s;
  if constexpr (D == 4) s << fix.position_m.head<2>(), fix.tilt;
  else s = fix.position_m.head<D>();
  if (!P.linearize(s, N, g, chi2)) return;
  const Eigen::LDLT<Normal<D>> ldlt(N);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return;
  const Normal<D> cov = ldlt.solve(Normal<D>::Identity());  // P = (H^T R^-1 H)^-1, Eq. 25
  constexpr int kPos = D == 4 ? 2 : D;  // the tilt's share of the uncertainty stays in the xy block
  fix.covariance.setZero();
  fix.covariance.topLeftCorner<kPos, kPos>() = cov.template topLeftCorner<kPos, kPos>();
  P.residuals(s, cov, fix);
  double sigma2 = 0.0;
  for (const Obs& o : P.obs) sigma2 += 1.0 / o.w;
  sigma2 /= static_cast<double>(P.obs.size());
  // Eq. 26 as printed: Q_P = P / sigma^2 = (H^T Q_R^-1 H)^-1 (the text before it omits the
  // inverse); Eq. 27: HDOP = sqrt((Q_P)_11 + (Q_P)_22).
  fix.hdop = std::sqrt((cov(0, 0) + cov(1, 1)) / sigma2);
  fix.chi2 = chi2;
}

std::string format_g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

}  // namespace

PositionSolver::PositionSolver(RoomMap map, AlsqConfig config)
    : map_(std::move(map)), config_(config) {
  config_.validate();
  if (map_.leds.empty()) throw ConfigError("AlsqConfig", 0, "map", "the map has no LEDs");
  grid_ = std::make_shared<const Grid>(map_, config_);
  chi2_limit_.assign(map_.leds.size() + 1, std::numeric_limits<double>::infinity());
  for (std::size_t dof = 1; dof <= map_.leds.size(); ++dof)
    chi2_limit_[dof] = chi_square_quantile(config_.outlier_probability, static_cast<int>(dof));
}

namespace {

template <int D>
Fix solve_dim(const RoomMap& map, const AlsqConfig& c, const std::vector<double>& chi2_limit,
              bool scaleless, std::vector<Obs> obs, const std::optional<Eigen::Vector3d>& initial,
              const auto& grid_candidates) {
  // With the tilt estimated, its prior's two pseudo-observations make up for its two
  // unknowns: the LEDs needed and the residual test's degrees of freedom are those of 2-D.
  constexpr std::size_t unknowns = D == 4 ? 2 : D;
  Fix fix;
  const double order = map.receiver.lambertian_order;
  const double height = map.receiver.height_m;
  const double tilt_w = 1.0 / (c.tilt_prior_sigma * c.tilt_prior_sigma);
  // The common gain's prior is relative, the weights absolute: without a scale for R
  // (C_R I) the two do not compare.
  const double gain_var = scaleless ? 0.0 : c.common_gain_sigma * c.common_gain_sigma;
  const auto problem = [&](const std::vector<Obs>& o) {
    return Problem<D>{o, order, height, map.receiver.normal, tilt_w, gain_var};
  };
  const auto starts_for = [&](const std::vector<Obs>& o) {
    if (initial) return std::vector<Eigen::Vector3d>{*initial};
    return grid_candidates(o);
  };
  const auto solve_subset = [&](const std::vector<Obs>& o) {
    return estimate<D>(problem(o), starts_for(o), c);
  };
  // The fits that read an LED as shadowed (below) need their place to a micrometre, not
  // to tolerance_m: ALSQ converges linearly, and the last digits cost a third of the time.
  AlsqConfig shadowed_config = c;
  shadowed_config.tolerance_m = std::max(c.tolerance_m, 1e-6);
  const auto solve_shadowed = [&](const std::vector<Obs>& o) {
    return estimate<D>(problem(o), starts_for(o), shadowed_config);
  };
  const auto n_leds = static_cast<Eigen::Index>(map.leds.size());
  fix.residual = Eigen::VectorXd::Constant(n_leds, std::numeric_limits<double>::quiet_NaN());
  fix.redundancy = fix.residual;

  Refined best = solve_subset(obs);
  fix.iterations = best.iterations;
  if (!best.converged) {
    fix.position_m = best.position;
    fix.tilt = best.tilt;
    fix.status = FixStatus::no_convergence;
    fix.message = "no convergence within " + std::to_string(c.max_iterations) + " iterations";
    if (std::isfinite(best.chi2)) finish<D>(problem(obs), fix);
    for (const Obs& o : obs) fix.used.push_back(o.index);
    return fix;
  }

  const auto dof = [](const std::vector<Obs>& o) { return o.size() - unknowns; };
  const auto consistent = [&](const Refined& r, const std::vector<Obs>& o) {
    return r.chi2 <= chi2_limit[dof(o)];
  };
  std::string note;
  bool inconsistent = false;
  // Of an ambiguous drop: the fits leaving out other LEDs, the chosen one's chi2 and dof.
  std::vector<Refined> alternatives;
  double chosen_chi2 = std::numeric_limits<double>::quiet_NaN();
  std::size_t chosen_dof = 0;
  bool ambiguous = false;
  // A blocked LED reads below what the others say it should; one that reads above it is
  // kept (the model, not the light, is off there).
  const auto reads_low = [&](const Eigen::Vector3d& position, const Eigen::Vector2d& tilt,
                              const std::vector<Obs>& left_out) {
    const Eigen::Vector3d n = D == 4 ? slope_normal(tilt.x(), tilt.y()) : map.receiver.normal;
    return !c.reject_only_low || std::all_of(left_out.begin(), left_out.end(), [&](const Obs& o) {
             return o.rss < rss(*o.led, order, position, n);
           });
  };
  // The fit of a subset as a drop of `left_out` explains it: of its two minima (a mirror
  // pair, with three LEDs in a line) the ones where every LED left out reads low. Not
  // converged when neither does.
  const auto explaining = [&](Refined r, const std::vector<Obs>& left_out) {
    if (!r.converged) return r;
    const bool here = reads_low(r.position, r.tilt, left_out);
    const bool there = r.rival.allFinite() && reads_low(r.rival, r.rival_tilt, left_out);
    if (!here && !there) r.converged = false;
    if (!here && there) {
      r.position = r.rival;
      r.tilt = r.rival_tilt;
      r.chi2 = r.rival_chi2;
    }
    if (!here || !there) {
      r.rival.setConstant(std::numeric_limits<double>::quiet_NaN());
      r.rival_tilt.setConstant(std::numeric_limits<double>::quiet_NaN());
      r.rival_chi2 = std::numeric_limits<double>::infinity();
    }
    return r;
  };
  if (c.reject_outliers && !consistent(best, obs)) {
    const std::vector<Obs> all = obs;  // before any drop
    if (obs.size() < unknowns + 2) {
      inconsistent = true;
      note = "; residual test fails (chi2 " + format_g(best.chi2) + " > " + format_g(chi2_limit[dof(obs)]) +
             ") but too few LEDs to isolate an outlier";
    }
    // Leave each LED out in turn, keep the subset with the smallest misclosure; repeat
    // while the test fails and an LED can still be dropped.
    while (obs.size() >= unknowns + 2 && !consistent(best, obs)) {
      Refined best_subset;
      std::size_t worst = obs.size();
      std::vector<Obs> subset;
      std::vector<std::pair<std::size_t, Refined>> passing;  // leaving out obs[j] passes the test
      for (std::size_t j = 0; j < obs.size(); ++j) {
        subset = obs;
        subset.erase(subset.begin() + static_cast<std::ptrdiff_t>(j));
        const Refined r = explaining(solve_subset(subset), {obs[j]});
        if (r.converged && r.chi2 <= chi2_limit[dof(subset)]) passing.emplace_back(j, r);
        if (r.converged && r.chi2 < best_subset.chi2) {
          best_subset = r;
          worst = j;
        }
      }
      if (worst == obs.size()) break;
      // Another LED left out passes the test too: this frame cannot tell which is off
      // (with clean data the test's false alarms are mostly so). The suspects (of a first
      // drop) tell a track; the alternatives are kept for the covariance below. The
      // chosen subset passes as well, so this is the last drop.
      if (passing.size() > 1) {
        ambiguous = true;
        chosen_chi2 = best_subset.chi2;
        chosen_dof = dof(obs) - 1;
        for (const auto& [j, r] : passing) {
          if (fix.dropped.empty()) fix.suspects.push_back(obs[j].index);
          if (j != worst) alternatives.push_back(r);
        }
        std::sort(fix.suspects.begin(), fix.suspects.end());
        if (!fix.dropped.empty())
          note += "; then leaving out " + map.leds[obs[worst].index].id +
                  " or another LED passes the residual test: the outlier is not identifiable";
      }
      fix.dropped.push_back(obs[worst].index);
      obs.erase(obs.begin() + static_cast<std::ptrdiff_t>(worst));
      best = best_subset;
    }
    if (!fix.dropped.empty() && !consistent(best, obs)) {
      inconsistent = true;
      note = "; residual test still fails (chi2 " + format_g(best.chi2) + " > " +
             format_g(chi2_limit[dof(obs)]) + ")";
    }
    // Dropping one LED at a time follows one path; after two or more drops another set of
    // as many LEDs may pass the test too (with three of five lamps blocked, two of them and
    // a clear one fitted each other; two dimmed lamps of five, the three clear LEDs in a
    // line and their fit on the mirror). Tried: the sets that put back r of the LEDs
    // dropped and leave out r others instead, r = 1, 2, ..., at most kOtherSets fits (only
    // on frames with two or more drops).
    if (!inconsistent && !ambiguous && fix.dropped.size() >= 2) {
      constexpr std::size_t kOtherSets = 64;
      std::vector<Obs> dropped_obs;
      for (const Obs& o : all)
        if (std::find(fix.dropped.begin(), fix.dropped.end(), o.index) != fix.dropped.end())
          dropped_obs.push_back(o);
      const std::size_t k = dropped_obs.size();
      // Each set as the LEDs left out; generated in order of r until kOtherSets + 1 (one
      // more tells that some were left untried).
      std::vector<std::vector<Obs>> sets;
      for (std::size_t r = 1; r <= std::min(k, obs.size()) && sets.size() <= kOtherSets; ++r) {
        std::vector<bool> back(k, false), out(obs.size(), false);
        std::fill(back.begin(), back.begin() + static_cast<std::ptrdiff_t>(r), true);
        do {
          std::fill(out.begin(), out.end(), false);
          std::fill(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(r), true);
          do {
            std::vector<Obs> left;
            for (std::size_t j = 0; j < k; ++j)
              if (!back[j]) left.push_back(dropped_obs[j]);
            for (std::size_t j = 0; j < obs.size(); ++j)
              if (out[j]) left.push_back(obs[j]);
            sets.push_back(std::move(left));
          } while (sets.size() <= kOtherSets && std::prev_permutation(out.begin(), out.end()));
        } while (sets.size() <= kOtherSets && std::prev_permutation(back.begin(), back.end()));
      }
      const std::size_t tried = std::min(sets.size(), kOtherSets);
      std::string ids;  // of the first other set that passes
      int others = 0;
      std::vector<Obs> kept;
      for (std::size_t n = 0; n < tried; ++n) {
        kept.clear();
        for (const Obs& o : all)
          if (std::none_of(sets[n].begin(), sets[n].end(), [&](const Obs& l) { return l.index == o.index; }))
            kept.push_back(o);
        const Refined r = explaining(solve_subset(kept), sets[n]);
        if (!r.converged || !consistent(r, kept)) continue;
        alternatives.push_back(r);
        if (others++ == 0)
          for (const Obs& o : sets[n]) ids += (ids.empty() ? "" : ", ") + map.leds[o.index].id;
      }
      if (others > 0) {
        ambiguous = true;
        chosen_chi2 = best.chi2;
        chosen_dof = dof(obs);
        note += "; leaving out " + ids + (others > 1 ? " (or " + std::to_string(others - 1) + " other sets)" : "") +
                " instead passes the residual test too: the outliers are not identifiable";
      } else if (tried < sets.size()) {
        note += "; " + std::to_string(tried) + " other sets of " + std::to_string(k) +
                " LEDs left out tried, none passes; the rest were not";
      }
    }
  }

  fix.position_m = best.position;
  fix.tilt = best.tilt;
  fix.iterations = best.iterations;
  for (const Obs& o : obs) fix.used.push_back(o.index);
  std::sort(fix.used.begin(), fix.used.end());
  finish<D>(problem(obs), fix);
  // Eq. 25's P before the mixtures below add their spread (in m^2, whatever R's scale).
  const Eigen::Matrix3d a_priori = fix.covariance;
  // The likelihood ratio w = exp(-dchi2 / 2) of a fit of chi2 against the best's (chi2
  // in units of the variance factor when R = C_R I, estimated from the best's dof).
  const auto likelihood_ratio = [&](double chi2, double best_chi2, std::size_t best_dof) {
    const double d = static_cast<double>(best_dof);
    const double scale = scaleless ? (d > 0.0 ? std::max(best_chi2 / d, 1e-300) : 0.0) : 1.0;
    return scale > 0.0 ? std::exp(-0.5 * (chi2 - best_chi2) / scale) : 0.0;
  };
  // A second solution beyond the walls (the mirror of a fix near one) is no place the
  // receiver could be.
  const auto in_room = [&](const Eigen::Vector3d& q) {
    const double m = c.outside_room_margin_m;
    return q.x() >= -m && q.y() >= -m && q.x() <= map.size_m.x() + m && q.y() <= map.size_m.y() + m;
  };
  // Two minima that fit about equally well: the fix's covariance describes the mixture
  // of both about the better one, P + p2 d d^T with p2 = w / (1 + w), w the rival's
  // likelihood ratio.
  if (best.rival.allFinite() && std::isfinite(best.chi2)) {
    const double w = likelihood_ratio(best.rival_chi2, best.chi2, dof(obs));
    if (w > 1e-6) {
      const Eigen::Vector2d d = (best.rival - best.position).head<2>();
      // Two solutions, not one flat minimum (below an LED) seen twice: the point halfway
      // between them fits worse by more than the residual test allows.
      State<D> mid = start_state<D>(0.5 * (best.position + best.rival));
      if constexpr (D == 4) mid.template tail<2>() = 0.5 * (best.tilt + best.rival_tilt);
      Normal<D> N;
      State<D> g;
      double mid_chi2 = std::numeric_limits<double>::infinity();
      const bool apart = !problem(obs).linearize(mid, N, g, mid_chi2) ||
                         likelihood_ratio(mid_chi2, best.chi2, dof(obs)) < std::exp(-0.5 * chi2_limit[dof(obs)]);
      fix.covariance.topLeftCorner<2, 2>() += (w / (1.0 + w)) * d * d.transpose();
      note += "; a second solution at (" + format_g(best.rival.x()) + ", " + format_g(best.rival.y()) +
              ") m fits nearly as well (likelihood ratio " + format_g(w) + ")";
      if (apart && in_room(best.rival) && w / (1.0 + w) >= c.rival_probability) {
        ambiguous = true;
        note += ": the position is not identifiable";
      }
    }
  }
  // An ambiguous drop: the fix is one of several that pass, weighted the same way.
  if (!alternatives.empty() && std::isfinite(chosen_chi2)) {
    std::vector<double> w;
    double sum = 1.0;
    for (const Refined& r : alternatives) {
      w.push_back(likelihood_ratio(r.chi2, chosen_chi2, chosen_dof));
      sum += w.back();
    }
    for (std::size_t k = 0; k < alternatives.size(); ++k) {
      const Eigen::Vector2d d = (alternatives[k].position - best.position).head<2>();
      fix.covariance.topLeftCorner<2, 2>() += (w[k] / sum) * d * d.transpose();
    }
  }
  if (!fix.suspects.empty()) {
    std::string ids;
    for (const std::size_t i : fix.suspects) ids += (ids.empty() ? "" : ", ") + map.leds[i].id;
    note += "; leaving out any one of " + ids + " passes the residual test: the outlier is not identifiable";
  }
  // Outside the walls by more than the margin plus three of the fix's own standard
  // deviations along that axis: a fix near a wall may err across it. With R = C_R I
  // Eq. 25's P is in units of C_R, which has no scale (it gave fixes at (50, 50) m in a
  // 5 m room sds of tens of metres, and status ok): there it is scaled by the variance
  // factor chi2 / dof (dof >= 1: a fix needs one LED more than its unknowns).
  const double p_scale = scaleless ? fix.chi2 / static_cast<double>(dof(obs)) : 1.0;
  const Eigen::Matrix3d wall_covariance = fix.covariance + (p_scale - 1.0) * a_priori;
  const Eigen::Vector3d& p = fix.position_m;
  bool outside = !p.head<2>().allFinite();
  for (Eigen::Index k = 0; k < 2 && !outside; ++k) {
    const double beyond = std::max(-p[k], p[k] - map.size_m[k]);
    const double sd = std::sqrt(std::max(0.0, wall_covariance(k, k)));
    outside = beyond > c.outside_room_margin_m + std::min(3.0 * (std::isfinite(sd) ? sd : 0.0), c.max_wall_allowance_m);
  }
  // A fix that passes its test may still owe it to a shadow: with the tilt free, five
  // LEDs fitted one or two dimmed lamps 0.5-1.8 m from the truth, with status ok and a
  // covariance that held the truth 20 sd away. Each LED is read as shadowed in turn:
  // when the others then fit, at a place where that LED reads below their prediction
  // h, the posterior of that hypothesis against "no shadow" under the prior
  // shadow_probability is (Laplace's approximation of each fit's evidence, the shadowed
  // reading uniform on [0, h] as in the tracker's shadow test)
  //   log odds = log(p / (1 - p)) - (chi2_j - chi2) / 2 - (log|N_j| - log|N|) / 2
  //              + log(sqrt(2 pi R_jj) / h_j).
  // The covariance takes in every hypothesis at its posterior (the second moment about
  // this fix); the fix is ambiguous when one of them, outside the two fits' joint 95 %
  // region and inside the room, is at least rival_probability likely and the position's
  // sigma over them all exceeds max_shadow_sigma_m. R = C_R I gives no R_jj: not
  // weighed there.
  if (c.reject_outliers && c.shadow_probability > 0.0 && !scaleless && !outside && !inconsistent && !ambiguous &&
      std::isfinite(best.chi2) && obs.size() >= unknowns + 2) {
    // log|N| and the position block of N^-1 of a fit of o at r.
    const auto information = [&](const std::vector<Obs>& o, const Refined& r, Eigen::Matrix2d& cov) {
      const double nan = std::numeric_limits<double>::quiet_NaN();
      State<D> s;
      if constexpr (D == 4) s << r.position.head<2>(), r.tilt;
      else s = r.position.template head<D>();
      Normal<D> N;
      State<D> g;
      double chi2 = 0.0;
      if (!problem(o).linearize(s, N, g, chi2)) return nan;
      const Eigen::LDLT<Normal<D>> ldlt(N);
      if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return nan;
      cov = ldlt.solve(Normal<D>::Identity()).template topLeftCorner<2, 2>();
      return ldlt.vectorD().array().log().sum();
    };
    Eigen::Matrix2d C;
    const double log_det = information(obs, best, C);
    const double prior_log_odds = std::log(c.shadow_probability / (1.0 - c.shadow_probability));
    struct Hypothesis {
      std::size_t shadowed;
      Eigen::Vector3d position;
      double odds;
      bool apart;
    };
    std::vector<Hypothesis> hypotheses;
    double total = 1.0;  // "no shadow", the fix itself
    static const double kJoint95 = chi_square_quantile(0.05, 2);  // once: it bisects
    for (std::size_t j = 0; j < obs.size() && std::isfinite(log_det); ++j) {
      std::vector<Obs> others = obs;
      others.erase(others.begin() + static_cast<std::ptrdiff_t>(j));
      const Refined r = explaining(solve_shadowed(others), {obs[j]});
      if (!r.converged || !consistent(r, others)) continue;
      Eigen::Matrix2d C_j;
      const double log_det_j = information(others, r, C_j);
      if (!std::isfinite(log_det_j)) continue;
      const Eigen::Vector3d n = D == 4 ? slope_normal(r.tilt.x(), r.tilt.y()) : map.receiver.normal;
      const double h = rss(*obs[j].led, order, r.position, n);
      if (!(h > obs[j].rss)) continue;  // a shadow only takes light away
      const double log_odds = prior_log_odds - 0.5 * (r.chi2 - best.chi2) - 0.5 * (log_det_j - log_det) +
                              0.5 * std::log(2.0 * std::numbers::pi / obs[j].w) - std::log(h);
      const Eigen::Vector2d d = (r.position - best.position).head<2>();
      const Eigen::LDLT<Eigen::Matrix2d> joint(Eigen::Matrix2d(C + C_j));
      const bool apart = joint.info() == Eigen::Success && d.dot(joint.solve(d)) > kJoint95;
      hypotheses.push_back(
          {obs[j].index, r.position, std::exp(std::min(log_odds, 700.0)), apart && in_room(r.position)});
      total += hypotheses.back().odds;
    }
    const Hypothesis* likeliest = nullptr;
    for (const Hypothesis& H : hypotheses) {
      const Eigen::Vector2d d = (H.position - best.position).template head<2>();
      fix.covariance.topLeftCorner<2, 2>() += (H.odds / total) * d * d.transpose();
      if (H.apart && H.odds / total >= c.rival_probability && (!likeliest || H.odds > likeliest->odds)) likeliest = &H;
    }
    const Eigen::Matrix2d mixture = fix.covariance.topLeftCorner<2, 2>();
    const double sigma_m = std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(mixture).eigenvalues().maxCoeff());
    if (likeliest && sigma_m > c.max_shadow_sigma_m) {
      ambiguous = true;
      note += "; read as shadowed, " + map.leds[likeliest->shadowed].id + " lets the others fit (" +
              format_g(likeliest->position.x()) + ", " + format_g(likeliest->position.y()) + ") m (probability " +
              format_g(likeliest->odds / total) + "; position sigma " + format_g(sigma_m) +
              " m): the position is not identifiable";
    }
  }
  if (outside) {
    fix.status = FixStatus::outside_room;
    fix.message = "converged to (" + format_g(p.x()) + ", " + format_g(p.y()) +
                  ") m, outside the room by more than its uncertainty allows" + note;
  } else if (inconsistent) {
    fix.status = FixStatus::inconsistent;
    fix.message = "converged with " + std::to_string(obs.size()) + " LEDs" + note;
  } else if (fix.dropped.empty()) {
    fix.status = ambiguous ? FixStatus::ambiguous : FixStatus::ok;
    fix.message = "converged in " + std::to_string(fix.iterations) + " iterations with " +
                  std::to_string(obs.size()) + " LEDs" + note;
  } else {
    fix.status = ambiguous ? FixStatus::ambiguous : FixStatus::outliers_dropped;
    std::string ids;
    for (std::size_t i : fix.dropped) ids += (ids.empty() ? "" : ", ") + map.leds[i].id;
    fix.message = "dropped outlier LED(s) " + ids + "; converged with " + std::to_string(obs.size()) +
                  " LEDs" + note;
  }
  // After the statuses: a wider ellipse does not move a fix back inside the walls.
  if (c.scale_covariance_by_residuals && dof(obs) > 0) {
    const double variance_factor = fix.chi2 / static_cast<double>(dof(obs));
    if (variance_factor > 1.0) fix.covariance *= variance_factor;
  }
  return fix;
}

}  // namespace

Fix PositionSolver::solve(const Eigen::VectorXd& rss, const Eigen::VectorXd& sigma,
                          const std::optional<Eigen::Vector3d>& initial) const {
  Fix fix;
  const std::size_t n = map_.leds.size();
  if (static_cast<std::size_t>(rss.size()) != n) {
    fix.message = "rss has " + std::to_string(rss.size()) + " entries, the map has " + std::to_string(n) + " LEDs";
    return fix;
  }
  if (sigma.size() != 0 && static_cast<std::size_t>(sigma.size()) != n) {
    fix.message = "sigma has " + std::to_string(sigma.size()) + " entries, expected 0 or " + std::to_string(n);
    return fix;
  }
  const bool height = config_.solve_height;
  const bool tilt = config_.estimate_tilt;
  if (initial && !(height ? initial->allFinite() : initial->head<2>().allFinite())) {
    fix.message = "initial position is not finite";
    return fix;
  }

  std::vector<Obs> obs;
  obs.reserve(n);
  bool scaleless = true;  // R = C_R I: chi2 is known only up to the variance factor
  for (std::size_t i = 0; i < n; ++i) {
    const double P = rss[static_cast<Eigen::Index>(i)];
    if (!(std::isfinite(P) && P > 0.0)) continue;
    double variance = config_.default_variance;  // Eq. 15
    if (sigma.size() != 0) {
      const double s = sigma[static_cast<Eigen::Index>(i)];
      if (usable_sigma(s)) {
        variance = s * s;  // Eq. 22
        scaleless = false;
      }
    }
    obs.push_back({&map_.leds[i], i, P, 1.0 / variance});
  }
  const std::size_t needed = height ? 4 : 3;
  if (obs.size() < needed) {
    fix.status = FixStatus::too_few_leds;
    fix.message = std::to_string(obs.size()) + " LEDs with a finite positive RSS, " +
                  std::to_string(needed) + " needed" + (height ? " in 3-D" : " in 2-D");
    for (const Obs& o : obs) fix.used.push_back(o.index);
    return fix;
  }

  std::optional<Eigen::Vector3d> start = initial;
  if (start && !height) start->z() = map_.receiver.height_m;
  const auto candidates = [this](const std::vector<Obs>& o) {
    return grid_->candidates(o, config_.grid_candidates);
  };
  if (height) return solve_dim<3>(map_, config_, chi2_limit_, scaleless, std::move(obs), start, candidates);
  if (tilt) return solve_dim<4>(map_, config_, chi2_limit_, scaleless, std::move(obs), start, candidates);
  return solve_dim<2>(map_, config_, chi2_limit_, scaleless, std::move(obs), start, candidates);
}

}  // namespace vlp
