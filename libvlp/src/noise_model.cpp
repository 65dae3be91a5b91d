#include "vlp/noise_model.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

#include "vlp/config_error.hpp"
#include "vlp/lambertian.hpp"

namespace vlp {

std::string_view to_string(NoiseModelKind k) {
  switch (k) {
    case NoiseModelKind::paper: return "paper";
    case NoiseModelKind::model_error: return "model_error";
  }
  return "unknown";
}

void NoiseModelConfig::validate() const {
  const auto fail = [](const char* key, const char* message) {
    throw ConfigError("NoiseModelConfig", 0, key, message);
  };
  if (!(max_model_error > 0.0 && max_model_error < 1.0)) fail("max_model_error", "must be in (0, 1)");
  if (!(default_model_error <= max_model_error) || !std::isfinite(default_model_error))
    fail("default_model_error", "must be at most max_model_error (negative: unknown)");
  if (!(warmup_fixes >= 1.0) || !std::isfinite(warmup_fixes)) fail("warmup_fixes", "must be finite and >= 1");
  if (!(window_fixes >= 1.0) || !std::isfinite(window_fixes)) fail("window_fixes", "must be finite and >= 1");
  if (!(prior_fixes >= 0.0) || !std::isfinite(prior_fixes)) fail("prior_fixes", "must be finite and >= 0");
}

Eigen::VectorXd observation_sigma(const Eigen::VectorXd& rss, const Eigen::VectorXd& sigma,
                                  const Eigen::VectorXd& e) {
  Eigen::VectorXd out(rss.size());
  for (Eigen::Index i = 0; i < rss.size(); ++i) {
    const double P = rss[i];
    if (!(std::isfinite(P) && P > 0.0)) {
      out[i] = std::nan("");
      continue;
    }
    const double s = sigma.size() == rss.size() && usable_sigma(sigma[i]) ? sigma[i] : 0.0;
    const double m = e[i] * P;
    out[i] = std::sqrt(s * s + m * m);
  }
  return out;
}

ModelErrorEstimator::ModelErrorEstimator(Eigen::VectorXd prior, const NoiseModelConfig& config)
    : prior_(std::move(prior)),
      e_(prior_.unaryExpr([](double e) { return std::isfinite(e) ? e : 0.0; })),
      s_(Eigen::VectorXd::Zero(prior_.size())),
      a00_(s_), a01_(s_), a11_(s_), b0_(s_), b1_(s_), count_(s_), count_total_(s_),
      forget_(1.0 - 1.0 / config.window_fixes),
      prior_fixes_(config.prior_fixes),
      max_e_(config.max_model_error),
      warmup_(config.warmup_fixes) {
  for (const double e : prior_) prior_known_ |= std::isfinite(e);
}

bool ModelErrorEstimator::has_scale(const Eigen::VectorXd& measured) const {
  if (prior_known_ || fixes_ >= warmup_) return true;
  if (measured.size() == prior_.size())
    for (const double s : measured)
      if (usable_sigma(s)) return true;
  return false;
}

Eigen::VectorXd ModelErrorEstimator::sigma_or_estimate(const Eigen::VectorXd& measured) const {
  Eigen::VectorXd out = s_;
  if (measured.size() == s_.size())
    for (Eigen::Index i = 0; i < out.size(); ++i)
      if (usable_sigma(measured[i])) out[i] = measured[i];
  return out;
}

void ModelErrorEstimator::add(const Fix& fix, const Eigen::VectorXd& rss, const Eigen::VectorXd& sigma) {
  const Eigen::Index n = prior_.size();
  if (!fix.has_position() || fix.residual.size() != n || fix.redundancy.size() != n || rss.size() != n) return;
  fixes_ = forget_ * fixes_ + 1.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double v = fix.residual[i], r = fix.redundancy[i];
    // The model's RSS at the fix: the measured one would put its own noise into the
    // regressor (a weak LED's P is mostly noise) and bias e upwards.
    const double P = rss[i] - v;
    // An LED that alone fixes the solution (r near 0) says nothing about its own error.
    if (!(std::isfinite(v) && std::isfinite(P) && P > 0.0 && r > 0.05 && r <= 1.0)) continue;
    const bool measured = sigma.size() == n && usable_sigma(sigma[i]);
    const double s2 = measured ? sigma[i] * sigma[i] : s_[i] * s_[i];
    const double x1 = r * P * P;
    // Var(v^2) = 2 (r R)^2 at the current estimate; floored so that a component at 0
    // cannot give one fix an unbounded weight.
    // Before any estimate (R would be 0), the residual itself sets the weights' scale.
    double R = s2 + e_[i] * e_[i] * P * P;
    if (!(R > 0.0)) R = std::max(v * v / r, 1e-300);
    const double w = 1.0 / (2.0 * r * r * R * R);
    const double y = measured ? v * v - r * s2 : v * v;
    a00_[i] = forget_ * a00_[i] + w * r * r;
    a01_[i] = forget_ * a01_[i] + w * r * x1;
    a11_[i] = forget_ * a11_[i] + w * x1 * x1;
    b0_[i] = forget_ * b0_[i] + w * r * y;
    b1_[i] = forget_ * b1_[i] + w * x1 * y;
    count_[i] = forget_ * count_[i] + 1.0;
    // The prior on e^2 enters as prior_fixes pseudo-fixes of the window's mean weight,
    // as old as the window's first fix: it is forgotten like any other data.
    const double e0 = std::isfinite(prior_[i]) ? prior_[i] : 0.0;
    const double wp = std::isfinite(prior_[i])
                          ? prior_fixes_ * std::pow(forget_, count_total_[i]) * a11_[i] / count_[i]
                          : 0.0;
    count_total_[i] += 1.0;
    const double A11 = a11_[i] + wp, B1 = b1_[i] + wp * e0 * e0;
    // e^2 is kept only by what exceeds twice its standard error (sqrt of the inverse
    // normal matrix' element): noise in the estimate alone would otherwise leave e > 0
    // half the time and de-weight the strongest, most informative LEDs.
    double e2 = 0.0, w2 = 0.0;
    if (measured) {
      e2 = std::max(0.0, B1 / A11 - 2.0 / std::sqrt(A11));
    } else {
      // Non-negative 2x2 least squares: the joint solution, else one component alone.
      const double det = a00_[i] * A11 - a01_[i] * a01_[i];
      if (!(det > 1e-12 * a00_[i] * A11)) {
        e2 = std::max(0.0, B1 / A11 - 2.0 / std::sqrt(A11));  // P^2 has not varied: the prior decides
      } else {
        e2 = (a00_[i] * B1 - a01_[i] * b0_[i]) / det;
        e2 = std::max(0.0, e2 - 2.0 * std::sqrt(a00_[i] / det));
        w2 = (b0_[i] - a01_[i] * e2) / a00_[i];  // the white part given e^2
        if (w2 < 0.0) {
          w2 = 0.0;
          e2 = std::max(0.0, B1 / A11 - 2.0 / std::sqrt(A11));
        }
      }
      s_[i] = std::sqrt(std::max(0.0, w2));
    }
    e_[i] = std::clamp(std::sqrt(std::max(0.0, e2)), 0.0, max_e_);
  }
}

namespace {

struct Likelihood {
  double value = -std::numeric_limits<double>::infinity();
  Eigen::VectorXd score;
  Eigen::MatrixXd fisher;
};

// theta = (sigma_g^2, sigma_t^2, e_1^2 .. e_n^2).
Likelihood likelihood(const std::vector<ModelResidualRow>& rows, const Eigen::VectorXd& theta, bool derivatives) {
  const Eigen::Index n = theta.size() - 2;
  Likelihood L;
  L.value = 0.0;
  L.score = Eigen::VectorXd::Zero(theta.size());
  L.fisher = Eigen::MatrixXd::Zero(theta.size(), theta.size());
  std::vector<Eigen::Index> idx;
  for (const ModelResidualRow& row : rows) {
    idx.clear();
    for (Eigen::Index i = 0; i < n; ++i)
      if (std::isfinite(row.z[i]) && row.tilt_jacobian.row(i).allFinite()) idx.push_back(i);
    const auto m = static_cast<Eigen::Index>(idx.size());
    if (m == 0) continue;
    Eigen::VectorXd z(m);
    Eigen::Matrix<double, Eigen::Dynamic, 2> J(m, 2);
    Eigen::MatrixXd Sigma = Eigen::MatrixXd::Constant(m, m, theta[0]);
    for (Eigen::Index k = 0; k < m; ++k) {
      z[k] = row.z[idx[k]];
      J.row(k) = row.tilt_jacobian.row(idx[k]);
      Sigma(k, k) += theta[2 + idx[k]];
    }
    Sigma.noalias() += theta[1] * J * J.transpose();
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(Sigma);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) {
      L.value = -std::numeric_limits<double>::infinity();
      return L;
    }
    const Eigen::VectorXd a = ldlt.solve(z);
    L.value -= 0.5 * (ldlt.vectorD().array().log().sum() + z.dot(a));
    if (!derivatives) continue;
    const Eigen::MatrixXd S = ldlt.solve(Eigen::MatrixXd::Identity(m, m));
    const Eigen::VectorXd S1 = S.rowwise().sum();
    const Eigen::Matrix<double, Eigen::Dynamic, 2> SJ = S * J;
    const double oneSone = S1.sum();
    const Eigen::Vector2d oneSJ = SJ.colwise().sum().transpose();
    const Eigen::Matrix2d JSJ = J.transpose() * SJ;
    L.score[0] += 0.5 * (a.sum() * a.sum() - oneSone);
    L.score[1] += 0.5 * ((J.transpose() * a).squaredNorm() - JSJ.trace());
    L.fisher(0, 0) += 0.5 * oneSone * oneSone;
    L.fisher(0, 1) += 0.5 * oneSJ.squaredNorm();
    L.fisher(1, 1) += 0.5 * JSJ.squaredNorm();
    for (Eigen::Index k = 0; k < m; ++k) {
      const Eigen::Index p = 2 + idx[k];
      L.score[p] += 0.5 * (a[k] * a[k] - S(k, k));
      L.fisher(0, p) += 0.5 * S1[k] * S1[k];
      L.fisher(1, p) += 0.5 * SJ.row(k).squaredNorm();
      for (Eigen::Index l = 0; l < m; ++l) L.fisher(p, 2 + idx[l]) += 0.5 * S(k, l) * S(k, l);
    }
  }
  L.fisher = Eigen::MatrixXd(L.fisher.selfadjointView<Eigen::Upper>());  // filled above the diagonal
  return L;
}

}  // namespace

ModelErrorComponents estimate_model_error_components(const std::vector<ModelResidualRow>& rows,
                                                     std::size_t n_leds) {
  const auto n = static_cast<Eigen::Index>(n_leds);
  ModelErrorComponents out;
  out.led = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
  // An LED seen in fewer rows than this says too little about its own error.
  constexpr double kMinReadings = 3.0;
  Eigen::VectorXd count = Eigen::VectorXd::Zero(n), sum2 = count;
  std::vector<ModelResidualRow> used;
  for (const ModelResidualRow& row : rows) {
    if (row.z.size() != n || row.tilt_jacobian.rows() != n) continue;
    for (Eigen::Index i = 0; i < n; ++i)
      if (std::isfinite(row.z[i]) && row.tilt_jacobian.row(i).allFinite()) {
        count[i] += 1.0;
        sum2[i] += row.z[i] * row.z[i];
      }
    used.push_back(row);
  }
  // LEDs with too few readings take no part (their z NaN), so that F stays regular.
  for (ModelResidualRow& row : used)
    for (Eigen::Index i = 0; i < n; ++i)
      if (count[i] < kMinReadings) row.z[i] = std::nan("");
  const double readings = (count.array() >= kMinReadings).select(count, 0.0).sum();
  if (!(readings >= 3.0 * static_cast<double>(n + 2))) {
    out.message = "too few survey readings (" + std::to_string(static_cast<long>(readings)) +
                  ") for the model error's components";
    return out;
  }
  const double mean2 = (count.array() >= kMinReadings).select(sum2, 0.0).sum() / readings;
  // e_i^2 floored so that Sigma stays regular: a relative error of 1e-4 is below any
  // channel model's.
  constexpr double kFloor = 1e-8;
  Eigen::VectorXd theta(n + 2);
  theta[0] = 0.25 * mean2;
  theta[1] = 0.0;
  for (Eigen::Index i = 0; i < n; ++i)
    theta[2 + i] = count[i] >= kMinReadings ? std::max(0.5 * sum2[i] / count[i], kFloor) : kFloor;
  const auto bounded = [&](Eigen::VectorXd t) {
    t[0] = std::max(t[0], 0.0);
    t[1] = std::max(t[1], 0.0);
    for (Eigen::Index i = 0; i < n; ++i) t[2 + i] = count[i] >= kMinReadings ? std::max(t[2 + i], kFloor) : kFloor;
    return t;
  };
  Likelihood L = likelihood(used, theta, true);
  bool converged = false;
  for (out.iterations = 1; out.iterations <= 200 && std::isfinite(L.value); ++out.iterations) {
    // Fisher scoring on the free components: LEDs without data, and components held at 0
    // whose score pushes them below it, stay where they are.
    std::vector<Eigen::Index> free;
    for (Eigen::Index k = 0; k < theta.size(); ++k) {
      const bool no_data = k >= 2 && count[k - 2] < kMinReadings;
      const bool at_bound = (k < 2 ? theta[k] <= 0.0 : theta[k] <= kFloor) && L.score[k] <= 0.0;
      if (!no_data && !at_bound) free.push_back(k);
    }
    if (free.empty()) {
      converged = true;
      break;
    }
    const auto f = static_cast<Eigen::Index>(free.size());
    Eigen::MatrixXd F(f, f);
    Eigen::VectorXd sc(f);
    for (Eigen::Index a = 0; a < f; ++a) {
      sc[a] = L.score[free[a]];
      for (Eigen::Index b = 0; b < f; ++b) F(a, b) = L.fisher(free[a], free[b]);
    }
    F.diagonal().array() += 1e-12 * F.diagonal().maxCoeff();  // a component no row informs
    const Eigen::VectorXd step = F.ldlt().solve(sc);
    if (!step.allFinite()) break;
    Eigen::VectorXd delta = Eigen::VectorXd::Zero(theta.size());
    for (Eigen::Index a = 0; a < f; ++a) delta[free[a]] = step[a];
    // Halve the step until the likelihood does not fall (scoring can overshoot far from
    // the maximum).
    Eigen::VectorXd next = bounded(theta + delta);
    double value = likelihood(used, next, false).value;
    for (int h = 0; h < 30 && !(value >= L.value); ++h) {
      delta *= 0.5;
      next = bounded(theta + delta);
      value = likelihood(used, next, false).value;
    }
    if (!(value >= L.value)) {
      converged = true;  // no ascent left at this precision
      break;
    }
    const double change = ((next - theta).array().abs() / (theta.array().abs().max(1e-6))).maxCoeff();
    theta = next;
    L = likelihood(used, theta, true);
    if (change < 1e-7) {
      converged = true;
      break;
    }
  }
  if (!converged) {
    out.message = "the model error's components did not converge";
    return out;
  }
  // A relative error of 100 % or a slope of 1 (45 degrees) is no channel model's error:
  // rows that say so do not determine the components.
  if (!(theta[0] < 1.0 && theta[1] < 1.0)) {
    out.message = "the survey does not determine the model error's components (common gain " +
                  std::to_string(std::sqrt(theta[0])) + ", tilt slope " + std::to_string(std::sqrt(theta[1])) + ")";
    return out;
  }
  out.gain = std::sqrt(theta[0]);
  out.tilt = std::sqrt(theta[1]);
  // An LED's own part is weakly determined beside the shared ones (three unknowns of a
  // row's few readings) and can come out at 0; a weight from an e_i below what the
  // survey resolves would trust that LED without bound. So e_i^2 is at least its own
  // standard error, from the inverse Fisher information.
  Eigen::MatrixXd F = L.fisher;
  F.diagonal().array() += 1e-12 * F.diagonal().maxCoeff();
  const Eigen::MatrixXd C = F.ldlt().solve(Eigen::MatrixXd::Identity(F.rows(), F.cols()));
  for (Eigen::Index i = 0; i < n; ++i)
    if (count[i] >= kMinReadings) {
      const double se = C(2 + i, 2 + i) > 0.0 ? std::sqrt(C(2 + i, 2 + i)) : 0.0;
      const double e = std::sqrt(std::max(theta[2 + i], se));
      if (e < 1.0) out.led[i] = e;
    }
  out.ok = true;
  out.message = "from " + std::to_string(used.size()) + " rows in " + std::to_string(out.iterations) + " iterations";
  return out;
}

AlsqConfig model_error_alsq(AlsqConfig alsq, const RoomMap& map) {
  if (map.receiver.model_gain_error > 0.0) alsq.common_gain_sigma = map.receiver.model_gain_error;
  if (map.receiver.model_tilt_error > 0.0 && !alsq.solve_height) {
    // A tilt asked to be estimated keeps its own prior where that is the wider.
    alsq.tilt_prior_sigma = alsq.estimate_tilt ? std::max(alsq.tilt_prior_sigma, map.receiver.model_tilt_error)
                                               : map.receiver.model_tilt_error;
    alsq.estimate_tilt = true;
  }
  return alsq;
}

Eigen::VectorXd shared_model_error(const RoomMap& map, const Eigen::Vector3d& position_m,
                                   const Eigen::Vector3d& normal, bool with_gain) {
  const double g = with_gain ? map.receiver.model_gain_error : 0.0, t = map.receiver.model_tilt_error;
  const Eigen::Matrix<double, 3, 2> dn = slope_normal_jacobian(normal.x() / normal.z(), normal.y() / normal.z());
  Eigen::VectorXd out(static_cast<Eigen::Index>(map.leds.size()));
  for (std::size_t i = 0; i < map.leds.size(); ++i) {
    const RssGradient p = rss_with_gradient(map.leds[i], map.receiver.lambertian_order, position_m, normal);
    const double J2 = p.rss > 0.0 ? (dn.transpose() * p.d_normal).squaredNorm() / (p.rss * p.rss) : std::nan("");
    out[static_cast<Eigen::Index>(i)] = std::sqrt(g * g + t * t * J2);
  }
  return out;
}

Eigen::VectorXd map_model_error(const RoomMap& map, const NoiseModelConfig& config) {
  Eigen::VectorXd e(static_cast<Eigen::Index>(map.leds.size()));
  for (std::size_t i = 0; i < map.leds.size(); ++i)
    e[static_cast<Eigen::Index>(i)] =
        map.leds[i].model_error > 0.0 ? map.leds[i].model_error
        : config.default_model_error >= 0.0 ? config.default_model_error
                                             : std::numeric_limits<double>::quiet_NaN();
  return e;
}

}  // namespace vlp
