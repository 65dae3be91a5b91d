#include "vlp/map.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>
#include <string>
#include <utility>
#include <toml++/toml.h>

namespace vlp {

namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

const char* type_name(toml::node_type t) {
  switch (t) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    default: return "nothing";
  }
}

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Reads typed values out of the document; every failure names source, line and key.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(int line, const std::string& key, const std::string& message) const {
    throw ConfigError(source_, line, key, message);
  }
  [[noreturn]] void fail(const toml::node& n, const std::string& key,
                         const std::string& message) const {
    fail(line_of(n), key, message);
  }

  const toml::node& require(const toml::table& t, std::string_view name,
                            const std::string& key) const {
    const toml::node* n = t.get(name);
    if (!n) fail(t, key, "missing required key");
    return *n;
  }

  const toml::table& table(const toml::table& t, std::string_view name,
                           const std::string& key) const {
    const toml::node& n = require(t, name, key);
    if (!n.is_table()) fail(n, key, std::string("must be a table, got ") + type_name(n.type()));
    return *n.as_table();
  }

  std::string string(const toml::table& t, std::string_view name, const std::string& key) const {
    const toml::node& n = require(t, name, key);
    if (!n.is_string()) fail(n, key, std::string("must be a string, got ") + type_name(n.type()));
    std::string s = n.as_string()->get();
    if (s.empty()) fail(n, key, "must not be empty");
    return s;
  }

  // A float; integers are accepted. Rejects inf and nan.
  double number(const toml::node& n, const std::string& key) const {
    double v = 0.0;
    if (n.is_integer()) {
      v = static_cast<double>(n.as_integer()->get());
    } else if (n.is_floating_point()) {
      v = n.as_floating_point()->get();
    } else {
      fail(n, key, std::string("must be a number, got ") + type_name(n.type()));
    }
    if (!std::isfinite(v)) fail(n, key, "must be finite, got " + fmt(v));
    return v;
  }

  double positive(const toml::node& n, const std::string& key) const {
    const double v = number(n, key);
    if (!(v > 0.0)) fail(n, key, "must be > 0, got " + fmt(v));
    return v;
  }

  double positive(const toml::table& t, std::string_view name, const std::string& key) const {
    return positive(require(t, name, key), key);
  }

  const toml::array& array(const toml::node& n, std::size_t length, const std::string& key) const {
    if (!n.is_array()) fail(n, key, std::string("must be an array, got ") + type_name(n.type()));
    const toml::array& a = *n.as_array();
    if (a.size() != length)
      fail(n, key, "must have " + std::to_string(length) + " elements, got " +
                       std::to_string(a.size()));
    return a;
  }

  // An optional angle in degrees, 0 when absent; at most 60 degrees from level.
  double optional_angle(const toml::table& t, std::string_view name, const std::string& key) const {
    const toml::node* n = t.get(name);
    if (!n) return 0.0;
    const double v = number(*n, key);
    if (!(std::abs(v) <= 60.0)) fail(*n, key, "must be within +-60 degrees, got " + fmt(v));
    return v;
  }

  Eigen::Vector3d vector3(const toml::table& t, std::string_view name, const std::string& key,
                          bool positive_elements) const {
    const toml::array& a = array(require(t, name, key), 3, key);
    Eigen::Vector3d v;
    for (std::size_t k = 0; k < 3; ++k) {
      const std::string ek = key + "[" + std::to_string(k) + "]";
      v[static_cast<Eigen::Index>(k)] = positive_elements ? positive(a[k], ek) : number(a[k], ek);
    }
    return v;
  }

 private:
  std::string source_;
};

// Where a frequency lands after sampling at fs: folded into [0, fs/2].
double alias(double f, double fs) {
  const double r = std::fmod(f + fs / 2.0, fs);
  return std::abs((r < 0.0 ? r + fs : r) - fs / 2.0);
}

const char* ordinal_suffix(int n) {
  if (n % 100 >= 11 && n % 100 <= 13) return "th";
  switch (n % 10) {
    case 1: return "st";
    case 2: return "nd";
    case 3: return "rd";
    default: return "th";
  }
}

void check_rules(const MapRules& rules) {
  if (!std::isfinite(rules.sample_rate_hz) || !(rules.sample_rate_hz > 0.0))
    throw ConfigError("MapRules", 0, "sample_rate_hz", "must be finite and > 0");
  if (!std::isfinite(rules.min_separation_hz) || rules.min_separation_hz < 0.0)
    throw ConfigError("MapRules", 0, "min_separation_hz", "must be finite and >= 0");
  if (rules.harmonics < 1) throw ConfigError("MapRules", 0, "harmonics", "must be >= 1");
}

}  // namespace

RoomMap parse_map(std::string_view toml_text, std::string_view source_name,
                  const MapRules& rules) {
  check_rules(rules);
  const std::string source(source_name);
  const Reader rd(source);

  toml::table doc;
  try {
    doc = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    throw ConfigError(source, static_cast<int>(e.source().begin.line), "",
                      "TOML syntax error: " + std::string(e.description()));
  }

  RoomMap map;
  const toml::table& room = rd.table(doc, "room", "room");
  map.name = rd.string(room, "name", "room.name");
  if (room.contains("frame_id")) {
    map.frame_id = rd.string(room, "frame_id", "room.frame_id");
    const bool ok = map.frame_id.front() != '/' &&
                    map.frame_id.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                                   "0123456789_-./") == std::string::npos;
    if (!ok)
      rd.fail(*room.get("frame_id"), "room.frame_id",
              "must be letters, digits, '_', '-', '.' and '/', not starting with '/', got '" +
                  map.frame_id + "'");
  }
  map.size_m = rd.vector3(room, "size_m", "room.size_m", true);
  // Bounds the positioning grids and keeps the geometry in a sane range of doubles.
  constexpr double kMaxSide_m = 1000.0;
  if (!(map.size_m.maxCoeff() <= kMaxSide_m))
    rd.fail(*room.get("size_m"), "room.size_m",
            "a side longer than " + fmt(kMaxSide_m) + " m is not a room, got " + fmt(map.size_m.maxCoeff()));

  const toml::table& receiver = rd.table(doc, "receiver", "receiver");
  const toml::node& height = rd.require(receiver, "height_m", "receiver.height_m");
  map.receiver.height_m = rd.positive(height, "receiver.height_m");
  if (!(map.receiver.height_m < map.size_m.z()))
    rd.fail(height, "receiver.height_m",
            "must be below the room height " + fmt(map.size_m.z()) + " m, got " +
                fmt(map.receiver.height_m));
  map.receiver.lambertian_order =
      rd.positive(receiver, "lambertian_order", "receiver.lambertian_order");
  // A known tilt of the receiver (e.g. a mount); a tilt that varies is estimated instead.
  const double roll_deg = rd.optional_angle(receiver, "roll_deg", "receiver.roll_deg");
  const double pitch_deg = rd.optional_angle(receiver, "pitch_deg", "receiver.pitch_deg");
  map.receiver.normal = roll_pitch_normal(roll_deg * kDegree, pitch_deg * kDegree);
  for (const auto& [name, value] : {std::pair{"model_gain_error", &map.receiver.model_gain_error},
                                    std::pair{"model_tilt_error", &map.receiver.model_tilt_error}}) {
    const toml::node* e = receiver.get(name);
    if (!e) continue;
    const std::string key = std::string("receiver.") + name;
    *value = rd.number(*e, key);
    if (!(*value >= 0.0 && *value < 1.0))
      rd.fail(*e, key, "must be in [0, 1) (a standard deviation), got " + fmt(*value));
  }

  const toml::node& led_node = rd.require(doc, "led", "led");
  if (!led_node.is_array_of_tables() || led_node.as_array()->empty())
    rd.fail(led_node, "led",
            led_node.is_array() && led_node.as_array()->empty()
                ? std::string("needs at least one [[led]]")
                : std::string("must be an array of [[led]] tables, got ") +
                      type_name(led_node.type()));
  const toml::array& led_array = *led_node.as_array();

  // Line of each LED's frequency and of its id, to point at both ends of a conflict.
  std::vector<int> id_line, freq_line;
  for (std::size_t i = 0; i < led_array.size(); ++i) {
    const toml::table& t = *led_array[i].as_table();
    const std::string k = "led[" + std::to_string(i) + "].";
    Led led;
    led.id = rd.string(t, "id", k + "id");
    const int this_id_line = line_of(*t.get("id"));
    // As the topics carry it (docs/topics.md) and as an RSS CSV column names it: an id
    // such as "t", "true_x_m" or "a,b" took another column's cells.
    if (led.id.size() > kMaxLedIdLength ||
        led.id.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.:-") !=
            std::string::npos)
      rd.fail(this_id_line, k + "id",
              "LED id must be 1.." + std::to_string(kMaxLedIdLength) + " characters of [A-Za-z0-9_.:-], got " +
                  vlp::quoted(led.id));  // qualified: std::quoted would win by ADL
    if (led.id == "t" || led.id == "heading_deg" || led.id.rfind("true_", 0) == 0 || led.id.rfind("sigma_", 0) == 0)
      rd.fail(this_id_line, k + "id",
              "LED id '" + led.id + "' is an RSS CSV column's name (t, heading_deg, true_*, sigma_*)");
    if (const auto dup = map.find(led.id))
      rd.fail(this_id_line, k + "id",
              "duplicate LED id '" + led.id + "' (first defined at line " +
                  std::to_string(id_line[*dup]) + ")");

    const toml::node& pos = rd.require(t, "position_m", k + "position_m");
    led.position_m = rd.vector3(t, "position_m", k + "position_m", false);
    const Eigen::Vector3d& s = led.position_m;
    if (!(s.x() >= 0.0 && s.x() <= map.size_m.x() && s.y() >= 0.0 && s.y() <= map.size_m.y() &&
          s.z() <= map.size_m.z()))
      rd.fail(pos, k + "position_m",
              "LED '" + led.id + "' at (" + fmt(s.x()) + ", " + fmt(s.y()) + ", " + fmt(s.z()) +
                  ") m is outside the room: x in [0, " + fmt(map.size_m.x()) + "], y in [0, " +
                  fmt(map.size_m.y()) + "], z up to the ceiling at " + fmt(map.size_m.z()));
    if (!(s.z() > map.receiver.height_m))
      rd.fail(pos, k + "position_m",
              "LED '" + led.id + "' at height " + fmt(s.z()) +
                  " m is not above the receiver height " + fmt(map.receiver.height_m) + " m");

    // Optional (0 = not given): only demodulation needs it, and the separation rules
    // below apply among the LEDs that give one.
    const toml::node* freq_node = t.get("frequency_hz");
    if (!freq_node && rules.require_frequency)
      rd.fail(t, k + "frequency_hz", "LED '" + led.id + "': frequency_hz is required to demodulate");
    const toml::node& freq = freq_node ? *freq_node : t;
    if (freq_node) led.frequency_hz = rd.positive(freq, k + "frequency_hz");
    const bool has_freq = freq_node != nullptr;
    const double nyquist = rules.sample_rate_hz / 2.0;
    if (has_freq && !(led.frequency_hz < nyquist))
      rd.fail(freq, k + "frequency_hz",
              "LED '" + led.id + "' at " + fmt(led.frequency_hz) +
                  " Hz is at or above the Nyquist frequency " + fmt(nyquist) + " Hz");
    if (has_freq && led.frequency_hz < rules.min_separation_hz)
      rd.fail(freq, k + "frequency_hz",
              "LED '" + led.id + "' at " + fmt(led.frequency_hz) + " Hz is within " +
                  fmt(rules.min_separation_hz) + " Hz of DC (ambient light)");

    led.lambertian_order = rd.positive(t, "lambertian_order", k + "lambertian_order");
    led.gain = rd.positive(t, "gain", k + "gain");
    // Written by `vlp calibrate`: a tilted optical axis and the channel model's relative error.
    if (const toml::node* axis = t.get("axis")) {
      const Eigen::Vector3d a = rd.vector3(t, "axis", k + "axis", false);
      if (!(a.norm() > 0.0) || !(a.z() < -0.5 * a.norm()))
        rd.fail(*axis, k + "axis", "must point down into the room, within 60 degrees of -z");
      led.axis = a.normalized();
    }
    if (const toml::node* e = t.get("model_error")) {
      led.model_error = rd.number(*e, k + "model_error");
      if (!(led.model_error >= 0.0 && led.model_error < 1.0))
        rd.fail(*e, k + "model_error", "must be in [0, 1) (a relative standard deviation), got " +
                                         fmt(led.model_error));
    }

    // The LED's own harmonics folded back onto its fundamental (e.g. the 5th of 5 kHz
    // at 30 kHz sampling) bias its amplitude just as another LED's would.
    for (int n = 2; has_freq && n <= rules.harmonics; ++n) {
      const double a_self = alias(n * led.frequency_hz, rules.sample_rate_hz);
      if (std::abs(led.frequency_hz - a_self) < rules.min_separation_hz)
        rd.fail(freq, k + "frequency_hz",
                "the " + std::to_string(n) + ordinal_suffix(n) + " harmonic of LED '" + led.id +
                    "' folds to " + fmt(a_self) + " Hz, within " + fmt(rules.min_separation_hz) +
                    " Hz of its own fundamental " + fmt(led.frequency_hz) + " Hz at " +
                    fmt(rules.sample_rate_hz) + " Hz sampling");
    }

    // Each earlier LED against this one: fundamentals, and either one's PWM harmonics
    // folded about the sample rate onto the other's fundamental.
    for (std::size_t j = 0; has_freq && j < map.leds.size(); ++j) {
      const Led& other = map.leds[j];
      if (other.frequency_hz == 0.0) continue;  // not given
      const auto conflict = [&](const std::string& what, double distance) {
        rd.fail(freq, k + "frequency_hz",
                what + " are " + fmt(distance) + " Hz apart, closer than the " +
                    fmt(rules.min_separation_hz) + " Hz the demodulator can separate (LED '" +
                    other.id + "' at line " + std::to_string(freq_line[j]) + ")");
      };
      const double d = std::abs(led.frequency_hz - other.frequency_hz);
      if (d < rules.min_separation_hz)
        conflict("LED '" + led.id + "' (" + fmt(led.frequency_hz) + " Hz) and LED '" + other.id +
                     "' (" + fmt(other.frequency_hz) + " Hz)",
                 d);
      for (int n = 2; n <= rules.harmonics; ++n) {
        const std::string nth = std::to_string(n) + ordinal_suffix(n);
        const double a_other = alias(n * other.frequency_hz, rules.sample_rate_hz);
        if (std::abs(led.frequency_hz - a_other) < rules.min_separation_hz)
          conflict("LED '" + led.id + "' (" + fmt(led.frequency_hz) + " Hz) and the " + nth +
                       " harmonic of LED '" + other.id + "' (aliased to " + fmt(a_other) + " Hz)",
                   std::abs(led.frequency_hz - a_other));
        const double a_this = alias(n * led.frequency_hz, rules.sample_rate_hz);
        if (std::abs(other.frequency_hz - a_this) < rules.min_separation_hz)
          conflict("the " + nth + " harmonic of LED '" + led.id + "' (aliased to " +
                       fmt(a_this) + " Hz) and LED '" + other.id + "' (" +
                       fmt(other.frequency_hz) + " Hz)",
                   std::abs(other.frequency_hz - a_this));
      }
    }
    id_line.push_back(this_id_line);
    freq_line.push_back(line_of(freq));
    map.leds.push_back(std::move(led));
  }
  return map;
}

namespace {

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s = buf;
  // TOML floats need a decimal point or an exponent.
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string vector3(const Eigen::Vector3d& v) {
  return "[" + number(v.x()) + ", " + number(v.y()) + ", " + number(v.z()) + "]";
}

void comment_lines(std::ostringstream& out, const std::string& text) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out << (line.empty() ? "#" : "# " + line) << "\n";
}

}  // namespace

std::string format_map(const RoomMap& map, const std::string& header, const std::vector<std::string>& led_notes) {
  std::ostringstream out;
  if (!header.empty()) {
    comment_lines(out, header);
    out << "\n";
  }
  out << "[room]\nname = " << toml::value<std::string>(map.name) << "\nsize_m = " << vector3(map.size_m) << "\n";
  if (map.frame_id != "map") out << "frame_id = " << toml::value<std::string>(map.frame_id) << "\n";
  out << "\n[receiver]\nheight_m = " << number(map.receiver.height_m)
      << "\nlambertian_order = " << number(map.receiver.lambertian_order) << "\n";
  const Eigen::Vector3d& n = map.receiver.normal;
  if (!n.isApprox(Eigen::Vector3d::UnitZ(), 1e-15)) {
    // n = Ry(pitch) Rx(roll) e_z = (sin p cos r, -sin r, cos p cos r)
    const double roll = -std::asin(std::clamp(n.y(), -1.0, 1.0)), pitch = std::atan2(n.x(), n.z());
    out << "roll_deg = " << number(roll / kDegree) << "\npitch_deg = " << number(pitch / kDegree) << "\n";
  }
  if (map.receiver.model_gain_error > 0.0) out << "model_gain_error = " << number(map.receiver.model_gain_error) << "\n";
  if (map.receiver.model_tilt_error > 0.0) out << "model_tilt_error = " << number(map.receiver.model_tilt_error) << "\n";
  for (std::size_t i = 0; i < map.leds.size(); ++i) {
    const Led& led = map.leds[i];
    out << "\n";
    if (i < led_notes.size() && !led_notes[i].empty()) comment_lines(out, led_notes[i]);
    out << "[[led]]\nid = " << toml::value<std::string>(led.id) << "\nposition_m = " << vector3(led.position_m) << "\n";
    if (led.frequency_hz > 0.0) out << "frequency_hz = " << number(led.frequency_hz) << "\n";
    out << "lambertian_order = " << number(led.lambertian_order) << "\ngain = " << number(led.gain) << "\n";
    if (!led.axis.isApprox(-Eigen::Vector3d::UnitZ(), 1e-15)) out << "axis = " << vector3(led.axis) << "\n";
    if (led.model_error > 0.0) out << "model_error = " << number(led.model_error) << "\n";
  }
  return out.str();
}

}  // namespace vlp
