#include "vlp/ekf.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

#include "vlp/config_error.hpp"
#include "vlp/lambertian.hpp"

namespace vlp {

namespace {

// z^2 such that P(chi^2_1 > z^2) = p, i.e. erfc(z / sqrt 2) = p. Bisection: it runs once
// per filter and is exact to the last bit without a rational approximation.
double chi2_1dof_upper_quantile(double p) {
  double lo = 0.0, hi = 40.0;  // erfc(40 / sqrt 2) underflows below every double p > 0
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid == lo || mid == hi) break;
    (std::erfc(mid / std::sqrt(2.0)) > p ? lo : hi) = mid;
  }
  const double z = 0.5 * (lo + hi);
  return z * z;
}

void require_positive(double v, const char* key) {
  if (!std::isfinite(v) || !(v > 0.0))
    throw ConfigError("EkfConfig", 0, key, "must be positive and finite");
}

TrackStep make_step(TrackStatus status, std::string message) {
  TrackStep step;
  step.status = status;
  step.message = std::move(message);
  return step;
}

constexpr Eigen::Index kTilt = Ekf::tilt_index;

}  // namespace

void EkfConfig::validate() const {
  require_positive(accel_noise_mps2, "accel_noise_mps2");
  require_positive(initial_velocity_sigma_mps, "initial_velocity_sigma_mps");
  require_positive(default_variance, "default_variance");
  require_positive(max_dt_s, "max_dt_s");
  // The fixes' tilt prior too (Tracker): within AlsqConfig::tilt_prior_sigma's bounds.
  if (!(tilt_sigma >= 1e-6 && tilt_sigma <= 1.0))
    throw ConfigError("EkfConfig", 0, "tilt_sigma", "must be a slope in [1e-6, 1]");
  require_positive(tilt_tau_s, "tilt_tau_s");
  require_positive(gain_sigma, "gain_sigma");
  require_positive(gain_tau_s, "gain_tau_s");
  require_positive(max_ok_sigma_m, "max_ok_sigma_m");
  if (!(tilt_ok_probability > 0.0 && tilt_ok_probability < 1.0))
    throw ConfigError("EkfConfig", 0, "tilt_ok_probability", "must be in (0, 1)");
  if (!(gate_probability > 0.0 && gate_probability < 1.0))
    throw ConfigError("EkfConfig", 0, "gate_probability", "must be in (0, 1)");
  if (!(maneuver_probability >= 0.0 && maneuver_probability < 1.0))
    throw ConfigError("EkfConfig", 0, "maneuver_probability", "must be in [0, 1)");
  if (!(max_fading >= 1.0) || !std::isfinite(max_fading))
    throw ConfigError("EkfConfig", 0, "max_fading", "must be finite and >= 1");
  if (iterations < 1 || iterations > 100)
    throw ConfigError("EkfConfig", 0, "iterations", "must be in [1, 100]");
}

std::string_view to_string(TrackStatus s) {
  switch (s) {
    case TrackStatus::ok: return "ok";
    case TrackStatus::degraded: return "degraded";
    case TrackStatus::coasting: return "coasting";
    case TrackStatus::reset: return "reset";
    case TrackStatus::not_initialized: return "not_initialized";
    case TrackStatus::bad_input: return "bad_input";
  }
  return "unknown";
}

Ekf::Ekf(RoomMap map, EkfConfig config) : map_(std::move(map)), config_(config) {
  config_.validate();
  gate_chi2_ = chi2_1dof_upper_quantile(config_.gate_probability);
  maneuver_chi2_.assign(map_.leds.size() + 1, std::numeric_limits<double>::infinity());
  if (config_.maneuver_probability > 0.0)
    for (std::size_t k = 1; k <= map_.leds.size(); ++k)
      maneuver_chi2_[k] = chi_square_quantile(config_.maneuver_probability, static_cast<int>(k));
  const Eigen::Index n = (config_.estimate_tilt ? 6 : 4) + (config_.estimate_gain ? 1 : 0);
  s_ = State::Zero(n);
  P_ = Covariance::Identity(n, n);
}

Eigen::Vector2d Ekf::tilt() const {
  if (config_.estimate_tilt) return s_.segment<2>(kTilt);
  const Eigen::Vector3d& n = map_.receiver.normal;
  return {n.x() / n.z(), n.y() / n.z()};
}

Eigen::Vector3d Ekf::normal() const {
  return config_.estimate_tilt ? slope_normal(s_[kTilt], s_[kTilt + 1]) : map_.receiver.normal;
}

double largest_sigma_m(const Eigen::Matrix2d& P) {
  return std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(P).eigenvalues().maxCoeff()));
}

double Ekf::position_sigma_m() const { return largest_sigma_m(P_.topLeftCorner<2, 2>()); }

void Ekf::initialize(const Fix& fix, double t_s) {
  const Eigen::Vector2d p = fix.position_m.head<2>();
  if (!p.allFinite() || !std::isfinite(t_s)) {
    initialized_ = false;
    return;
  }
  // Table II step 1: P from the ALSQ covariance (Eq. 25) rather than an arbitrary matrix.
  Eigen::Matrix2d Pp = fix.covariance.topLeftCorner<2, 2>();
  Pp = 0.5 * (Pp + Pp.transpose()).eval();
  if (!Pp.allFinite() || Pp.llt().info() != Eigen::Success)
    Pp = Eigen::Matrix2d::Identity() * 0.25;  // (0.5 m)^2
  const Eigen::Index n = s_.size();
  s_.setZero(n);
  s_.head<2>() = p;
  P_.setZero(n, n);
  P_.topLeftCorner<2, 2>() = Pp;
  const double v = config_.initial_velocity_sigma_mps;
  P_.block<2, 2>(2, 2) = Eigen::Matrix2d::Identity() * (v * v);
  if (config_.estimate_tilt) {
    const Eigen::Vector3d& m = map_.receiver.normal;
    s_.segment<2>(kTilt) = fix.tilt.allFinite() ? fix.tilt : Eigen::Vector2d(m.x() / m.z(), m.y() / m.z());
    P_.block<2, 2>(kTilt, kTilt) = Eigen::Matrix2d::Identity() * (config_.tilt_sigma * config_.tilt_sigma);
    if (pending_tilt_) {  // a tilt measured at this time: the start's
      s_.segment<2>(kTilt) = pending_tilt_->first;
      P_.block<2, 2>(kTilt, kTilt) = Eigen::Matrix2d::Identity() * (pending_tilt_->second * pending_tilt_->second);
      pending_tilt_.reset();
    }
  }
  if (config_.estimate_gain) P_(gain_index(), gain_index()) = config_.gain_sigma * config_.gain_sigma;
  t_ = t_s;
  initialized_ = true;
}

bool Ekf::set_estimate(const State& s, const Covariance& P) {
  const Eigen::Index n = s_.size();
  if (!initialized_ || s.size() != n || P.rows() != n || P.cols() != n || !s.allFinite() || !P.allFinite())
    return false;
  const Covariance Ps = 0.5 * (P + P.transpose());
  if (Eigen::LLT<Eigen::MatrixXd>(Eigen::MatrixXd(Ps)).info() != Eigen::Success) return false;
  s_ = s;
  P_ = Ps;
  return true;
}

void Ekf::turn(double turn_rad) {
  if (!initialized_ || !config_.estimate_tilt || !std::isfinite(turn_rad) || turn_rad == 0.0) return;
  const Eigen::Matrix2d Rz = Eigen::Rotation2Dd(turn_rad).toRotationMatrix();
  s_.segment<2>(kTilt) = (Rz * s_.segment<2>(kTilt)).eval();
  // P <- T P T^T with T = diag(I_4, Rz): only the tilt rows and columns change.
  P_.middleRows<2>(kTilt) = (Rz * P_.middleRows<2>(kTilt)).eval();
  P_.middleCols<2>(kTilt) = (P_.middleCols<2>(kTilt) * Rz.transpose()).eval();
}

void Ekf::observe_tilt(const Eigen::Vector2d& z, double sigma) {
  if (!config_.estimate_tilt || !z.allFinite() || !std::isfinite(sigma) || !(sigma > 0.0)) return;
  pending_tilt_ = std::make_pair(z, sigma);
}

bool Ekf::constrain_position(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  // argmin (s' - s)^T P^-1 (s' - s) subject to the violated walls, all at once (one wall
  // at a time would let the second push the first coordinate out again):
  // s' = s - P A^T (A P A^T)^-1 (A s - b) over the active rows A. Twice at most, since
  // satisfying one wall can make the other coordinate cross its own; a wall once active
  // stays so (with a strongly correlated P, projecting onto one wall at a time pushed
  // the other coordinate out again, by 17 m once, measured).
  bool moved = false;
  std::vector<Eigen::Index> active;
  Eigen::Vector2d bound;
  for (int pass = 0; pass < 2; ++pass) {
    bool added = false;
    for (Eigen::Index k = 0; k < 2; ++k) {
      if (std::find(active.begin(), active.end(), k) != active.end()) continue;
      const double b = s_[k] < lo[k] ? lo[k] : (s_[k] > hi[k] ? hi[k] : s_[k]);
      if (b == s_[k]) continue;
      bound[static_cast<Eigen::Index>(active.size())] = b;
      active.push_back(k);
      added = true;
    }
    if (!added) break;
    const auto m = static_cast<Eigen::Index>(active.size());
    Eigen::MatrixXd PAt(s_.size(), m);
    Eigen::MatrixXd APAt(m, m);
    Eigen::VectorXd violation(m);
    for (Eigen::Index j = 0; j < m; ++j) {
      PAt.col(j) = P_.col(active[static_cast<std::size_t>(j)]);
      violation[j] = s_[active[static_cast<std::size_t>(j)]] - bound[j];
      for (Eigen::Index l = 0; l < m; ++l)
        APAt(j, l) = P_(active[static_cast<std::size_t>(j)], active[static_cast<std::size_t>(l)]);
    }
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(APAt);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) {
      for (Eigen::Index j = 0; j < m; ++j) s_[active[static_cast<std::size_t>(j)]] = bound[j];
    } else {
      s_ -= PAt * ldlt.solve(violation);
      for (Eigen::Index j = 0; j < m; ++j) s_[active[static_cast<std::size_t>(j)]] = bound[j];  // exact, despite rounding
    }
    moved = true;
  }
  return moved;
}

TrackStep Ekf::update(double t_s, const Eigen::VectorXd& rss, const Eigen::VectorXd& sigma,
                      const std::optional<Eigen::Vector2d>& start) {
  const auto tilt_obs = std::exchange(pending_tilt_, std::nullopt);  // this update's, whatever it does
  const auto n_leds = static_cast<Eigen::Index>(map_.leds.size());
  if (rss.size() != n_leds)
    return make_step(TrackStatus::bad_input, "rss has " + std::to_string(rss.size()) +
                                                 " entries, the map has " + std::to_string(n_leds) + " LEDs");
  if (sigma.size() != 0 && sigma.size() != n_leds)
    return make_step(TrackStatus::bad_input, "sigma has " + std::to_string(sigma.size()) +
                                                 " entries, the map has " + std::to_string(n_leds) + " LEDs");
  if (!std::isfinite(t_s)) return make_step(TrackStatus::bad_input, "time is not finite");
  if (!initialized_)
    return make_step(TrackStatus::not_initialized, "initialise the track from a fix first");
  const double dt = t_s - t_;
  if (dt < 0.0) return make_step(TrackStatus::bad_input, "time went backwards");
  if (dt > config_.max_dt_s) {
    initialized_ = false;
    return make_step(TrackStatus::not_initialized,
                     "gap of " + std::to_string(dt) + " s exceeds max_dt_s; re-initialise from a fix");
  }
  const Eigen::Index n = s_.size();

  // Table II steps 4-5 with the constant-velocity model: A = [[I, dt I], [0, I]] and Q
  // from white acceleration of spectral density q = accel_noise^2; the tilt slopes decay
  // towards level by phi = exp(-dt / tau) with Q = tilt_sigma^2 (1 - phi^2).
  if (dt > 0.0) {
    Covariance A = Covariance::Identity(n, n);
    A(0, 2) = A(1, 3) = dt;
    const double q = config_.accel_noise_mps2 * config_.accel_noise_mps2;
    Covariance Q = Covariance::Zero(n, n);
    Q(0, 0) = Q(1, 1) = q * dt * dt * dt / 3.0;
    Q(0, 2) = Q(2, 0) = Q(1, 3) = Q(3, 1) = q * dt * dt / 2.0;
    Q(2, 2) = Q(3, 3) = q * dt;
    if (config_.estimate_tilt) {
      const double phi = std::exp(-dt / config_.tilt_tau_s);
      A(kTilt, kTilt) = A(kTilt + 1, kTilt + 1) = phi;
      Q(kTilt, kTilt) = Q(kTilt + 1, kTilt + 1) = config_.tilt_sigma * config_.tilt_sigma * (1.0 - phi * phi);
    }
    if (config_.estimate_gain) {
      const Eigen::Index g = gain_index();
      const double phi = std::exp(-dt / config_.gain_tau_s);
      A(g, g) = phi;
      Q(g, g) = config_.gain_sigma * config_.gain_sigma * (1.0 - phi * phi);
    }
    s_ = A * s_;
    P_ = A * P_ * A.transpose() + Q;
    P_ = (0.5 * (P_ + P_.transpose())).eval();
  }
  t_ = t_s;
  if (tilt_obs) {
    // H = [0 I] on the tilt slopes; Joseph form, so that P stays symmetric positive definite.
    const auto [z, sd] = *tilt_obs;
    const Eigen::Matrix2d S = P_.block<2, 2>(kTilt, kTilt) + sd * sd * Eigen::Matrix2d::Identity();
    const Eigen::Matrix<double, Eigen::Dynamic, 2, 0, 7, 2> PHt = P_.middleCols<2>(kTilt);
    const Eigen::Matrix<double, Eigen::Dynamic, 2, 0, 7, 2> K = PHt * S.inverse();
    s_ += K * (z - s_.segment<2>(kTilt));
    Covariance IKH = Covariance::Identity(n, n);
    IKH.middleCols<2>(kTilt) -= K;
    P_ = IKH * P_ * IKH.transpose() + sd * sd * K * K.transpose();
    P_ = (0.5 * (P_ + P_.transpose())).eval();
  }
  const State s0 = s_;
  Covariance P0 = P_;

  // Measurement model at a state: RSS of LED i and its row of H (Table II step 2).
  const double M = map_.receiver.lambertian_order;
  const double h_m = map_.receiver.height_m;
  const auto predict = [&](const State& s, Eigen::Index i, double& h, Eigen::RowVectorXd& H_i) {
    const Eigen::Vector3d r{s[0], s[1], h_m};
    Eigen::Vector3d nrm = map_.receiver.normal;
    Eigen::Matrix<double, 3, 2> dn;
    if (config_.estimate_tilt) {
      nrm = slope_normal(s[kTilt], s[kTilt + 1]);
      dn = slope_normal_jacobian(s[kTilt], s[kTilt + 1]);
    }
    const RssGradient g = rss_with_gradient(map_.leds[static_cast<std::size_t>(i)], M, r, nrm);
    const double gain = config_.estimate_gain ? std::exp(s[gain_index()]) : 1.0;
    h = gain * g.rss;
    H_i.setZero(n);
    H_i[0] = gain * g.d_position.x();
    H_i[1] = gain * g.d_position.y();
    if (config_.estimate_tilt) H_i.segment<2>(kTilt) = gain * (dn.transpose() * g.d_normal).transpose();
    if (config_.estimate_gain) H_i[gain_index()] = h;  // d(g h) / d ln g
    return g.rss > 0.0;
  };

  // Second-order variance of h_i over a position spread P, 1/2 tr(G P G P) with G the
  // Hessian of h_i in (x, y) (Bar-Shalom et al. 2001, 10.3.2), by central differences of
  // the analytic gradient. Below a lamp the gradient vanishes and the first-order S_ii
  // would be R_ii alone, so a receiver turning there would be gated out. Only the variance is used: the second-order
  // mean shift 1/2 tr(G P) is valid only for a P small against the curvature, and at a
  // 1 s step it made the predicted RSS negative; the iterated update handles the
  // curvature of the mean instead. The term enters the gate only (the innovation it
  // judges has the prediction's spread): in the update, a prior of metres (a 1 s step, a
  // gap) would inflate R until no update informs and P grows without end, and at the
  // posterior's spread, where the iterated update linearises, the term is negligible.
  const auto second_order_variance = [&](const State& s, const Eigen::Matrix2d& Pxy, Eigen::Index i) {
    const Led& led = map_.leds[static_cast<std::size_t>(i)];
    const Eigen::Vector3d nrm = config_.estimate_tilt ? slope_normal(s[kTilt], s[kTilt + 1]) : map_.receiver.normal;
    constexpr double d = 1e-4;
    Eigen::Matrix2d G;
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector3d a{s[0], s[1], h_m}, b = a;
      a[k] += d;
      b[k] -= d;
      G.col(k) = (rss_with_gradient(led, M, a, nrm).d_position.head<2>() -
                  rss_with_gradient(led, M, b, nrm).d_position.head<2>()) / (2.0 * d);
    }
    const double gain = config_.estimate_gain ? std::exp(s[gain_index()]) : 1.0;
    const Eigen::Matrix2d GP = 0.5 * gain * (G + G.transpose()) * Pxy;
    return 0.5 * (GP * GP).trace();
  };

  // Each LED's innovation is tested on its own at the prediction (nu_i^2 / S_ii against
  // the chi-square quantile) before any of them touches the state, so a blocked or
  // reflected LED cannot drag the estimate.
  TrackStep step;
  std::vector<Eigen::Index> kept;
  std::vector<double> R_kept;
  int usable = 0;
  double gated_log_density = 0.0;
  Eigen::RowVectorXd H_i(n);
  const auto gate = [&] {
    kept.clear();
    R_kept.clear();
    step.gated.clear();
    step.gated_low.clear();
    usable = 0;
    gated_log_density = 0.0;
    for (Eigen::Index i = 0; i < n_leds; ++i) {
      const double m_i = rss[i];
      if (!std::isfinite(m_i) || !(m_i > 0.0)) continue;
      ++usable;
      // Table II step 1 / Eq. 22: R_ii = sigma_i^2, else C_R (Eq. 15).
      const double sigma_i = sigma.size() == n_leds ? sigma[i] : 0.0;
      const double R_ii = usable_sigma(sigma_i) ? sigma_i * sigma_i : config_.default_variance;
      double h_i = 0.0;
      const bool modelled = predict(s0, i, h_i, H_i);
      // EKF innovation m - h(s^-); Table II step 7 writes the linear form m - H s^-.
      const double nu_i = m_i - h_i;
      const double S_ii = (H_i * P0 * H_i.transpose())(0, 0) + R_ii +
                          (modelled ? second_order_variance(s0, P0.topLeftCorner<2, 2>(), i) : 0.0);
      if (!modelled || !(nu_i * nu_i <= gate_chi2_ * S_ii)) {  // NaN fails the gate too
        gated_log_density += -0.5 * (nu_i * nu_i / S_ii + std::log(2.0 * std::numbers::pi * S_ii));
        step.gated.push_back(static_cast<std::size_t>(i));
        if (modelled && nu_i < 0.0) step.gated_low.push_back(static_cast<std::size_t>(i));
        continue;
      }
      kept.push_back(i);
      R_kept.push_back(R_ii);
    }
  };
  gate();
  // A manoeuvre the constant-velocity model did not foresee (a turn, a stop) shows as
  // LEDs that agree with each other but not with the prediction: their joint NIS beyond
  // its chi-square bound. Then the prediction's covariance is faded by lambda = NIS / k
  // (an adaptive fading filter, Xia et al. 1994), so that the update follows the light
  // instead of the old velocity, and the gate is taken again.
  if (kept.size() >= 2) {
    const auto kk = static_cast<Eigen::Index>(kept.size());
    Eigen::MatrixXd Hk(kk, n);
    Eigen::VectorXd nu(kk);
    Eigen::MatrixXd Rk = Eigen::MatrixXd::Zero(kk, kk);
    for (Eigen::Index j = 0; j < kk; ++j) {
      double hj = 0.0;
      predict(s0, kept[static_cast<std::size_t>(j)], hj, H_i);
      Hk.row(j) = H_i;
      nu[j] = rss[kept[static_cast<std::size_t>(j)]] - hj;
      Rk(j, j) = R_kept[static_cast<std::size_t>(j)];
    }
    const double nis = nu.dot((Hk * P0 * Hk.transpose() + Rk).ldlt().solve(nu));
    if (nis > maneuver_chi2_[static_cast<std::size_t>(std::min<Eigen::Index>(kk, n_leds))]) {
      step.fading = std::min(nis / static_cast<double>(kk), config_.max_fading);
      P0 *= step.fading;
      gate();
    }
  }
  step.leds_gated = static_cast<int>(step.gated.size());
  if (usable == 0) {
    step.status = TrackStatus::coasting;
    step.message = "no LED with a finite positive RSS";
    return step;
  }
  if (kept.empty()) {
    // No update, so no posterior mode: each LED's Gaussian density at the prediction.
    step.log_likelihood = gated_log_density;
    step.status = TrackStatus::coasting;
    step.message = "every LED failed the innovation gate";
    return step;
  }

  const auto k = static_cast<Eigen::Index>(kept.size());
  Eigen::VectorXd z(k), R_base(k);
  for (Eigen::Index j = 0; j < k; ++j) {
    z[j] = rss[kept[static_cast<std::size_t>(j)]];
    R_base[j] = R_kept[static_cast<std::size_t>(j)];
  }
  Eigen::MatrixXd H(k, n);
  Eigen::VectorXd h(k);
  const auto linearize = [&](const State& s) {
    for (Eigen::Index j = 0; j < k; ++j) {
      double hj = 0.0;
      if (!predict(s, kept[static_cast<std::size_t>(j)], hj, H_i)) return false;
      h[j] = hj;
      H.row(j) = H_i;
    }
    return true;
  };
  const Eigen::LDLT<Eigen::MatrixXd> P0_ldlt{Eigen::MatrixXd(P0)};
  // The posterior's negative log density up to a constant: the iterated update minimises it.
  const auto cost = [&](const State& s, const Eigen::VectorXd& Rd) {
    Eigen::VectorXd hv(k);
    for (Eigen::Index j = 0; j < k; ++j) {
      double hj = 0.0;
      if (!predict(s, kept[static_cast<std::size_t>(j)], hj, H_i)) return std::numeric_limits<double>::infinity();
      hv[j] = hj;
    }
    const Eigen::VectorXd d = (s - s0);
    return ((z - hv).array().square() / Rd.array()).sum() + d.dot(P0_ldlt.solve(d));
  };

  linearize(s0);
  // NIS at the prediction: nu^T S^-1 nu with S = H P H^T + R.
  {
    const Eigen::MatrixXd S = H * P0 * H.transpose() + Eigen::MatrixXd(R_base.asDiagonal());
    const Eigen::VectorXd nu = z - h;
    step.nis = nu.dot(S.ldlt().solve(nu));
  }

  // Iterated EKF (Bell & Cathey 1993): Gauss-Newton on the posterior, each step
  // s+ = s^- + K_i (m - h(s_i) - H_i (s^- - s_i)) with K_i = P H_i^T (H_i P H_i^T + R)^-1
  // (Table II steps 6-7 at s_i), halved while it raises the cost. Then Table II step 6
  // at the solution and step 8 in Joseph form, (I - KH) P (I - KH)^T + K R K^T: it stays
  // symmetric positive definite under rounding where (I - KH) P does not.
  struct Posterior {
    State s;
    Eigen::MatrixXd P;
  };
  const auto iterate = [&](State s, const Eigen::VectorXd& Rd) {
    double J = cost(s, Rd);
    for (int it = 0; it < config_.iterations; ++it) {
      if (!linearize(s)) break;
      const Eigen::MatrixXd PHt = P0 * H.transpose();
      const Eigen::MatrixXd S = H * PHt + Eigen::MatrixXd(Rd.asDiagonal());
      const Eigen::VectorXd innov = z - h - H * (s0 - s);
      State next = s0 + PHt * S.ldlt().solve(innov);
      double J_next = cost(next, Rd);
      for (int half = 0; half < 8 && !(J_next <= J); ++half) {
        next = s + 0.5 * (next - s);
        J_next = cost(next, Rd);
      }
      step.iterations += 1;
      if (!(J_next <= J)) break;
      const double moved = (next.head<2>() - s.head<2>()).norm();
      s = next;
      J = J_next;
      if (moved < 1e-7) break;
    }
    if (!linearize(s)) {
      s = s0;
      linearize(s0);
    }
    const Eigen::MatrixXd PHt = P0 * H.transpose();
    const Eigen::MatrixXd S = H * PHt + Eigen::MatrixXd(Rd.asDiagonal());
    const Eigen::MatrixXd K = S.ldlt().solve(PHt.transpose()).transpose();
    const Eigen::MatrixXd IKH = Eigen::MatrixXd::Identity(n, n) - K * H;
    return Posterior{s, IKH * P0 * IKH.transpose() + K * Rd.asDiagonal() * K.transpose()};
  };

  // The posterior can have two modes (near a line of symmetry of the lamps the fix may
  // sit in the mirror image): iterate from the prediction and from the hint, keep the
  // mode of lower cost, the maximum a posteriori of the two.
  Posterior post = iterate(s0, R_base);
  if (start && start->allFinite()) {
    State alt = s0;
    alt.head<2>() = *start;
    Posterior from_hint = iterate(alt, R_base);
    double J_best = cost(post.s, R_base), J_other = cost(from_hint.s, R_base);
    if (J_other < J_best) {
      std::swap(post, from_hint);
      std::swap(J_best, J_other);
    }
    // Both modes plausible: P describes their mixture about the better one,
    // P + p2 d d^T with p2 = w / (1 + w), w = exp(-(J_other - J_best) / 2), so the next
    // frames can still choose and the status says the track is unsure.
    const State d = from_hint.s - post.s;
    const double w = std::exp(-0.5 * (J_other - J_best));
    if (d.head<2>().norm() > 1e-3 && w > 1e-6 && std::isfinite(w)) {
      post.P += (w / (1.0 + w)) * d * d.transpose();
      step.message = "two modes: a second one " + std::to_string(d.head<2>().norm()) + " m away";
    }
  }
  // Model likelihood (TrackStep::log_likelihood) by Laplace's approximation at the
  // posterior mode s+, log p(m) = -1/2 [J(s+) + log|2 pi R| + log|P^-| - log|P+|]: the
  // Gaussian N(nu; 0, H P^- H^T + R) at the prediction is exact only for a linear h, and
  // a metre off the RSS is so curved that it misjudges which model fits. Each gated LED
  // adds its misfit at s+ to J, as if it had been used: models that gate different LEDs
  // are then judged on the same readings, and a model is not rewarded for gating the
  // readings it cannot explain (blocked ones the fix caught never reach the filter).
  {
    const Eigen::LDLT<Eigen::MatrixXd> post_ldlt(post.P);
    const double log_det_prior = P0_ldlt.vectorD().array().abs().log().sum();
    const double log_det_post = post_ldlt.vectorD().array().abs().log().sum();
    double ll = -0.5 * (cost(post.s, R_base) + (R_base.array() * 2.0 * std::numbers::pi).log().sum() +
                        log_det_prior - log_det_post);
    for (const std::size_t i : step.gated) {
      const auto ii = static_cast<Eigen::Index>(i);
      const double sigma_i = sigma.size() == n_leds ? sigma[ii] : 0.0;
      const double R_ii = usable_sigma(sigma_i) ? sigma_i * sigma_i : config_.default_variance;
      double h_i = 0.0;
      predict(post.s, ii, h_i, H_i);
      const double nu_i = rss[ii] - h_i;
      ll += -0.5 * (nu_i * nu_i / R_ii + std::log(2.0 * std::numbers::pi * R_ii));
    }
    step.log_likelihood = ll;
  }
  const State& s = post.s;
  const Eigen::MatrixXd& Pn = post.P;
  if (!s.allFinite() || !Pn.allFinite()) {
    // Never commit a non-finite state: every later step would stay NaN.
    s_ = s0;
    P_ = P0;
    step.status = TrackStatus::bad_input;
    step.message = "the update was not finite; the prediction is kept";
    return step;
  }
  s_ = s;
  P_ = 0.5 * (Pn + Pn.transpose());

  step.leds_used = static_cast<int>(k);
  std::string why = not_ok_reason(config_, step.leds_used, position_sigma_m(), tilt());
  step.status = why.empty() ? TrackStatus::ok : TrackStatus::degraded;
  if (!why.empty()) step.message = std::move(why);
  return step;
}

bool tilt_beyond_prior(const EkfConfig& config, const Eigen::Vector2d& tilt) {
  const double bound = -2.0 * std::log(config.tilt_ok_probability);  // chi-square quantile, 2 dof
  return config.estimate_tilt && tilt.allFinite() && tilt.squaredNorm() / (config.tilt_sigma * config.tilt_sigma) > bound;
}

std::string not_ok_reason(const EkfConfig& config, int leds_used, double position_sigma_m,
                          const Eigen::Vector2d& tilt) {
  if (leds_used < 3) return "updated from " + std::to_string(leds_used) + " LED" + (leds_used == 1 ? "" : "s");
  if (!(position_sigma_m <= config.max_ok_sigma_m))
    return "position sigma " + std::to_string(position_sigma_m) + " m above max_ok_sigma_m";
  if (tilt_beyond_prior(config, tilt))
    return "tilt slope " + std::to_string(tilt.norm()) + " beyond its prior (tilt_sigma " +
           std::to_string(config.tilt_sigma) + ", tilt_ok_probability): the model is bent to fit";
  return "";
}

}  // namespace vlp
