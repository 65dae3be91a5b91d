#pragma once
// Tracking: extended Kalman filter of Table II with a constant-velocity state
// s = [x, y, vx, vy] (and, when the receiver's tilt is estimated, its normal's slopes
// [tx, ty] as a Gauss-Markov process; when a gain common to all LEDs is, its logarithm
// ln g last, another), the RSS channel model as measurement function,
// R from Allan variance and the model error (noise_model.hpp), Mahalanobis gating per
// LED, an iterated measurement update and a Joseph-form covariance update.
#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "vlp/alsq.hpp"
#include "vlp/map.hpp"

namespace vlp {

struct EkfConfig {
  double accel_noise_mps2 = 0.5;          // white-acceleration spectral density sqrt(q), Q of Table II step 5
  double initial_velocity_sigma_mps = 1.0;
  double gate_probability = 1e-3;         // per-LED innovation test false-alarm rate (chi-square, 1 dof)
  double default_variance = 1.0;          // C_R for LEDs without a sigma
  double max_dt_s = 10.0;                 // larger gaps re-initialise from the next fix
  // Gauss-Newton iterations of the measurement update (iterated EKF). One is the plain
  // EKF of Table II; the RSS model is so curved (below a lamp its gradient vanishes,
  // at a 1 s step P spans metres) that one linearisation at the prediction can land far
  // from the posterior's mode, which the iterations find.
  int iterations = 8;
  // Estimate the receiver normal's slopes (tx, ty) as a first-order Gauss-Markov process
  // of stationary sigma tilt_sigma and correlation time tilt_tau_s (a cart or a hand
  // that tilts for a while); otherwise the map's receiver normal is used.
  bool estimate_tilt = false;
  double tilt_sigma = 0.1;                // slope, about 6 degrees
  double tilt_tau_s = 5.0;
  // Estimate a gain g common to all LEDs' RSS (h_i = g h_i(x, tilt): the receiver's
  // amplifier or supply drifting, the lamps dimming together) as ln g, a first-order
  // Gauss-Markov process of stationary sigma gain_sigma and correlation time gain_tau_s.
  bool estimate_gain = false;
  double gain_sigma = 0.1;                // of ln g, about 10 %
  double gain_tau_s = 30.0;
  // Manoeuvre detection: when the LEDs' joint NIS at the prediction exceeds its
  // chi-square quantile of this upper-tail probability, P^- is faded by NIS / k (at most
  // max_fading) before the update. 0 turns it off.
  double maneuver_probability = 0.01;
  double max_fading = 100.0;
  // An update is `ok` only when the position's largest standard deviation is at most
  // this and at least 3 LEDs were used; otherwise it is `degraded`.
  double max_ok_sigma_m = 0.15;
  // Nor when the estimated tilt lies outside the region of its stationary distribution
  // (N(0, tilt_sigma^2) per slope) that holds it with probability 1 - this: the tilt
  // states then bend the model to fit readings that are off (a blocked LED the gate let
  // through), and the position with them.
  double tilt_ok_probability = 1e-3;
  void validate() const;                  // throws ConfigError(file "EkfConfig", key)
};

// Whether the tilt (slopes; NaN: unknown, never beyond) lies outside that region, when
// estimate_tilt.
bool tilt_beyond_prior(const EkfConfig& config, const Eigen::Vector2d& tilt);

// Why an update from leds_used LEDs with this position sigma and tilt is not ok; empty
// when it is (EkfConfig::max_ok_sigma_m; tilt_ok_probability when estimate_tilt, the tilt
// NaN when unknown).
std::string not_ok_reason(const EkfConfig& config, int leds_used, double position_sigma_m,
                          const Eigen::Vector2d& tilt);

// Process noise for a receiver carried at walking pace round sharp corners (the
// triangle's 90 and 135 degree turns at 1 m/s need about 2 m/s^2).
inline EkfConfig walking_ekf() {
  EkfConfig c;
  c.accel_noise_mps2 = 2.0;
  return c;
}

// ok: updated, confident. degraded: updated from fewer than 3 LEDs or with a large
// covariance. coasting: no LED could update this step (none seen, or every one failed
// the gate): the state is the prediction. reset: re-initialised from an ALSQ fix (set
// by Tracker). not_initialized: no track. bad_input: the step was refused, nothing changed.
enum class TrackStatus { ok, degraded, coasting, reset, not_initialized, bad_input };
std::string_view to_string(TrackStatus s);

struct TrackStep {
  TrackStatus status = TrackStatus::not_initialized;
  int leds_used = 0;
  int leds_gated = 0;
  std::vector<std::size_t> gated;  // map LED indices rejected by the innovation gate
  std::vector<std::size_t> gated_low;  // those of them whose RSS was below the prediction (blocked)
  // Normalised innovation squared of the LEDs used, at the prediction, and its degrees
  // of freedom (= leds_used): chi-square distributed when the filter is consistent.
  double nis = 0.0;
  int iterations = 0;              // Gauss-Newton iterations the update took
  double fading = 1.0;             // factor P^- was faded by (manoeuvre detected when > 1)
  // Log density of all usable LEDs' RSS given the prediction, the model likelihood an
  // IMM weighs its models by (Laplace's approximation at the posterior mode, ekf.cpp).
  // 0 when no LED was usable.
  double log_likelihood = 0.0;
  std::string message;
};

// Largest standard deviation of a 2-D position covariance: sqrt of its largest eigenvalue.
double largest_sigma_m(const Eigen::Matrix2d& P);

class Ekf {
 public:
  // At most 7 states (position, velocity, tilt, log gain): no heap allocation per step.
  using State = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 7, 1>;
  using Covariance = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 7, 7>;

  explicit Ekf(RoomMap map, EkfConfig config = {});

  // Table II step 1: start from an ALSQ fix (its position and covariance), velocity 0,
  // the fix's tilt when it estimated one (else the map's). A fix covariance that is not
  // finite and positive definite is replaced by a 0.5 m sigma. A non-finite position or
  // time leaves the filter uninitialised.
  void initialize(const Fix& fix, double t_s);
  bool initialized() const { return initialized_; }

  // Predict to t_s (irregular steps allowed; t_s must not go backwards) and update with
  // whichever LEDs are finite in rss (per map LED, NaN = not seen). sigma as in
  // PositionSolver::solve (the caller folds the model error in, noise_model.hpp).
  // Only finite, positive RSS entries are used. t_s == time_s() updates without a
  // prediction; t_s < time_s() is bad_input (nothing changes); a step longer than
  // max_dt_s drops the track (not_initialized, initialized() false). With no usable LED,
  // or when the gate rejects every LED, the state is the prediction (coasting).
  // start: another position (e.g. this frame's ALSQ fix) the iterated update may start
  // from; it starts from whichever of the prediction and start has the lower posterior
  // cost, so that after a gap a prediction far off does not lead the iterations into
  // another basin of the RSS misfit.
  TrackStep update(double t_s, const Eigen::VectorXd& rss, const Eigen::VectorXd& sigma = {},
                   const std::optional<Eigen::Vector2d>& start = std::nullopt);

  // The receiver turned by turn_rad about the vertical since the last step (a gyro's or
  // odometry's heading change, positive from the map's +x towards +y): an estimated tilt
  // is fixed to the receiver's carrier, so its slopes and their covariance turn with it.
  // Nothing changes without tilt states, before initialisation or for a non-finite turn.
  void turn(double turn_rad);

  // A measurement of the tilt slopes (map frame) at the time of the next update, e.g. an
  // accelerometer's gravity direction turned into the map by the carrier's heading,
  // with standard deviation sigma per slope: that update applies it after its
  // prediction, before the LEDs (a linear Kalman update of the tilt states). Ignored
  // without tilt states, or when z or sigma is not finite or sigma <= 0.
  void observe_tilt(const Eigen::Vector2d& z, double sigma);

  // Keeps the position inside the box [lo, hi] (the room): a state outside it is
  // projected onto the nearest wall in the metric of P (velocity moves with it), the
  // estimate-projection method of Simon & Chia (2002). True when it had to move.
  bool constrain_position(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi);

  // Replaces the estimate of an initialised filter (an IMM's mixing step); s and P must
  // have dimension() entries and P be symmetric positive definite. False (nothing
  // changed) otherwise.
  bool set_estimate(const State& s, const Covariance& P);

  double x_m() const { return s_[0]; }
  double y_m() const { return s_[1]; }
  double vx_mps() const { return s_[2]; }
  double vy_mps() const { return s_[3]; }
  // Slopes (tx, ty) of the receiver normal: estimated, or the map's.
  Eigen::Vector2d tilt() const;
  // ln g of the common gain (estimate_gain), 0 otherwise; its index in the state.
  double log_gain() const { return config_.estimate_gain ? s_[gain_index()] : 0.0; }
  Eigen::Index gain_index() const { return config_.estimate_tilt ? 6 : 4; }
  static constexpr Eigen::Index tilt_index = 4;  // of tx in the state (ty follows), when estimate_tilt
  Eigen::Vector3d normal() const;
  double time_s() const { return t_; }
  Eigen::Index dimension() const { return s_.size(); }
  const State& state() const { return s_; }
  const Covariance& covariance() const { return P_; }
  // Largest standard deviation of the position (sqrt of the largest eigenvalue of its 2x2 block).
  double position_sigma_m() const;
  const EkfConfig& config() const { return config_; }
  const RoomMap& map() const { return map_; }
  // Gate on nu_i^2 / S_ii: the chi-square (1 dof) quantile exceeded with gate_probability.
  double gate_threshold() const { return gate_chi2_; }

 private:
  RoomMap map_;
  EkfConfig config_;
  double gate_chi2_ = 0.0;
  std::vector<double> maneuver_chi2_;  // by number of LEDs
  bool initialized_ = false;
  double t_ = 0.0;
  std::optional<std::pair<Eigen::Vector2d, double>> pending_tilt_;  // observe_tilt for the next update
  State s_;
  Covariance P_;
};

}  // namespace vlp
