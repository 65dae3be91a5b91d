#pragma once
// One RSS frame as vlp-demod publishes it (33 kS/s, 0.1 s windows), for tests that
// stand in for vlp-demod.
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "vlp/svc/topics.hpp"

namespace vlp::testing {

// Receiver rx's frame at t_ns over the first n_leds of leds (all by default), which it
// points into, not owns.
inline vlp_RssFrame rss_frame(std::string_view rx, std::int64_t t_ns, std::vector<vlp_LedRss>& leds,
                              std::uint32_t source_seq = 0, std::size_t n_leds = SIZE_MAX) {
  vlp_RssFrame f{};
  vlp::svc::set_string(f.receiver_id, rx);
  f.window_end_time_ns = t_ns;
  f.source_seq = source_seq;
  f.sample_rate_hz = 33000.0;
  f.window_samples = 3300;
  f.leds._buffer = leds.data();
  f.leds._length = f.leds._maximum = static_cast<std::uint32_t>(n_leds < leds.size() ? n_leds : leds.size());
  f.leds._release = false;
  return f;
}

}  // namespace vlp::testing
