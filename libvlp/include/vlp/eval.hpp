#pragma once
// The simulation studies of the paper's Section V.A (Tables IV-VII, Fig. 7) and the
// dynamic test of Section V.B.b, run on the simulator with noise measured by Allan
// variance exactly as the live system does it. Pure: seeds in, numbers out.
#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "vlp/alsq.hpp"
#include "vlp/ekf.hpp"
#include "vlp/map.hpp"
#include "vlp/sim.hpp"
#include "vlp/tracker.hpp"

namespace vlp {

struct ErrorStats {
  std::size_t count = 0;     // fixes that produced a position
  std::size_t failures = 0;  // fixes that did not (status not ok)
  double mean_m = std::numeric_limits<double>::quiet_NaN();
  double rms_m = std::numeric_limits<double>::quiet_NaN();
  double p50_m = std::numeric_limits<double>::quiet_NaN();  // 50% CDF
  double p90_m = std::numeric_limits<double>::quiet_NaN();  // 90% CDF
};
ErrorStats error_stats(std::vector<double> errors_m, std::size_t failures = 0);

// Noise measurement (Table I): a static recording of `samples` RSS vectors at rate_hz,
// the overlapping Allan deviation of each LED's sequence and its white-noise fit.
struct NoiseMeasurementConfig {
  std::size_t samples = 600;
  double rate_hz = 10.0;
};
// Per map LED white sigma (sigma_tau0), NaN where the fit failed.
Eigen::VectorXd measure_noise_allan(RssSimulator& sim, const Placement& placement,
                                    const NoiseMeasurementConfig& config);

struct StaticStudyConfig {
  RssNoiseConfig noise;
  int trials = 60;  // fixes per location (Fig. 7 uses 60)
  double rate_hz = 10.0;
  NoiseMeasurementConfig calibration;
  AlsqConfig solver;
  bool baselines = false;            // also run Table VII's moving average and wavelet
  std::size_t moving_average_window = 5;
};

struct LocationStats {
  Eigen::Vector2d truth_m = Eigen::Vector2d::Zero();
  ErrorStats before, after;             // R = C_R I (Eq. 15) and R from Allan (Eq. 22)
  double hdop_before = 0.0, hdop_after = 0.0;  // medians over the trials
  double crlb_rmse_m = 0.0;             // sqrt(tr J^-1) at the truth
};

struct StaticStudy {
  ErrorStats before, after;
  ErrorStats moving_average, wavelet;   // only with baselines
  double crlb_rmse_m = 0.0;             // sqrt(mean over locations of tr J^-1)
  // Efficiency against the bound, location by location: the quadratic mean and the
  // largest of after.rms / crlb_rmse. Directly below an LED the estimator is biased
  // towards the RSS peak and can beat the bound, which holds for unbiased estimators.
  double crlb_ratio_rms = 0.0;
  double crlb_ratio_max = 0.0;
  std::vector<LocationStats> locations;
};

StaticStudy run_static_study(const RoomMap& map, const std::vector<Eigen::Vector2d>& locations,
                             const StaticStudyConfig& config, std::uint64_t seed);

struct DynamicStudyConfig {
  RssNoiseConfig noise;
  double receiver_height_m = 1.593;  // Section V.B.b
  double rate_hz = 10.0;             // RSS frames per second into the EKF
  int runs = 10;                     // laps of the trajectory, each with its own noise
  EkfConfig ekf = walking_ekf();
  NoiseMeasurementConfig calibration;  // static Allan recording before the run
};

struct DynamicStudy {
  ErrorStats r_identity;  // EKF with R = I, the paper's "without de-noising"
  ErrorStats r_equal;     // EKF with R = mean(sigma^2) I: equal weights at the right scale
  ErrorStats r_allan;     // EKF with R from Allan variance
};

DynamicStudy run_dynamic_study(const RoomMap& map, const Trajectory& path,
                               const DynamicStudyConfig& config, std::uint64_t seed);

// The per-LED noise of the paper's dynamic test scenario, and its published mean
// errors (EKF without and with de-noising, Section V.B.b).
RssNoiseConfig paper_dynamic_noise();
constexpr double kPaperDynamicMeanIdentity_m = 0.386;
constexpr double kPaperDynamicMeanAllan_m = 0.153;
// The tracker with the paper's R (Eqs. 15, 22): the setting of the dynamic test and of
// run_track_study.
TrackerConfig paper_tracker_config();

// The track against the per-frame fixes it is made from, on paths walked in the paper's
// darkroom (issue 6's targets: the tracker's mean error at most the fixes' at every rate
// and after gaps, and at most 0.8 of it at 10 Hz and above). RSS with the paper's
// per-LED noise (paper_dynamic_noise), the tracker vlp-track runs with the paper's R.
enum class TrackPath {
  triangle,     // the dynamic test (Trajectory::paper_triangle): 90-135 degree corners at 1 m/s
  smooth_walk,  // a Lissajous figure about the room's middle, up to 1.1 m/s and 0.6 m/s^2, 20 s a lap
  stop_and_go,  // a 3 m square at 1 m/s, 2 s still at each corner and a turn from rest, 20 s a lap
};
std::string_view to_string(TrackPath p);
// Where the receiver is at t_s on a paper-darkroom-sized room (laps repeat), and a lap's length.
Eigen::Vector2d track_path_position(TrackPath p, double t_s);
double track_path_lap_s(TrackPath p);

struct TrackStudyConfig {
  TrackPath path = TrackPath::triangle;
  double rate_hz = 10.0;
  int laps = 1;
  int seeds = 20;        // runs, each with its own noise
  // R from Allan variance of a static recording at the room's centre before each run
  // (Eq. 22); false: C_R I scaled by the fixes' variance factor (tracker.hpp).
  bool allan_r = true;
  double gap_from_s = 2.0;  // frames in [gap_from_s, gap_from_s + gap_s) are lost
  double gap_s = 0.0;
  RssNoiseConfig noise = paper_dynamic_noise();
  NoiseMeasurementConfig calibration;
  TrackerConfig tracker = paper_tracker_config();
  void validate() const;  // throws ConfigError("TrackStudyConfig", 0, key)
};

struct TrackStudy {
  std::size_t frames = 0;    // frames delivered, over all runs
  std::size_t tracked = 0;   // of them with a track
  std::size_t fixes_ok = 0;  // of them with an ok fix
  double track_mean_m = std::numeric_limits<double>::quiet_NaN();  // over the tracked frames
  double fix_mean_m = std::numeric_limits<double>::quiet_NaN();    // over the ok fixes
  // Paired: the track's mean error over the frames with an ok fix and a track, over the
  // fixes' there (a mean over all frames would charge the track with the frames whose
  // fix failed).
  double ratio = std::numeric_limits<double>::quiet_NaN();
  double worst_ok_m = 0.0;   // largest error of an ok track output
  std::size_t ok_far = 0;    // ok track outputs more than 0.5 m from the truth
  std::size_t outside = 0;   // track outputs outside the walls
  std::size_t resets = 0;
  double inside_95 = std::numeric_limits<double>::quiet_NaN();      // truth inside the track's 95 % ellipse
  // Inside the ok fixes' 95 % ellipse (NaN with C_R I: that covariance has no scale).
  double fix_inside_95 = std::numeric_limits<double>::quiet_NaN();
};

TrackStudy run_track_study(const RoomMap& map, const TrackStudyConfig& config, std::uint64_t seed);

// The noise settings of the paper's simulation scenarios, for its room.
struct PaperScenario {
  std::string name;     // normal, height, tilt, colored
  std::string table;    // "IV", "V", "VI", "VII"
  RssNoiseConfig noise;
  ErrorStats paper_before, paper_after;  // the paper's published figures
  ErrorStats paper_moving_average, paper_wavelet;  // Table VII only
};
std::vector<PaperScenario> paper_scenarios();

// A room that is not the paper's: n_leds LEDs on a jittered grid over a w x l room, with
// unequal gains, Lambertian orders and per-LED noise, for checking the CRLB claim.
struct RandomRoom {
  RoomMap map;
  RssNoiseConfig noise;
};
RandomRoom random_room(int n_leds, std::uint64_t seed);

// Evaluation points over a room, including points 5 cm from the walls.
std::vector<Eigen::Vector2d> evaluation_points(const RoomMap& map, int per_side);

}  // namespace vlp
