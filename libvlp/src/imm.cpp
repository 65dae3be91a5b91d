#include "vlp/imm.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "vlp/config_error.hpp"

namespace vlp {

void ImmConfig::validate() const {
  const auto positive = [](double v, const char* key) {
    if (!std::isfinite(v) || !(v > 0.0)) throw ConfigError("ImmConfig", 0, key, "must be positive and finite");
  };
  positive(quiet_accel_factor, "quiet_accel_factor");
  positive(maneuver_accel_factor, "maneuver_accel_factor");
  positive(quiet_sojourn_s, "quiet_sojourn_s");
  positive(maneuver_sojourn_s, "maneuver_sojourn_s");
  if (!(initial_maneuver_probability > 0.0 && initial_maneuver_probability < 1.0))
    throw ConfigError("ImmConfig", 0, "initial_maneuver_probability", "must be in (0, 1)");
}

namespace {

ImmConfig checked(ImmConfig c) {
  c.validate();
  return c;
}

}  // namespace

Imm::Imm(RoomMap map, EkfConfig ekf, ImmConfig imm) : config_(checked(imm)) {
  if (config_.enabled) {
    EkfConfig quiet = ekf;
    quiet.accel_noise_mps2 = ekf.accel_noise_mps2 * config_.quiet_accel_factor;
    models_.emplace_back(map, quiet);
    sojourn_s_.push_back(config_.quiet_sojourn_s);
    mu_.push_back(1.0 - config_.initial_maneuver_probability);
    ekf.accel_noise_mps2 *= config_.maneuver_accel_factor;
  }
  models_.emplace_back(std::move(map), ekf);
  sojourn_s_.push_back(config_.maneuver_sojourn_s);
  mu_.push_back(config_.enabled ? config_.initial_maneuver_probability : 1.0);
  combine();
}

Eigen::Vector2d Imm::tilt() const {
  if (models_.front().config().estimate_tilt) return s_.segment<2>(Ekf::tilt_index);
  return models_.front().tilt();
}

double Imm::position_sigma_m() const { return largest_sigma_m(P_.topLeftCorner<2, 2>()); }

void Imm::initialize(const Fix& fix, double t_s) {
  for (Ekf& m : models_) m.initialize(fix, t_s);
  if (config_.enabled) mu_ = {1.0 - config_.initial_maneuver_probability, config_.initial_maneuver_probability};
  combine();
}

void Imm::combine() {
  // Bar-Shalom et al. 2001, Eq. 11.6.6-20/21: the moment-matched mixture.
  const Eigen::Index n = models_.front().dimension();
  s_ = State::Zero(n);
  for (std::size_t j = 0; j < models_.size(); ++j) s_ += mu_[j] * models_[j].state();
  P_ = Covariance::Zero(n, n);
  for (std::size_t j = 0; j < models_.size(); ++j) {
    const State d = models_[j].state() - s_;
    P_ += mu_[j] * (models_[j].covariance() + d * d.transpose());
  }
  P_ = (0.5 * (P_ + P_.transpose())).eval();
}

void Imm::turn(double turn_rad) {
  for (Ekf& m : models_) m.turn(turn_rad);
  combine();
}

bool Imm::constrain_position(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  bool moved = false;
  for (Ekf& m : models_) moved |= m.constrain_position(lo, hi);
  if (!moved) return false;
  combine();
  // The mixture of positions inside the box is inside it; only rounding (weights summing
  // to 1 + 1e-16 times a wall's coordinate) can put it a hair outside.
  for (Eigen::Index k = 0; k < 2; ++k) s_[k] = std::clamp(s_[k], lo[k], hi[k]);
  return true;
}

TrackStep Imm::update(double t_s, const Eigen::VectorXd& rss, const Eigen::VectorXd& sigma,
                      const std::optional<Eigen::Vector2d>& start) {
  const std::size_t r = models_.size();
  const Ekf& first = models_.front();
  const auto n_leds = static_cast<Eigen::Index>(first.map().leds.size());
  const double dt = t_s - first.time_s();
  const bool steps = initialized() && std::isfinite(t_s) && rss.size() == n_leds &&
                     (sigma.size() == 0 || sigma.size() == n_leds) && dt >= 0.0 && dt <= first.config().max_dt_s;
  if (!steps) {
    // Refused or a gap that drops the track: every model says the same; nothing to mix.
    TrackStep step;
    for (Ekf& m : models_) step = m.update(t_s, rss, sigma, start);
    combine();
    return step;
  }

  // Interaction (Eqs. 11.6.6-6 to 11.6.6-11): predicted model probabilities
  // c_j = sum_i p_ij mu_i and each model's start, the mixture of all with weights
  // mu_i|j = p_ij mu_i / c_j. Two models: p_jj = exp(-dt / sojourn_j).
  std::vector<double> c(r, 0.0);
  std::vector<std::vector<double>> w(r, std::vector<double>(r, 0.0));  // w[i][j] = p_ij mu_i
  for (std::size_t i = 0; i < r; ++i) {
    const double stay = r == 1 ? 1.0 : std::exp(-dt / sojourn_s_[i]);
    for (std::size_t j = 0; j < r; ++j) {
      w[i][j] = (i == j ? stay : (1.0 - stay) / static_cast<double>(r - 1)) * mu_[i];
      c[j] += w[i][j];
    }
  }
  if (r > 1) {
    std::vector<State> s0(r);
    std::vector<Covariance> P0(r);
    for (std::size_t j = 0; j < r; ++j) {
      s0[j] = State::Zero(first.dimension());
      for (std::size_t i = 0; i < r; ++i) s0[j] += (w[i][j] / c[j]) * models_[i].state();
      P0[j] = Covariance::Zero(first.dimension(), first.dimension());
      for (std::size_t i = 0; i < r; ++i) {
        const State d = models_[i].state() - s0[j];
        P0[j] += (w[i][j] / c[j]) * (models_[i].covariance() + d * d.transpose());
      }
    }
    for (std::size_t j = 0; j < r; ++j) models_[j].set_estimate(s0[j], P0[j]);
  }

  // Model-matched filtering, then the model probabilities (Eq. 11.6.6-16):
  // mu_j proportional to Lambda_j c_j, in logs (the likelihoods of 5 LEDs at this
  // noise are far outside a double's range).
  std::vector<TrackStep> steps_of(r);
  std::vector<double> log_post(r, -std::numeric_limits<double>::infinity());
  for (std::size_t j = 0; j < r; ++j) {
    steps_of[j] = models_[j].update(t_s, rss, sigma, start);
    const TrackStatus st = steps_of[j].status;
    if (st != TrackStatus::bad_input && std::isfinite(steps_of[j].log_likelihood) && c[j] > 0.0)
      log_post[j] = steps_of[j].log_likelihood + std::log(c[j]);
  }
  const double top = *std::max_element(log_post.begin(), log_post.end());
  if (std::isfinite(top)) {
    double sum = 0.0;
    for (std::size_t j = 0; j < r; ++j) sum += (mu_[j] = std::exp(log_post[j] - top));
    for (double& m : mu_) m /= sum;
  } else {
    mu_ = c;  // no model could be judged: the prior probabilities
  }
  combine();

  const auto best = static_cast<std::size_t>(std::max_element(mu_.begin(), mu_.end()) - mu_.begin());
  TrackStep step = steps_of[best];
  if (step.status == TrackStatus::ok || step.status == TrackStatus::degraded) {
    std::string why = not_ok_reason(first.config(), step.leds_used, position_sigma_m(), tilt());
    if (step.status == TrackStatus::degraded) step.message.clear();  // the model's own reason, maybe no longer true
    step.status = why.empty() ? TrackStatus::ok : TrackStatus::degraded;
    if (!why.empty()) step.message = std::move(why);
  }
  return step;
}

}  // namespace vlp
