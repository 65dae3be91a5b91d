#pragma once
// Options that `vlp solve`, `vlp track`, `vlp calibrate` and `vlp eval field` share:
// the receiver's tilt and the noise model (R).
#include <CLI/CLI.hpp>
#include <string>

#include "vlp/calibrate.hpp"
#include "vlp/map.hpp"
#include "vlp/tracker.hpp"

namespace vlp::tool {

struct EstimatorOptions {
  std::string tilt = "map";            // map | level | estimate | ROLL,PITCH (degrees)
  double tilt_sigma = EkfConfig{}.tilt_sigma;  // --tilt estimate: the tilt's prior sigma, slope
  std::string noise_model = "model_error";
  bool online = true;                  // online model-error estimate
  double model_error = -1.0;           // < 0: the map's (or the default)

  void add_to(CLI::App& app);
  // Applies the tilt to the map (known roll/pitch, or level) and returns whether the tilt
  // is to be estimated. Throws std::runtime_error for a malformed --tilt.
  bool apply_tilt(RoomMap& map) const;
  NoiseModelConfig noise() const;
};

// --fit of `vlp calibrate` and `vlp eval field`: a comma-separated subset of gain,
// order, position, axis. Throws std::runtime_error naming an unknown part.
CalibrationConfig parse_fit(const std::string& fit);

}  // namespace vlp::tool
