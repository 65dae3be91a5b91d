#pragma once
// LED calibration from a survey: RSS recorded at known receiver positions (a receiver
// carried to marked points, or a run with ground truth). The channel model (Eqs. 9-10,
// lambertian.hpp) is only as good as its constants: a map's nominal gains and orders are
// typically 5-35 % off, far more than the white noise. Each LED's constants depend only
// on its own readings, so each LED is fitted on its own: robust nonlinear least squares
// (Gauss-Newton with Levenberg-Marquardt damping, iteratively reweighted with Tukey's
// biweight so that blocked or reflected readings get no weight) on the log RSS,
//   ln P_k - ln h(theta; r_k, n_k),
// whose residuals are relative errors, as the model error of noise_model.hpp is.
// theta: ln C (gain), m (order), the LED's x and y, the slopes of its optical axis; and,
// shared by all LEDs, the receiver's own order (fit_receiver_order).
// A survey receiver that tilts (survey_tilt_sigma) couples the LEDs through each row's
// normal: the fit then alternates between the LEDs and the rows' tilts (one tilt per
// carrier, turning with its heading, when the rows say which carrier they were on).
//
// Each fitted constant gets its standard error, s^2 (J^T W J)^-1. The model error written
// into the map is cross-validated: the survey's readings in contiguous blocks (`folds`;
// or one per recording, SurveyRow::recording), each block predicted by a fit to the
// others, and those predictions' log residuals (outliers excluded) split into their
// variance components (noise_model.hpp): each LED's own e_i, a gain common to the LEDs
// and the receiver's tilt. The in-sample residuals would understate them, most with many
// constants: a fit follows its own survey's noise.
#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "vlp/map.hpp"

namespace vlp {

struct SurveyRow {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // where the receiver was
  Eigen::VectorXd rss;                                    // per map LED, NaN: not seen
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();      // the receiver's normal there
  // Rows recorded on one carrier (a cart) share its carrier number (>= 0) and give its
  // heading (from any fixed origin, positive from the map's +x towards +y: a gyro's
  // integral): the receiver's tilt is then one tilt fixed to the carrier, turning with
  // its heading (fitted under carrier_tilt_sigma), rather than a tilt per row.
  int carrier = -1;
  double heading_rad = 0.0;
  // The carrier's own tilt at this row, measured (an accelerometer's), in the carrier's
  // frame (the map's x and y axes at heading 0, turned with the heading): the fitted
  // carrier tilt, the receiver's mounting on the carrier, adds to it.
  Eigen::Vector2d carrier_slopes = Eigen::Vector2d::Zero();
  // The recording the row comes from (>= 0; -1: not said). With rows of two or more
  // recordings the model error is cross-validated recording by recording (each predicted
  // by a fit to the others): the error the constants make on another recording, which a
  // map is calibrated for, and which blocks of one recording understate.
  int recording = -1;
};

struct CalibrationConfig {
  bool fit_gain = true;
  bool fit_order = false;
  bool fit_position = false;  // the LED's x and y (its height stays)
  bool fit_axis = false;      // the tilt of its optical axis
  // The receiver's Lambertian order (the exponent of cos(phi) at the photodiode, one for
  // every LED): a photodiode behind a filter or lens rarely has the ideal cos response.
  // Found by minimising the LEDs' joint robust cost over the order (a profile: each LED's
  // constants refitted at every order tried), within receiver_order_range.
  bool fit_receiver_order = false;
  Eigen::Vector2d receiver_order_range{0.2, 3.0};
  int folds = 5;              // cross-validation blocks for the model error (>= 2)
  double robust_k = 4.685;    // Tukey biweight cut-off, in robust standard deviations
  int max_iterations = 100;
  std::size_t min_rows = 5;   // fewer readings of an LED than this, plus its unknowns: not fitted
  // A survey receiver that tilts (a cart on an uneven floor, a hand): each row's normal
  // slopes estimated with the LEDs under a zero-mean prior of this sigma, alternating
  // with the LED fits tilt_passes times. 0: the normals of rows on no carrier are taken
  // as given.
  double survey_tilt_sigma = 0.0;
  // The prior sigma of a carrier's tilt (SurveyRow::carrier; the receiver's mounting on
  // it: many rows determine it, so the prior is weak), fitted whatever survey_tilt_sigma.
  double carrier_tilt_sigma = 0.2;
  int tilt_passes = 8;
  void validate() const;      // throws ConfigError(file "CalibrationConfig", key)
};

struct LedFit {
  std::string id;
  bool fitted = false;
  std::string message;
  std::size_t readings = 0;  // finite, positive RSS of this LED in the survey
  std::size_t rejected = 0;  // of them, given no weight by the robust fit (blocked, reflected)
  int iterations = 0;
  double gain = 0.0, gain_se = 0.0;
  double order = 0.0, order_se = 0.0;
  Eigen::Vector2d position_xy = Eigen::Vector2d::Zero(), position_se = Eigen::Vector2d::Zero();
  Eigen::Vector2d axis_slope = Eigen::Vector2d::Zero(), axis_se = Eigen::Vector2d::Zero();  // (ax, ay): axis ~ (ax, ay, -1)
  double residual_rms = 0.0;  // in-sample RMS of the kept readings' log residuals
  // Cross-validated relative error of the LED's own (Led::model_error): its variance
  // component beside the shared ones (Calibration::model_gain_error, model_tilt_error);
  // the RMS of its held-out log residuals when those are not determined.
  double model_error = 0.0;
};

struct Calibration {
  RoomMap map;                 // the input map with the fitted constants and model errors
  std::vector<LedFit> leds;    // per map LED
  std::vector<Eigen::Vector2d> row_tilt;  // per usable survey row: the normal's slopes used
  std::map<int, Eigen::Vector2d> carrier_tilt;  // per carrier: the fitted tilt in its frame
  // fit_receiver_order: the fitted order (also in map.receiver) and its standard error,
  // from the curvature of the profile cost; NaN when not fitted or not determined by the
  // survey (the message says which; the map keeps its order).
  double receiver_order = std::numeric_limits<double>::quiet_NaN();
  double receiver_order_se = std::numeric_limits<double>::quiet_NaN();
  // The model error's shared components (noise_model.hpp), also in map.receiver: the
  // relative sigma of a gain common to the LEDs and the sigma (slope) of the receiver's
  // tilt; 0 when the survey did not determine them (model_error_message says why).
  double model_gain_error = 0.0;
  double model_tilt_error = 0.0;
  std::string model_error_message;
  bool ok = false;             // every LED seen in the survey was fitted
  std::string message;
};

Calibration calibrate(const RoomMap& map, const std::vector<SurveyRow>& survey, const CalibrationConfig& config);

}  // namespace vlp
