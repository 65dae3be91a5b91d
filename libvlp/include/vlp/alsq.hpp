#pragma once
// Static positioning: the paper's adaptive least squares (ALSQ, Eqs. 13-21) weighted by
// R = C_R I (Eq. 15) or R = diag(sigma_i^2) (Eq. 22; noise_model.hpp adds the model
// error to sigma_i), with HDOP (Eqs. 24-27), a global initial guess, a Levenberg-Marquardt
// option, outlier (blocked) LED rejection, a 3-D mode and a mode that estimates the
// receiver's tilt with its position.
#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "vlp/map.hpp"

namespace vlp {

enum class FixStatus {
  ok,
  outliers_dropped,  // converged after dropping LEDs whose RSS disagreed (e.g. a blocked lamp)
  // The residual test failed and leaving out another LED would have passed it as well:
  // the frame cannot tell which LED is off. A position with a covariance that spans the
  // fits without each suspect, but not one the fix stands behind (not ok()).
  ambiguous,
  too_few_leds,      // fewer usable LEDs than unknowns + 1 (3 in 2-D, 4 in 3-D)
  no_convergence,
  bad_input,         // wrong vector sizes and the like
  inconsistent,      // the residual test fails and too few LEDs are left to find the bad one
  outside_room,      // converged to a point outside the room: the RSS fit nowhere inside
};
std::string_view to_string(FixStatus s);

// x with P(X > x) = upper_tail_probability for X ~ chi-square with dof degrees of
// freedom (dof >= 1, probability in (0, 1); NaN otherwise).
double chi_square_quantile(double upper_tail_probability, int dof);

// d^T P^-1 d of a horizontal error d under its 2x2 covariance P (chi-square with 2 dof
// where P is right; inside the 95 % ellipse when <= chi_square_quantile(0.05, 2)); NaN
// where P is not finite and positive definite.
double horizontal_nees(const Eigen::Matrix2d& P, const Eigen::Vector2d& d);

// A noise sigma that R (Eq. 22) can use: > 0 with sigma^2 and 1 / sigma^2 ordinary
// numbers. One that over- or underflows (1e160, 1e-170) would give an infinite or zero
// weight; callers treat it as no sigma (C_R, Eq. 15).
inline bool usable_sigma(double sigma) {
  const double var = sigma * sigma;
  return sigma > 0.0 && std::isnormal(var) && std::isfinite(1.0 / var);
}

enum class SolverKind { alsq, lm };

struct AlsqConfig {
  SolverKind solver = SolverKind::alsq;
  bool solve_height = false;    // 3-D mode: estimate z too (needs >= 4 LEDs)
  // Estimate the receiver's tilt with its position: state [x, y, tx, ty] with the normal
  // n = (tx, ty, 1) / |.| and a prior of tilt_prior_sigma on tx and ty about the map's
  // receiver normal (level, or its roll and pitch: the tilt of one fix is poorly
  // determined by a few LEDs; the prior keeps it near the map's unless the RSS say
  // otherwise). Not with solve_height. The default is the tracker's (EkfConfig::
  // tilt_sigma): a fix whose prior is narrower than the tilts the receiver takes is
  // biased and over-confident (slopes of sd 0.1 under a prior of 0.05: 87 % of the
  // truths inside the 95 % ellipse, rmse 0.11 m against 0.08 m).
  bool estimate_tilt = false;
  double tilt_prior_sigma = 0.1;  // slope, about 6 degrees
  // A gain common to all LEDs (the model error they share: noise_model.hpp), as a further
  // unknown under a zero-mean prior of this relative sigma, eliminated from the fix (it
  // widens R along the RSS vector). 0: none (the paper's Eqs. 15 and 22).
  double common_gain_sigma = 0.0;
  double lambda1 = 1.3;         // Eq. 21, lr growth when the misclosure shrinks
  double lambda2 = 0.7;         // Eq. 21, lr shrink when it grows
  double initial_lr = 0.5;
  // Upper bound of lr. Eq. 21 alone lets lr grow without limit; beyond 1 the step
  // overshoots the Gauss-Newton point and beyond 2 it diverges, so lr is capped here.
  double max_lr = 1.0;
  // ALSQ converges only linearly where the Gauss-Newton curvature is poor (under an LED,
  // with noise): a few fixes in a thousand need more than 100 iterations.
  int max_iterations = 500;
  double tolerance_m = 1e-10;   // stop when the step is below this
  double grid_step_m = 0.25;    // global initial guess: coarse grid over the room (at most 400 points a side)
  int grid_candidates = 3;      // 2-D: refine from this many best distinct grid local minima
  double default_variance = 1.0;  // C_R of Eq. 15, used for LEDs without a sigma
  // The residual test is only meaningful when R describes the real noise (sigma from
  // Allan variance, or a realistic C_R): with C_R far above the true variance it never fails.
  bool reject_outliers = true;
  double outlier_probability = 1e-4;  // chi-square test false-alarm rate
  // Drop only an LED that reads below what the others predict (blocked, shadowed): on
  // real data the brighter-than-modelled reading is mostly the model's own error.
  bool reject_only_low = true;
  // A second minimum of the fit (a mirror image) inside the room, with at least this
  // probability of being the right one (w / (1 + w) for its likelihood ratio w), makes
  // the fix ambiguous.
  double rival_probability = 0.05;
  // Prior probability that an LED's light is shadowed in a frame (as the tracker's,
  // TrackerConfig::shadow_probability). A fix that passes its test is weighed against
  // reading each of its LEDs as shadowed (alsq.cpp); 0: not weighed. It costs a fit per
  // LED on frames of at least four (2-D) or five (3-D) LEDs.
  double shadow_probability = 0.05;
  // Such a shadow, at least rival_probability likely and apart from the fix, makes it
  // ambiguous when the position's sigma over the hypotheses exceeds this (the tracker's
  // EkfConfig::max_ok_sigma_m): a shadow that moves the fix a few centimetres does not.
  double max_shadow_sigma_m = 0.15;
  // Eq. 25 takes R as right. Where the residuals spread wider than R says (the a
  // posteriori variance factor chi2 / dof above 1; on real data R holds the model error
  // only in part), P is scaled by that factor, so that its ellipse keeps its coverage.
  bool scale_covariance_by_residuals = true;
  // A fix further than this plus 3 of its standard deviations outside the room's walls
  // is outside_room, not ok; of those 3 sd at most max_wall_allowance_m counts (a fix
  // further out is further than that from any receiver in the room, whatever its sd).
  double outside_room_margin_m = 0.25;
  double max_wall_allowance_m = 0.5;
  void validate() const;        // throws ConfigError(file "AlsqConfig", key)
};

struct Fix {
  Eigen::Vector3d position_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // (H^T R^-1 H)^-1, Eq. 25; z row/col zero in 2-D
  double hdop = std::numeric_limits<double>::quiet_NaN();  // Eq. 27
  int iterations = 0;
  double chi2 = 0.0;            // weighted residual sum of squares at the solution
  FixStatus status = FixStatus::bad_input;
  std::string message;
  std::vector<std::size_t> used;     // map LED indices in the solution
  std::vector<std::size_t> dropped;  // outliers removed (rejected, e.g. blocked), in the order they were removed
  // The residual test failed and leaving out any one of these map LEDs (the dropped one
  // among them) passes it: this frame cannot tell which is off, a track can. The
  // covariance then spans the fits without each (weighted by their likelihoods). Named
  // when the first drop is the ambiguous one; when a later one is, the status says so
  // and the message names the LED, but this stays empty.
  std::vector<std::size_t> suspects;
  // estimate_tilt: the slopes (tx, ty) of the receiver normal; NaN otherwise.
  Eigen::Vector2d tilt = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  // Per map LED, NaN for LEDs not used: the misclosure P_i - h_i at the solution (Eq. 14)
  // and the redundancy number 1 - H_i (H^T R^-1 H)^-1 H_i^T / R_ii, the share of the
  // LED's error that shows in its residual (E[residual^2] = redundancy R_ii), which the
  // online estimate of the model error needs.
  Eigen::VectorXd residual;
  Eigen::VectorXd redundancy;
  // A position the fix stands behind.
  bool ok() const { return status == FixStatus::ok || status == FixStatus::outliers_dropped; }
  // A position with a covariance that describes it: ok, or ambiguous (what a track, which
  // can tell the suspects apart, and error statistics over every estimate use).
  bool has_position() const { return ok() || status == FixStatus::ambiguous; }
  // No position the readings fit (not for want of LEDs): a track updated from them is not
  // confirmed either.
  bool fits_nowhere() const {
    return status == FixStatus::inconsistent || status == FixStatus::outside_room ||
           status == FixStatus::no_convergence;
  }
};

class PositionSolver {
 public:
  explicit PositionSolver(RoomMap map, AlsqConfig config = {});

  // rss: one entry per map LED, NaN for an LED not seen (any entry that is not finite
  // and > 0 counts as not seen). sigma: per map LED RSS standard deviation (Eq. 22);
  // empty, or an entry NaN / inf / <= 0, means C_R (Eq. 15).
  // initial: start here instead of the global grid search (z ignored in 2-D).
  // HDOP (Eqs. 24-27) uses the variance factor sigma^2 = mean of R_ii over the LEDs
  // used (= C_R when R = C_R I), so it is independent of the overall noise level.
  // When the residual test fails but fewer than unknowns + 2 LEDs are in view, no LED
  // can be isolated: the fix is inconsistent (its position is returned, not ok).
  Fix solve(const Eigen::VectorXd& rss, const Eigen::VectorXd& sigma = {},
            const std::optional<Eigen::Vector3d>& initial = std::nullopt) const;

  const RoomMap& map() const { return map_; }
  const AlsqConfig& config() const { return config_; }

 private:
  RoomMap map_;
  AlsqConfig config_;
  struct Grid;  // precomputed predicted RSS over the room for the initial guess
  std::shared_ptr<const Grid> grid_;
  std::vector<double> chi2_limit_;  // residual test threshold, indexed by degrees of freedom
};

}  // namespace vlp
