#pragma once
// `vlp eval field DIR`: the field runs of an OB_GINS_VLP-style folder (README.md beside
// its files gives the layout), each positioned with constants calibrated on the others.
#include <string>

#include "vlp/ekf.hpp"

namespace vlp::tool {

struct FieldOptions {
  // gain,receiver and level calibration rows: measured best on the shared runs (README).
  // gain estimate: a common gain as a tracker state (EkfConfig::estimate_gain), measured best too.
  std::string dir, map_path, fit = "gain,receiver", tilt = "estimate", gain = "estimate";
  double survey_tilt_sigma = 0.0;  // per-row tilt of the calibration runs (0: level)
  std::string calibrate_on;  // comma-separated run names (empty: each run on all others)
  double tilt_sigma = 0.1, tilt_tau_s = 5.0, accel_noise_mps2 = 2.0;
  double gain_sigma = EkfConfig{}.gain_sigma, gain_tau_s = EkfConfig{}.gain_tau_s;
  bool gyro = true;  // turn the tracker's tilt with the runs' gyro (*_imu.txt) where they have one
  bool accel = false;  // the tilt from the runs' accelerometer, gyro and start heading where they have them
  double accel_tilt_sigma = 0.02;  // of each row's tilt from the accelerometer, slope
  bool survey_carrier = false;  // calibrate one tilt per run, turning with its gyro
  bool json = false;
  std::string rows_path;  // per-row CSV of the tracker and its fixes (empty: none)
};

int run_field(const FieldOptions& o);

}  // namespace vlp::tool
