#pragma once
// The observation covariance R of ALSQ (Eqs. 15, 17, 22) and the EKF (Table II), and an
// online estimate of its model part.
//
// paper:       R = diag(sigma_i^2) with sigma_i from Allan variance (Eq. 22), or C_R I
//              (Eq. 15) without it. On real data this is not the whole error: the
//              channel model's constants are off by a few percent, far more than the
//              white noise, and a residual test calibrated on white noise alone rejects
//              good LEDs.
// model_error: R_ii = sigma_i^2 + (e_i P_i)^2, the white noise Allan variance measures
//              plus the channel model's own error, relative to the RSS (a gain off by
//              5 % errs by 5 % of P_i wherever the receiver is). e_i comes from a
//              calibration survey (Led::model_error, `vlp calibrate`) and is re-estimated
//              online from each LED's fix residuals by a variance-component estimate:
//              with v_i a fix's residual and r_i its redundancy number, E[v_i^2] =
//              r_i R_ii (Foerstner 1979), i.e. E[v_i^2] = r_i sigma_i^2 + r_i P_i^2 e_i^2,
//              linear in the two components; over a window they are the weighted least
//              squares (weights 1 / Var(v^2) = 1 / (2 (r R)^2)) non-negative solution,
//              with the map's e_i as a prior worth prior_fixes fixes that is forgotten
//              with the window's oldest data. Where neither Allan variance nor the map
//              give R a scale, the first warmup_fixes fixes use C_R I (Eq. 15) while the
//              estimate gathers data. Weights that start wrong bias the components
//              (a de-weighted LED shows the position's error in its residual), so an
//              unknown e starts at 0, not at a guess. An LED whose sigma_i
//              Allan variance measured keeps it; without one sigma_i is estimated too.
#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "vlp/alsq.hpp"
#include "vlp/map.hpp"

namespace vlp {

enum class NoiseModelKind { paper, model_error };
std::string_view to_string(NoiseModelKind k);

struct NoiseModelConfig {
  NoiseModelKind kind = NoiseModelKind::model_error;
  // e_i of LEDs whose map gives no model_error; negative: unknown (starts at 0, and the
  // online estimate finds it).
  double default_model_error = -1.0;
  bool online = true;            // re-estimate e_i from the fix residuals
  double warmup_fixes = 20.0;    // without any scale for R: fixes with C_R I first
  double window_fixes = 300.0;   // effective length of the (exponential) window
  double prior_fixes = 30.0;     // weight of the map's e_i, in fixes
  double max_model_error = 0.5;
  void validate() const;         // throws ConfigError(file "NoiseModelConfig", key)
};

// sqrt(R_ii) of the model_error kind for one frame, per map LED: sqrt(sigma_i^2 +
// (e_i P_i)^2). sigma: white sigma per map LED (empty, or an entry that is not a
// usable_sigma, counts as 0); e: per map LED. NaN where rss_i is not finite and > 0.
Eigen::VectorXd observation_sigma(const Eigen::VectorXd& rss, const Eigen::VectorXd& sigma,
                                  const Eigen::VectorXd& e);

// Online variance-component estimate of each LED's relative model error e_i and, where
// Allan variance gave no sigma_i, of its white sigma too.
class ModelErrorEstimator {
 public:
  // prior: e_i per map LED (map_model_error; NaN: unknown).
  ModelErrorEstimator(Eigen::VectorXd prior, const NoiseModelConfig& config);
  // One fix's residuals (Fix::residual, Fix::redundancy) with the frame's RSS and the
  // measured white sigma (as for observation_sigma; empty or NaN: not measured).
  // Fixes that are not ok are ignored.
  void add(const Fix& fix, const Eigen::VectorXd& rss, const Eigen::VectorXd& sigma);
  const Eigen::VectorXd& model_error() const { return e_; }
  // The white sigma estimated from the residuals (0 until there is evidence of one),
  // for LEDs without a measured sigma.
  const Eigen::VectorXd& white_sigma() const { return s_; }
  // sigma per map LED for observation_sigma: the measured one where usable, else the
  // estimated one.
  Eigen::VectorXd sigma_or_estimate(const Eigen::VectorXd& measured) const;
  const Eigen::VectorXd& prior() const { return prior_; }
  double fixes() const { return fixes_; }
  // Whether R has an absolute scale: a measured sigma, a known e, or warmup_fixes fixes
  // of online estimate.
  bool has_scale(const Eigen::VectorXd& measured) const;

 private:
  Eigen::VectorXd prior_, e_, s_;
  // Exponentially weighted normal equations per LED of v^2 = r s^2 + r P^2 e^2.
  Eigen::VectorXd a00_, a01_, a11_, b0_, b1_, count_;
  Eigen::VectorXd count_total_;  // fixes seen per LED, for the prior's age
  double forget_ = 1.0;
  double prior_fixes_ = 0.0;
  double max_e_ = 0.5;
  double warmup_ = 0.0;
  double fixes_ = 0.0;
  bool prior_known_ = false;
};

// The model error's components from a calibration survey. Per survey row, z_i = ln P_i -
// ln h_i at the known position: the relative error the channel model makes. Its parts
// are not independent across the LEDs: a gain they share (the receiver's, the lamps'
// supply) moves every z_i alike, and a tilt of the receiver moves them along its
// Jacobian J (z_i ~ J_i t). Treated as independent, per LED, those parts make the far
// LEDs (large incidence angles, where a tilt moves ln P most) look as trustworthy as
// any, and their shared error biases the fix; measured apart, R is
//   R = diag(sigma_i^2 + (e_i P_i)^2) + sigma_g^2 P P^T + sigma_t^2 (P J)(P J)^T
// (P J: row i is P_i J_i), the last two terms what a fix with the common gain
// (AlsqConfig::common_gain_sigma) and the tilt (estimate_tilt, tilt_prior_sigma) as
// unknowns under priors of those sigmas (about 1 and the map's normal) carries. The
// components are the maximum-likelihood variance components of the rows'
// z ~ N(0, sigma_g^2 1 1^T + sigma_t^2 J J^T + diag(e_i^2)), by Fisher scoring (the
// residuals' own variance components, as in Foerstner 1979 and Koch 1999), each >= 0.
struct ModelResidualRow {
  Eigen::VectorXd z;               // per map LED; NaN: not seen, or an outlier
  Eigen::Matrix<double, Eigen::Dynamic, 2> tilt_jacobian;  // d z_i / d(tx, ty), per map LED
};

struct ModelErrorComponents {
  // e_i per map LED, e_i^2 at least its standard error (beside the shared parts it is
  // weakly determined, and 0 would weight the LED without bound); NaN where the rows do
  // not determine it.
  Eigen::VectorXd led;
  double gain = 0.0;        // sigma_g, relative
  double tilt = 0.0;        // sigma_t, slope
  bool ok = false;          // converged from enough rows
  int iterations = 0;
  std::string message;
};

ModelErrorComponents estimate_model_error_components(const std::vector<ModelResidualRow>& rows,
                                                     std::size_t n_leds);

// The fix's settings for R with the model error of the map's calibration: its common
// gain and tilt as unknowns under the map's model_gain_error and model_tilt_error (the
// tilt estimated whenever the map measured its error, as level is itself a model with an
// error; not in 3-D). Unchanged where the map gives none.
AlsqConfig model_error_alsq(AlsqConfig alsq, const RoomMap& map);

// Per map LED, the relative sigma the shared components add to an LED's reading at this
// receiver position and normal, sqrt(sigma_g^2 + sigma_t^2 |J_i|^2): the diagonal of
// their part of R, for an estimator that takes R as diagonal. sigma_g is the map's
// model_gain_error, or 0 with_gain false (for an estimator that carries the common gain
// as a state); sigma_t its model_tilt_error. NaN where the LED does not reach the
// receiver.
Eigen::VectorXd shared_model_error(const RoomMap& map, const Eigen::Vector3d& position_m,
                                   const Eigen::Vector3d& normal, bool with_gain = true);

// e_i per map LED: the map's model_error, or default_model_error where it has none
// (NaN when that is negative: unknown).
Eigen::VectorXd map_model_error(const RoomMap& map, const NoiseModelConfig& config);

}  // namespace vlp
