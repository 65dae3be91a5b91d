#include "estimator_options.hpp"

#include <cmath>
#include <cstdlib>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace vlp::tool {

void EstimatorOptions::add_to(CLI::App& app) {
  app.add_option("--tilt", tilt,
                 "Receiver orientation: map (the map's [receiver] roll_deg/pitch_deg), level, "
                 "estimate (with the position), or ROLL,PITCH in degrees; a map that gives model_tilt_error "
                 "has the tilt estimated about that orientation under it");
  app.add_option("--tilt-sigma", tilt_sigma,
                 "With --tilt estimate: sigma of the receiver's tilt (slope of its normal, the fix's prior and "
                 "the track's stationary sigma; default 0.1, about 6 degrees)")
      ->check(CLI::Validator(
          [](std::string& v) {
            const double x = std::strtod(v.c_str(), nullptr);
            return x >= 1e-6 && x <= 1.0 ? std::string() : "must be a slope in [1e-6, 1], got " + v;
          },
          "SLOPE"));
  app.add_option("--noise-model", noise_model,
                 "R: model_error (sigma_Allan^2 + (e P)^2, default) or paper (diag(sigma^2), Eq. 22)")
      ->check(CLI::IsMember({"model_error", "paper"}));
  app.add_flag("!--no-online", online, "Do not re-estimate the model error from the fix residuals");
  app.add_option("--model-error", model_error,
                 "Relative model error e of every LED without one in the map (default: unknown, estimated online)")
      ->check(CLI::Range(0.0, 0.5));
}

bool EstimatorOptions::apply_tilt(RoomMap& map) const {
  if (tilt == "map") return false;
  if (tilt == "estimate") return true;
  if (tilt == "level") {
    map.receiver.normal = Eigen::Vector3d::UnitZ();
    return false;
  }
  const auto comma = tilt.find(',');
  std::size_t a = 0, b = 0;
  double roll = NAN, pitch = NAN;
  try {
    if (comma != std::string::npos) {
      roll = std::stod(tilt.substr(0, comma), &a);
      pitch = std::stod(tilt.substr(comma + 1), &b);
    }
  } catch (const std::exception&) {
    a = 0;
  }
  if (comma == std::string::npos || a != comma || b != tilt.size() - comma - 1 || !std::isfinite(roll) ||
      !std::isfinite(pitch) || std::abs(roll) > 60.0 || std::abs(pitch) > 60.0)
    throw std::runtime_error("--tilt: expected map, level, estimate or ROLL,PITCH in degrees (within +-60), got '" +
                             tilt + "'");
  map.receiver.normal = roll_pitch_normal(roll * std::numbers::pi / 180.0, pitch * std::numbers::pi / 180.0);
  return false;
}

NoiseModelConfig EstimatorOptions::noise() const {
  NoiseModelConfig c;
  c.kind = noise_model == "paper" ? NoiseModelKind::paper : NoiseModelKind::model_error;
  c.online = online;
  if (model_error >= 0.0) c.default_model_error = model_error;
  c.validate();
  return c;
}

CalibrationConfig parse_fit(const std::string& fit) {
  CalibrationConfig c;
  c.fit_gain = false;
  std::stringstream ss(fit);
  for (std::string part; std::getline(ss, part, ',');) {
    if (part == "gain") c.fit_gain = true;
    else if (part == "order") c.fit_order = true;
    else if (part == "position") c.fit_position = true;
    else if (part == "axis") c.fit_axis = true;
    else if (part == "receiver") c.fit_receiver_order = true;
    else throw std::runtime_error("--fit: '" + part + "' is not one of gain, order, position, axis, receiver");
  }
  return c;
}

}  // namespace vlp::tool
