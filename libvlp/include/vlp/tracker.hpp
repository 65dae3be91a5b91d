#pragma once
// One receiver's positioning, frame by frame: the ALSQ fix of every RSS frame (Eqs.
// 13-27), R from the noise model (noise_model.hpp: Allan sigma, Eq. 22, plus the model
// error, or the paper's R), and the EKF of Table II (two of them in the IMM of imm.hpp:
// a quiet and a manoeuvre model) started from the first good fix,
// re-initialised from the fix when the track is lost. vlp-track, `vlp track` and the
// evaluations all use this class, so that the service and the tools cannot disagree.
//
// The track is lost when, for lost_after_frames frames in a row, the gate rejected
// every LED, or the normalised innovation squared exceeded its chi-square bound, or the
// track and an ok fix disagreed beyond their joint covariance (the same test each
// frame or any of them). Until it is re-initialised
// such a step is degraded, never ok. So is an update on a frame whose fix found no
// position the readings fit (inconsistent, outside_room, no_convergence), and every
// update after one that may be wrong until a clean fix confirms the track
// (TrackerConfig::confirm_probability). An LED rejected as low is held out of the next
// frames' updates while its reading still says shadowed (TrackerConfig::
// shadow_memory_s), and those tests then take the fix made without it.
//
// Noise bookkeeping: per-row sigmas (a CSV's sigma_<led> columns) win over the Allan
// estimates (set_noise_sigma); an LED without an estimate while others have one gets the
// largest of them (mixing C_R with measured sigmas would weight it by an unrelated
// scale; the largest measured sigma is the cautious choice).
// paper kind without any sigma: R = C_R I, harmless to ALSQ (its solution does not
// depend on the scale) but not to the EKF, whose P and R must describe the real noise,
// so the EKF uses the a-posteriori variance factor of Eq. 25, sigma0^2 = chi2 / (LEDs
// used - 2), averaged over the fixes so far: R = C_R sigma0^2 I.
#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "vlp/alsq.hpp"
#include "vlp/ekf.hpp"
#include "vlp/imm.hpp"
#include "vlp/map.hpp"
#include "vlp/noise_model.hpp"

namespace vlp {

struct TrackerConfig {
  AlsqConfig alsq;
  EkfConfig ekf = walking_ekf();  // the IMM's manoeuvre model
  ImmConfig imm;
  NoiseModelConfig noise;
  int lost_after_frames = 3;
  double lost_probability = 1e-4;  // false-alarm rate of the NIS and track-fix agreement tests
  // False-alarm rate of the test on the update's turn of the tilt, made when the fix
  // left out an LED the track does not find blocked (the update is then degraded).
  // Lenient: a miss is an ok position metres off, a false alarm a degraded one.
  double bent_tilt_probability = 0.05;
  // Prior probability that an LED's light is shadowed in a frame (a person or a cart
  // between lamp and receiver). An ok update is degraded when reading one or two of its
  // LEDs as shadowed fits the rest outside its 95 % ellipse, and the position's sigma
  // over both hypotheses, each at its posterior probability, exceeds max_ok_sigma_m.
  double shadow_probability = 0.05;
  // How long a shadow is expected to last, s: an LED rejected as low (blocked) is read as
  // shadowed in the next frames with a prior that decays from its posterior of a shadow
  // then to shadow_probability over this time, and while that prior is at least one half
  // it is left out of the update as long as its reading says shadowed is the likelier.
  // 0: every frame's prior is shadow_probability.
  double shadow_memory_s = 1.0;
  // An update degraded because it may be wrong (any test above, or a tilt beyond its
  // prior; not a wide covariance or too few LEDs) leaves the track unconfirmed, and so
  // does a start from the whole room or from a fix that dropped LEDs: later updates
  // pass those tests against a state the suspect readings have moved. They stay
  // degraded until the frame's fix has status ok (no LED dropped) and agrees with the
  // track inside their joint region of probability 1 - confirm_probability.
  double confirm_probability = 0.05;
  bool constrain_to_room = true;   // keep the track inside the map's walls
  void validate() const;           // throws ConfigError(file "TrackerConfig", key)
};

// The configuration a Tracker on this map runs with. A map that says how far its
// receiver normal is trusted ([receiver] model_tilt_error, which vlp calibrate
// measures) has the tilt estimated about that normal under that prior, as the fixes do
// (model_error_alsq), when it is not estimated already and R holds the model error.
TrackerConfig tracker_config_for(const RoomMap& map, TrackerConfig config);

struct TrackerOutput {
  Fix fix;                    // this frame's ALSQ fix
  TrackStep step;             // the EKF step; status reset when (re-)initialised from the fix
  bool have_track = false;    // position, velocity and covariance are valid
  Eigen::Vector2d position_m = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector2d tilt = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  double gain = std::numeric_limits<double>::quiet_NaN();  // common gain g (EkfConfig::estimate_gain), else NaN
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();  // of [x, y, vx, vy]
  double position_sigma_m = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::size_t> rejected;  // LEDs rejected as blocked this frame (fix outliers, held as still
                                      // shadowed, EKF gate below)
  Eigen::VectorXd sigma;      // sqrt(R_ii) used this frame per map LED (NaN: not seen; empty: C_R)
};

class Tracker {
 public:
  Tracker(RoomMap map, TrackerConfig config);

  // Allan (white) sigma of map LED led; NaN or unusable: no estimate.
  void set_noise_sigma(std::size_t led, double sigma);
  // One frame at t_s (seconds on any fixed origin, not going backwards: restart() first
  // when the source's clock steps back). rss per map LED (NaN: not seen); row_sigma per
  // map LED (NaN or empty: none) overrides the Allan sigma for this frame.
  TrackerOutput step(double t_s, const Eigen::VectorXd& rss, const Eigen::VectorXd& row_sigma = {});
  // The receiver turned by turn_rad about the vertical since the last frame (Ekf::turn):
  // call before the frame's step when a gyro or odometry tells the heading.
  void turn(double turn_rad) { filter_.turn(turn_rad); }
  // A measurement of the tilt slopes for the next frame (Ekf::observe_tilt): call before
  // that frame's step, e.g. with an accelerometer's tilt turned into the map frame.
  void observe_tilt(const Eigen::Vector2d& slopes, double sigma) { filter_.observe_tilt(slopes, sigma); }
  // Forget the track (not the noise estimates): the next frame starts a new one.
  void restart();

  const RoomMap& map() const { return solver_.map(); }
  const TrackerConfig& config() const { return config_; }
  const Imm& filter() const { return filter_; }
  // The relative model error e_i in use (noise kind model_error).
  const Eigen::VectorXd& model_error() const { return model_error_.model_error(); }

 private:
  Eigen::VectorXd white_sigma(const Eigen::VectorXd& row_sigma) const;
  // The RSS the channel model gives map LED led at xy, under f's tilt and common gain.
  double model_rss(const Imm& f, std::size_t led, const Eigen::Vector2d& xy) const;
  // Of led's reading alone against f: the log odds of a shadow (the reading uniform on
  // [0, h], h what f predicts) against the reading as modelled (the density the update of
  // f from it gives it, its Laplace log density) under the prior probability prior of a
  // shadow. +inf where f's gate rejects it as low, -inf where it reads at or above h,
  // NaN where the update used it not for another reason.
  double shadow_log_odds(const Imm& f, double t_s, std::size_t led, double reading, double prior,
                         const Eigen::VectorXd& sigma) const;
  // Of the explanations of this frame by one or two shadowed LEDs that put the receiver
  // outside the update's 95 % ellipse, the one that widens the position's sigma most
  // beyond max_ok_sigma_m, weighed by its posterior probability (none: empty).
  struct ShadowRival {
    std::vector<std::size_t> shadowed;
    double distance_m = 0.0;
    double probability = 0.0;
    double sigma_m = 0.0;  // the position's largest sigma over both hypotheses
  };
  ShadowRival shadow_rival(const Imm& before, double t_s, const Eigen::VectorXd& rss, const Eigen::VectorXd& rss_ekf,
                           const Eigen::VectorXd& sigma, const TrackStep& st, const Eigen::VectorXd& prior) const;
  void initialize(const Fix& fix, double t_s, TrackerOutput& out, const std::string& why);

  TrackerConfig config_;
  PositionSolver solver_;
  Imm filter_;
  ModelErrorEstimator model_error_;
  Eigen::VectorXd allan_sigma_;
  double factor_sum_ = 0.0;  // paper kind: sum of chi2 / dof of the fixes made with R = C_R I
  std::size_t factor_count_ = 0;
  int gated_run_ = 0, nis_run_ = 0, disagree_run_ = 0, any_run_ = 0;
  double disagree_chi2_ = 0.0;  // 2 dof bound of the track-fix test
  double confirm_chi2_ = 0.0;   // and of the fix's confirmation of the track
  std::vector<double> nis_limit_;  // by degrees of freedom
  // Why the track is unconfirmed (TrackerConfig::confirm_probability); empty: it is not.
  std::string unconfirmed_;
  // Per map LED, when it was last rejected as low (NaN: never, or before a restart), and
  // its posterior probability of a shadow then (TrackerConfig::shadow_memory_s).
  Eigen::VectorXd last_low_s_, shadow_start_;
};

}  // namespace vlp
