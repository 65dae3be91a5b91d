#pragma once
// Evaluation on recorded field runs: RSS with ground truth (and, where the recording has
// it, the authors' own solution and blockage flags). Each run is positioned with the LED
// constants calibrated on the other runs (leave one run out), so that no run is judged
// with constants fitted to itself; the noise is measured the way vlp-allan does it, by
// the Allan deviation of the run's first static stretch. Pure: runs in, numbers out.
#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "vlp/calibrate.hpp"
#include "vlp/map.hpp"
#include "vlp/tracker.hpp"

namespace vlp {

struct FieldRun {
  std::string name;         // e.g. the VLP file's name
  std::string description;  // e.g. "receiver tilted about 10 degrees"
  std::vector<double> t_s;
  std::vector<Eigen::VectorXd> rss;          // per row, per map LED (NaN: not seen)
  // Per row; NaN where the recording has no ground truth for the row: the estimators
  // still run through it (a gap in the truth is not a gap in the data), it is not scored.
  std::vector<Eigen::Vector2d> truth_m;
  std::vector<Eigen::Vector2d> reference_m;  // per row, the recording's own solution (NaN: none)
  // Per row, per map LED: the recording's own blockage flag. Only for scoring: never
  // shown to the estimators.
  std::vector<std::vector<bool>> flagged;
  // Per row, where the recording has a gyro: the receiver's turn about the vertical since
  // the previous row (positive from the map's +x towards +y), the gyro's integral
  // before any bias is taken off (empty: no gyro).
  std::vector<double> gyro_turn_rad;
  // Per row, where the recording has an accelerometer: the carrier's tilt slopes in its
  // own frame (x forward, y to the side the heading turns towards), from the gravity
  // direction; and the carrier's heading at the first row (NaN: not known), which with
  // the gyro's turns puts that tilt into the map frame.
  std::vector<Eigen::Vector2d> accel_slopes;
  double initial_heading_rad = std::numeric_limits<double>::quiet_NaN();
};

struct FieldConfig {
  CalibrationConfig calibration;  // fit_* selects the constants fitted on the other runs
  TrackerConfig tracker;          // the EKF column; its alsq part and tilt setting also for the fix columns
  double static_tolerance_m = 0.01;  // truth moving less than this: still static
  double ok_error_m = 0.5;        // an ok output further than this from the truth is counted
  // Turn the tracker's tilt with the run's gyro (Tracker::turn), its rate bias measured
  // over the first static stretch, as the Allan sigma is.
  bool use_gyro = true;
  // With the gyro: calibrate each other run's receiver tilt as one tilt fixed to its
  // cart (SurveyRow::carrier) rather than a tilt per row.
  bool survey_carrier_tilt = false;
  // With the gyro, the accelerometer and a known initial heading: the receiver's tilt is
  // the carrier's (measured) plus its mounting on the carrier, calibrated on the other
  // runs as one carrier (the same cart); the fixes take it as known and the tracker
  // observes it every row with this sigma per slope (Tracker::observe_tilt). Off by
  // default: on the shared runs it wins on two and loses on the clean one (README).
  bool use_accel = false;
  double accel_tilt_sigma = 0.02;
  // Calibrate every run only on these runs (FieldRun::name; a run listed is calibrated
  // on the others listed, and on the nominal map when it is the only one). Empty: each
  // run on all the others.
  std::vector<std::string> calibrate_on;
};

struct FieldErrors {
  std::size_t rows = 0;
  std::size_t positioned = 0;       // rows with a position
  std::size_t outside_room = 0;     // positions outside the map's walls
  std::size_t ok = 0;               // positioned rows reported ok (a fix's ok(), a track step's ok)
  std::size_t ok_far = 0;           // reported ok but further than ok_error_m from the truth
  double mean_m = std::numeric_limits<double>::quiet_NaN();
  double rms_m = std::numeric_limits<double>::quiet_NaN();
  double p90_m = std::numeric_limits<double>::quiet_NaN();
  double max_m = std::numeric_limits<double>::quiet_NaN();
  // Of the positioned rows with a covariance: how often the truth lies inside the 95 %
  // error ellipse (chi-square, 2 dof), which an honest covariance does 95 % of the time.
  double inside_95 = std::numeric_limits<double>::quiet_NaN();
};

struct BlockageScore {
  std::size_t flagged = 0, detected = 0;      // flagged cells (seen), of them rejected
  std::size_t unflagged = 0, false_alarms = 0;  // unflagged seen cells, of them rejected
};

struct FieldRunResult {
  std::string name, description;
  std::string calibrated_on;       // the runs the constants were fitted on
  Calibration calibration;
  Eigen::VectorXd allan_sigma;     // per LED, NaN where the run gave none
  std::size_t static_rows = 0;     // of the run's first static stretch
  std::size_t rows_without_truth = 0;  // tracked, not scored (FieldErrors::rows counts the others)
  bool gyro = false;               // the tracker's tilt turned with the run's gyro
  bool accel = false;              // and observed from its accelerometer and the calibrated mounting
  FieldErrors reference;           // the recording's own solution
  FieldErrors equal;               // ALSQ, R = C_R I (Eq. 15)
  FieldErrors allan;               // ALSQ, R = diag(sigma^2_Allan) (Eq. 22)
  FieldErrors model;               // ALSQ, R = sigma^2_Allan + (e P)^2, online (noise_model.hpp)
  FieldErrors track;               // the tracker (EKF)
  BlockageScore blockage;          // of the tracker's rejections
  std::vector<TrackerOutput> outputs;  // the tracker's, per row
};

struct FieldStudy {
  std::vector<FieldRunResult> runs;
  FieldErrors reference, equal, allan, model, track;  // pooled over the runs
  BlockageScore blockage;
};

FieldStudy run_field_study(const RoomMap& nominal, const std::vector<FieldRun>& runs, const FieldConfig& config);

}  // namespace vlp
