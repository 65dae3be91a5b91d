#pragma once
// The room map: LEDs (position, modulation frequency, Lambertian order, gain) and the
// receiver's nominal height and order. Loaded from TOML and validated once.
#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "vlp/config_error.hpp"
#include "vlp/lambertian.hpp"

namespace vlp {

struct ReceiverSpec {
  double height_m = 1.25;
  double lambertian_order = 1.0;  // M
  // Known orientation: [receiver] roll_deg / pitch_deg, n = Ry(pitch) Rx(roll) e_z
  // (roll_pitch_normal); level (+z) by default.
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  // The channel model's error shared by the LEDs (noise_model.hpp), measured by a
  // calibration survey ([receiver] model_gain_error / model_tilt_error; 0: not given):
  // the standard deviation of a gain common to all LEDs (relative: the receiver's own
  // gain, the lamps' supply) and of the receiver's tilt about its normal (a slope: a cart
  // on an uneven floor). Each LED's own part is Led::model_error.
  double model_gain_error = 0.0;
  double model_tilt_error = 0.0;
};

struct RoomMap {
  std::string name;
  // Coordinate frame of the room's positions for ROS 2 consumers ([room] frame_id):
  // letters, digits, '_', '-', '.', '/', not starting with '/' (tf2 frame ids).
  std::string frame_id = "map";
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
  ReceiverSpec receiver;
  std::vector<Led> leds;

  // Index of the LED with this id, if any.
  std::optional<std::size_t> find(std::string_view id) const;
};

// An LED id: 1..kMaxLedIdLength characters of [A-Za-z0-9_.:-] (the topics' LedId), and
// none of the RSS CSV's own column names (t, heading_deg, true_*, sigma_*).
constexpr std::size_t kMaxLedIdLength = 32;

// What the demodulator can separate, used to reject maps whose LEDs it cannot tell
// apart: two fundamentals, or a fundamental and another LED's PWM harmonic (folded
// about the sample rate), closer than min_separation_hz.
struct MapRules {
  double sample_rate_hz = 33000.0;
  double min_separation_hz = 40.0;
  int harmonics = 15;
  // Set by the processes that demodulate (vlp-demod, vlp-mcu-sim): every LED must then
  // give its frequency_hz. Otherwise it is optional (Led::frequency_hz 0: not given) and
  // the rules above apply among the LEDs that give one.
  bool require_frequency = false;
};

// Parses and validates a map. source_name is used in error messages (a file path).
// Throws ConfigError naming source, line and key.
RoomMap parse_map(std::string_view toml_text, std::string_view source_name,
                  const MapRules& rules = {});

// The map as TOML that parse_map reads back to the same map (numbers to 17 significant
// digits; a default axis, model error or frequency is left out). header: comment lines
// for the top; led_notes: one comment per LED (empty: none), written above its table.
std::string format_map(const RoomMap& map, const std::string& header = "",
                       const std::vector<std::string>& led_notes = {});

// The paper's darkroom (Table III): 5 x 5 x 2.843 m, five LEDs at 2.828 m, receiver at
// 1.25 m, all Lambertian orders 1 and gains 1. Same content as deploy/maps/paper-darkroom.toml.
RoomMap paper_darkroom();

}  // namespace vlp
