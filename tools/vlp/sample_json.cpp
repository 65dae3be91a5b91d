#include "sample_json.hpp"

#include <cmath>

#include "vlp/svc/topics.hpp"

namespace vlp::tool {

namespace {

using nlohmann::json;
using vlp::svc::get_string;

// JSON has no NaN: non-finite numbers become null.
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

template <class Seq, class F>
json array(const Seq& s, F f) {
  json a = json::array();
  for (std::uint32_t i = 0; i < s._length; ++i) a.push_back(f(s._buffer[i]));
  return a;
}

template <std::size_t N>
json matrix(const double (&m)[N]) {
  json a = json::array();
  for (double v : m) a.push_back(num(v));
  return a;
}

}  // namespace

json to_json(const vlp_SampleBlock& s, bool full) {
  json j = {{"receiver_id", get_string(s.receiver_id)}, {"seq", s.seq},
            {"sample_rate_hz", num(s.sample_rate_hz)}, {"mcu_time_us", s.mcu_time_us},
            {"host_time_ns", s.host_time_ns}, {"rss_units_per_count", num(s.rss_units_per_count)},
            {"sample_count", s.samples._length}};
  json v = json::array();
  const std::uint32_t n = full ? s.samples._length : std::min<std::uint32_t>(8, s.samples._length);
  for (std::uint32_t i = 0; i < n; ++i) v.push_back(s.samples._buffer[i]);
  j[full ? "samples" : "samples_head"] = std::move(v);
  return j;
}

json to_json(const vlp_AcquireStatus& s, bool) {
  return {{"receiver_id", get_string(s.receiver_id)}, {"hardware_id", get_string(s.hardware_id)},
          {"firmware", get_string(s.firmware)},       {"connected", s.connected},
          {"frames_ok", s.frames_ok},                 {"crc_errors", s.crc_errors},
          {"cobs_errors", s.cobs_errors},             {"resyncs", s.resyncs},
          {"lost_frames", s.lost_frames},             {"bytes_discarded", s.bytes_discarded},
          {"reopen_count", s.reopen_count},           {"oversize", s.oversize},
          {"bad_version", s.bad_version},             {"unknown_type", s.unknown_type},
          {"malformed", s.malformed},                 {"out_of_order", s.out_of_order},
          {"reboots", s.reboots},                     {"bytes_received", s.bytes_received},
          {"samples_before_hello", s.samples_before_hello}, {"time_gaps", s.time_gaps},
          {"mcu_adc_overruns", s.mcu_adc_overruns},   {"mcu_dropped_samples", s.mcu_dropped_samples},
          {"host_time_ns", s.host_time_ns}};
}

json to_json(const vlp_RssFrame& s, bool) {
  return {{"receiver_id", get_string(s.receiver_id)},
          {"window_end_time_ns", s.window_end_time_ns},
          {"source_seq", s.source_seq},
          {"sample_rate_hz", num(s.sample_rate_hz)},
          {"window_samples", s.window_samples},
          {"leds", array(s.leds, [](const vlp_LedRss& l) {
             return json{{"led_id", get_string(l.led_id)}, {"rss", num(l.rss)}, {"valid", l.valid}};
           })}};
}

json to_json(const vlp_NoiseEstimate& s, bool full) {
  json j = {{"receiver_id", get_string(s.receiver_id)}, {"led_id", get_string(s.led_id)},
            {"sigma", num(s.sigma)}, {"N", num(s.N)}, {"rate_hz", num(s.rate_hz)},
            {"sample_count", s.sample_count}, {"fit_tau_lo_s", num(s.fit_tau_lo_s)},
            {"fit_tau_hi_s", num(s.fit_tau_hi_s)}, {"ok", s.ok},
            {"message", get_string(s.message)}, {"curve_points", s.curve._length}};
  if (full)
    j["curve"] = array(s.curve, [](const vlp_AllanPointT& p) {
      return json{{"tau_s", num(p.tau_s)}, {"oadev", num(p.oadev)}, {"clusters", p.clusters}};
    });
  return j;
}

namespace {
json ids(const dds_sequence_vlp_LedId& s) {
  return array(s, [](const vlp_LedId& id) { return json(get_string(id)); });
}
}  // namespace

json to_json(const vlp_Fix& s, bool) {
  return {{"receiver_id", get_string(s.receiver_id)}, {"time_ns", s.time_ns},
          {"source_time_ns", s.source_time_ns}, {"x_m", num(s.x_m)}, {"y_m", num(s.y_m)},
          {"z_m", num(s.z_m)}, {"covariance", matrix(s.covariance)}, {"hdop", num(s.hdop)},
          {"iterations", s.iterations}, {"chi2", num(s.chi2)},
          {"status", get_string(s.status)}, {"message", get_string(s.message)},
          {"leds_used", ids(s.leds_used)}, {"leds_dropped", ids(s.leds_dropped)}};
}

json to_json(const vlp_TrackState& s, bool) {
  return {{"receiver_id", get_string(s.receiver_id)}, {"time_ns", s.time_ns},
          {"source_time_ns", s.source_time_ns}, {"x_m", num(s.x_m)}, {"y_m", num(s.y_m)},
          {"vx_mps", num(s.vx_mps)}, {"vy_mps", num(s.vy_mps)},
          {"covariance", matrix(s.covariance)}, {"leds_used", s.leds_used},
          {"leds_gated", s.leds_gated}, {"status", get_string(s.status)},
          {"message", get_string(s.message)}};
}

json to_json(const vlp_Truth& s, bool) {
  return {{"receiver_id", get_string(s.receiver_id)}, {"time_ns", s.time_ns},
          {"x_m", num(s.x_m)}, {"y_m", num(s.y_m)}, {"z_m", num(s.z_m)}};
}

json to_json(const vlp_Heading& s, bool) {
  return {{"receiver_id", get_string(s.receiver_id)}, {"time_ns", s.time_ns},
          {"heading_rad", num(s.heading_rad)}};
}

}  // namespace vlp::tool
