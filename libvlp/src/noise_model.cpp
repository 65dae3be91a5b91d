#include "vlp/noise_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "vlp/config_error.hpp"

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
