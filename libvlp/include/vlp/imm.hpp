#pragma once
// Interacting multiple model (IMM) filter over the EKF of Table II (ekf.hpp): two
// constant-velocity EKFs, a quiet one of small white acceleration, which smooths
// straight stretches and stops, and a manoeuvre one of large, which follows turns. Blom & Bar-Shalom's cycle (Bar-Shalom, Li, Kirubarajan,
// "Estimation with Applications to Tracking and Navigation", 2001, Sec. 11.6.6):
// mixing through a Markov switching matrix, one EKF update per model, model
// probabilities from the innovation likelihoods, and the combined estimate
// x = sum mu_j x_j, P = sum mu_j (P_j + (x_j - x)(x_j - x)^T), which is what the
// tracker reports (so its NEES is that of the mixture).
//
// Why an IMM and not a single EKF whose Q a manoeuvre detector inflates (the EKF's
// adaptive fading, which both models keep): with q large enough for the triangle's
// 90-135 degree corners (2 m/s^2) the single EKF barely smooths, EKF/fix mean error
// 0.997 (Allan R) and 0.845 (scaled R) at 10 Hz, 20 seeds; a small q lags at the corners
// until the tracker declares the track lost. The IMM's manoeuvre model takes over
// within a frame or two of a corner and the quiet model once the path is straight:
// 0.71 / 0.68 (README, "Track against fix"; tests/test_tracker.cpp asserts <= 0.8).
#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <vector>

#include "vlp/alsq.hpp"
#include "vlp/ekf.hpp"
#include "vlp/map.hpp"

namespace vlp {

struct ImmConfig {
  // false: the EKF alone (the manoeuvre model), an IMM of one model.
  bool enabled = true;
  // The models' white-acceleration densities sqrt(q), as multiples of the EkfConfig's
  // accel_noise_mps2 (one knob, e.g. vlp track --accel-noise, still scales both). At
  // the walking default of 2 m/s^2: 0.2 (quiet) and 4 (manoeuvre), the best of those
  // measured on the triangle, a smooth walk and a stop-and-go square at 1-50 Hz
  // (quiet 0.1-0.2, manoeuvre 2-8 m/s^2; a manoeuvre model of 2 follows a 135 degree
  // corner at 10 Hz too slowly and the track is reset there).
  double quiet_accel_factor = 0.1;
  double maneuver_accel_factor = 2.0;
  // Mean time spent in each model before switching: the Markov matrix of a step dt has
  // p_jj = exp(-dt / sojourn_j), so that it means the same at every frame rate. A quiet
  // sojourn of 1 s mixes the models strongly across a 1 s step, where the quiet model's
  // prediction in a curve would otherwise pull the track off the fixes: EKF/fix 1.010 /
  // 1.023 on the smooth walk at 1 Hz with 5 s, 1.000 with 1 s (60 seeds); at 10 Hz
  // 0.68-0.75 against 0.67-0.74. (On the 1 Hz field runs 5 s did better, mean 0.150
  // against 0.155 m over all runs; the simulated walk decided.)
  double quiet_sojourn_s = 1.0;
  double maneuver_sojourn_s = 1.0;
  double initial_maneuver_probability = 0.5;
  void validate() const;  // throws ConfigError(file "ImmConfig", key)
};

class Imm {
 public:
  using State = Ekf::State;
  using Covariance = Ekf::Covariance;

  Imm(RoomMap map, EkfConfig ekf, ImmConfig imm = {});

  // Every model starts from the fix (Ekf::initialize); probabilities from the config.
  void initialize(const Fix& fix, double t_s);
  bool initialized() const { return models_.front().initialized(); }

  // One IMM cycle (mix, predict and update each model, weigh, combine), with the
  // arguments, checks and statuses of Ekf::update. The step returned is the most
  // probable model's, its status judged on the combined covariance; a refused step
  // (bad_input, a gap beyond max_dt_s) changes nothing but what Ekf::update would.
  TrackStep update(double t_s, const Eigen::VectorXd& rss, const Eigen::VectorXd& sigma = {},
                   const std::optional<Eigen::Vector2d>& start = std::nullopt);

  // Ekf::turn on every model, then the combination again.
  void turn(double turn_rad);
  // Ekf::observe_tilt on every model (applied at the next update).
  void observe_tilt(const Eigen::Vector2d& z, double sigma) {
    for (Ekf& m : models_) m.observe_tilt(z, sigma);
  }

  // Ekf::constrain_position on every model, then the combination again.
  bool constrain_position(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi);

  double x_m() const { return s_[0]; }
  double y_m() const { return s_[1]; }
  double vx_mps() const { return s_[2]; }
  double vy_mps() const { return s_[3]; }
  Eigen::Vector2d tilt() const;
  // ln g of the common gain (EkfConfig::estimate_gain), 0 otherwise.
  double log_gain() const {
    const Ekf& m = models_.front();
    return m.config().estimate_gain ? s_[m.gain_index()] : 0.0;
  }
  double time_s() const { return models_.front().time_s(); }
  const State& state() const { return s_; }
  const Covariance& covariance() const { return P_; }
  double position_sigma_m() const;
  // Model probabilities mu_j: [quiet, manoeuvre] (one entry when disabled).
  const std::vector<double>& probabilities() const { return mu_; }
  const Ekf& model(std::size_t j) const { return models_.at(j); }
  std::size_t model_count() const { return models_.size(); }
  const ImmConfig& config() const { return config_; }

 private:
  void combine();

  ImmConfig config_;
  std::vector<Ekf> models_;  // [quiet, manoeuvre], or the EKF alone
  std::vector<double> sojourn_s_;
  std::vector<double> mu_;
  State s_;
  Covariance P_;
};

}  // namespace vlp
