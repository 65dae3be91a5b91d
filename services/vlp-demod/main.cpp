// vlp-demod: raw receiver samples in, per-LED RSS out (Section III.A). For every
// receiver it keeps the last window of samples and, every hop = sample_rate / rate_hz
// samples, demodulates the window at the map's LED frequencies and publishes an
// RssFrame. A gap in the frame sequence empties the window: no window spans lost samples.
#include <spdlog/spdlog.h>

#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vlp/demod.hpp"
#include "vlp/map.hpp"
#include "vlp/svc/receiver_config.hpp"
#include "vlp/svc/service.hpp"

namespace {

using vlp::ConfigError;

struct DemodServiceConfig {
  std::string map_path;
  vlp::svc::ReceiverConfig rx;         // allow-list, admission, expiry, time window
  double rate_limit_factor = 2.0;      // samples/s accepted per receiver, x its sample rate
  double rate_hz = 10.0;               // RSS frames per second per receiver
  double window_s = 0.1;               // demodulation window
  double sample_rate_hz = 33000.0;     // expected rate; other rates get their own demodulator
  double max_sample_rate_hz = 1e6;     // blocks claiming more are bad: the window's memory scales with it
  std::string window = "blackman_harris";
  std::string method = "automatic";

  void validate() const {
    const char* s = "DemodServiceConfig";
    rx.validate();
    if (!(std::isfinite(rate_limit_factor) && rate_limit_factor >= 1.0))
      throw ConfigError(s, 0, "rate_limit_factor", "must be finite and >= 1");
    if (map_path.empty()) throw ConfigError(s, 0, "map", "is required");
    if (!(std::isfinite(rate_hz) && rate_hz > 0.0))
      throw ConfigError(s, 0, "rate_hz", "must be finite and > 0");
    if (!(std::isfinite(window_s) && window_s > 0.0))
      throw ConfigError(s, 0, "window_s", "must be finite and > 0");
    if (!(std::isfinite(sample_rate_hz) && sample_rate_hz > 0.0))
      throw ConfigError(s, 0, "sample_rate_hz", "must be finite and > 0");
    if (rate_hz > sample_rate_hz)
      throw ConfigError(s, 0, "rate_hz", "must not exceed sample_rate_hz");
    if (!(std::isfinite(max_sample_rate_hz) && max_sample_rate_hz >= sample_rate_hz))
      throw ConfigError(s, 0, "max_sample_rate_hz", "must be finite and >= sample_rate_hz");
    window_kind();
    demod_method();
  }
  vlp::WindowKind window_kind() const {
    if (window == "hann") return vlp::WindowKind::hann;
    if (window == "blackman_harris") return vlp::WindowKind::blackman_harris;
    throw ConfigError("DemodServiceConfig", 0, "window", "must be hann or blackman_harris");
  }
  vlp::DemodMethod demod_method() const {
    if (method == "automatic") return vlp::DemodMethod::automatic;
    if (method == "fft") return vlp::DemodMethod::fft;
    if (method == "goertzel") return vlp::DemodMethod::goertzel;
    throw ConfigError("DemodServiceConfig", 0, "method", "must be automatic, fft or goertzel");
  }
};

// The demodulator settings for one sample rate, and whether the map's LEDs can be told
// apart at that rate (the map is re-validated with the rate's rules).
class DemodFactory {
 public:
  DemodFactory(const DemodServiceConfig& cfg, std::string map_text)
      : cfg_(cfg), map_text_(std::move(map_text)) {
    map_at(cfg_.sample_rate_hz);  // a map it cannot use is rejected before DDS starts
  }

  vlp::DemodConfig config_for(double rate_hz) const {
    vlp::DemodConfig dc;
    dc.sample_rate_hz = rate_hz;
    dc.window_samples = static_cast<std::size_t>(std::lround(cfg_.window_s * rate_hz));
    dc.window = cfg_.window_kind();
    dc.method = cfg_.demod_method();
    return dc;
  }

  // Throws ConfigError when this rate cannot serve the map.
  vlp::Demodulator make(double rate_hz, vlp::RoomMap* map_out = nullptr) const {
    const vlp::DemodConfig dc = config_for(rate_hz);
    const vlp::RoomMap map = map_at(rate_hz);
    std::vector<double> f;
    for (const auto& led : map.leds) f.push_back(led.frequency_hz);
    if (map_out) *map_out = map;
    return vlp::Demodulator(dc, std::move(f));
  }

 private:
  // The map, validated with the rules of this rate; every LED needs its frequency_hz.
  vlp::RoomMap map_at(double rate_hz) const {
    const vlp::DemodConfig dc = config_for(rate_hz);
    dc.validate();
    vlp::MapRules rules;
    rules.sample_rate_hz = rate_hz;
    rules.min_separation_hz = dc.resolution_hz();
    rules.require_frequency = true;
    return vlp::parse_map(map_text_, cfg_.map_path, rules);
  }

  const DemodServiceConfig& cfg_;
  std::string map_text_;
};

class DemodService {
 public:
  DemodService(vlp::svc::Service& svc, const DemodServiceConfig& cfg, std::string map_text)
      : svc_(svc), cfg_(cfg), factory_(cfg, std::move(map_text)), writer_(svc.participant()),
        receivers_(cfg.rx.limits(cfg.rate_limit_factor * cfg.sample_rate_hz), cfg.rx.filter(),
                   [this](const std::string& id, Table::Entry& e, const char* why) {
                     forget(id, receivers_.established(e), e.state.published, why);
                     log_losses(id, e.state);
                   }) {
    // The configured rate must work: a map the demodulator cannot separate is a bad
    // configuration, found at start-up.
    factory_.make(cfg.sample_rate_hz, &map_);
    if (map_.leds.size() > vlp_MAX_LEDS)
      throw ConfigError(cfg.map_path, 0, "leds",
                        "more than " + std::to_string(vlp_MAX_LEDS) + " LEDs do not fit an RssFrame");
    for (const auto& led : map_.leds)
      if (led.id.size() >= sizeof(vlp_LedId))
        throw ConfigError(cfg.map_path, 0, "leds", "LED id '" + led.id + "' longer than " +
                                                       std::to_string(sizeof(vlp_LedId) - 1));
    leds_.resize(map_.leds.size());
    for (std::size_t i = 0; i < map_.leds.size(); ++i)
      vlp::svc::set_string(leds_[i].led_id, map_.leds[i].id);
    amplitudes_.resize(map_.leds.size());
    spdlog::info("map {}: {} LEDs; window {} s, {} frames/s; receivers: {}", cfg.map_path,
                 map_.leds.size(), cfg.window_s, cfg.rate_hz,
                 receivers_.filter().describe());
  }

  // Forgets receivers silent for receiver_expiry_s.
  void expire() { receivers_.expire(vlp::svc::monotonic_s()); }

  // At shutdown: the sample blocks each receiver still in the table lost.
  void log_losses() {
    receivers_.for_each([](const std::string& id, const Table::Entry& e) { log_losses(id, e.state); });
  }

  void on_block(const vlp_SampleBlock& b) {
    auto& drops = svc_.drops();
    const auto checked = vlp::svc::checked_id(vlp::svc::get_string(b.receiver_id), drops);
    if (!checked) return;
    const std::string& id = *checked;
    if (!(std::isfinite(b.sample_rate_hz) && b.sample_rate_hz >= cfg_.rate_hz &&
          b.sample_rate_hz <= cfg_.max_sample_rate_hz))
      return drops.drop("bad_block", fmt::format("{}: sample_rate_hz {} (max_sample_rate_hz {})", id,
                                                 b.sample_rate_hz, cfg_.max_sample_rate_hz));
    if (!(std::isfinite(b.rss_units_per_count) && b.rss_units_per_count > 0.0))
      return drops.drop("bad_block",
                        fmt::format("{}: rss_units_per_count {}", id, b.rss_units_per_count));
    if (b.samples._length == 0 || !b.samples._buffer)
      return drops.drop("bad_block", fmt::format("{}: no samples", id));

    if (!vlp::svc::within_clock_window(b.host_time_ns, vlp::svc::realtime_ns(), cfg_.rx.time_window_s))
      return drops.drop("bad_clock", fmt::format("{}: host_time_ns {} more than {} s from the host clock",
                                                 id, b.host_time_ns, cfg_.rx.time_window_s));

    const double now_s = vlp::svc::monotonic_s();
    Table::Entry* e = receivers_.admit(id, now_s, drops);
    if (!e) return;  // refused (counted), or not in the allow-list
    Receiver& r = e->state;
    // Debug: a peer inventing ids must not flood the log (established: info).
    if (r.rate_hz == 0.0) spdlog::debug("receiver {}: first block, {} Hz", id, b.sample_rate_hz);
    // Beyond the physical rate: one id's flood costs the others nothing. The limit follows
    // the block's rate; what is banked stays, so changing rates earns no samples.
    if (b.sample_rate_hz != r.rate_hz) e->bucket.set_rate(cfg_.rate_limit_factor * b.sample_rate_hz);
    if (!e->bucket.take(now_s, static_cast<double>(b.samples._length)))
      return drops.drop("rate_limited", fmt::format("{}: more than {:.0f} samples/s", id, e->bucket.rate()));
    if (b.sample_rate_hz != r.rate_hz) set_rate(id, r, b.sample_rate_hz);
    if (!r.demod)
      return drops.drop("unseparable_rate",
                        fmt::format("{}: the map cannot be demodulated at {} Hz", id, r.rate_hz));
    if (r.have_seq && b.seq != r.next_seq) {
      const std::uint32_t ahead = b.seq - r.next_seq;  // modulo 2^32, as the counter wraps
      if (ahead < 0x8000'0000u) {
        drops.drop("seq_gap", fmt::format("{}: expected block {}, got {} ({} lost); window reset",
                                          id, r.next_seq, b.seq, ahead));
        r.blocks_lost += ahead;
        ++r.gaps;
      } else  // behind: vlp-acquire restarted and counts from 0 again
        drops.drop("seq_restart", fmt::format("{}: expected block {}, got {}; window reset", id,
                                              r.next_seq, b.seq));
      r.reset();
    } else if (r.have_seq) {
      if (receivers_.good(*e)) spdlog::info("receiver {}: established", id);
    }
    r.have_seq = true;
    r.next_seq = b.seq + 1;

    const std::size_t W = r.ring.size();
    for (std::uint32_t k = 0; k < b.samples._length; ++k) {
      r.ring[r.head] = static_cast<float>(b.samples._buffer[k] * b.rss_units_per_count);
      r.head = (r.head + 1) % W;
      if (r.filled < W) ++r.filled;
      ++r.since;
      if (r.filled == W && r.since >= r.hop) {
        r.since = 0;
        // host_time_ns is when the block's last sample was read; sample k came earlier.
        const auto before_ns =
            std::llround(static_cast<double>(b.samples._length - 1 - k) * 1e9 / r.rate_hz);
        publish(id, r, b.host_time_ns - before_ns, b.seq);
      }
    }
  }

 private:
  struct Receiver {
    double rate_hz = 0.0;
    std::unique_ptr<vlp::Demodulator> demod;  // null: the map is not separable at rate_hz
    std::vector<float> ring;
    std::vector<float> window;
    std::size_t head = 0, filled = 0, since = 0, hop = 1;
    bool have_seq = false;
    std::uint32_t next_seq = 0;
    // Blocks missing in the sequence (the drop log names only the first gap of every
    // 10 s): logged when the receiver is forgotten and at shutdown.
    std::uint64_t blocks_lost = 0, gaps = 0;
    bool published = false;  // an RssFrame went out: the writer holds its instance
    void reset() {
      head = filled = 0;
      since = hop;  // the first full window is published at once
    }
  };

  void set_rate(const std::string& id, Receiver& r, double rate_hz) {
    r.rate_hz = rate_hz;
    r.have_seq = false;
    r.demod.reset();
    std::size_t W = 0;
    try {
      r.demod = std::make_unique<vlp::Demodulator>(factory_.make(rate_hz));
      W = r.demod->config().window_samples;
      r.ring.assign(W, 0.0f);
      r.window.resize(W);
    } catch (const std::exception& e) {  // ConfigError, or no memory for the window
      r.demod.reset();
      r.ring = {};
      r.window = {};
      spdlog::warn("receiver {}: cannot demodulate at {} Hz: {}", id, rate_hz, e.what());
      return;
    }
    r.hop = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(rate_hz / cfg_.rate_hz)));
    r.reset();
    spdlog::debug("receiver {}: {} Hz, window {} samples, hop {}", id, rate_hz, W, r.hop);
  }

  void publish(const std::string& id, Receiver& r, std::int64_t end_ns, std::uint32_t seq) {
    const std::size_t W = r.ring.size();
    // Oldest sample first: the ring from head to its end, then from its start to head.
    std::copy(r.ring.begin() + static_cast<std::ptrdiff_t>(r.head), r.ring.end(), r.window.begin());
    std::copy(r.ring.begin(), r.ring.begin() + static_cast<std::ptrdiff_t>(r.head),
              r.window.begin() + static_cast<std::ptrdiff_t>(W - r.head));
    if (!r.demod->demodulate(r.window, amplitudes_))
      svc_.drops().drop("demod_failed", fmt::format("{}: window not demodulated", id));
    for (std::size_t i = 0; i < leds_.size(); ++i) {
      leds_[i].rss = amplitudes_[i];
      leds_[i].valid = std::isfinite(amplitudes_[i]);
    }
    vlp_RssFrame f{};
    vlp::svc::set_string(f.receiver_id, id);
    f.window_end_time_ns = end_ns;
    f.source_seq = seq;
    f.sample_rate_hz = r.rate_hz;
    f.window_samples = static_cast<std::uint32_t>(W);
    f.leds._buffer = leds_.data();
    f.leds._length = f.leds._maximum = static_cast<std::uint32_t>(leds_.size());
    f.leds._release = false;
    r.published = true;
    if (!writer_.write(f))
      svc_.drops().drop("rss_write_timeout", fmt::format("{}: a reliable reader is too slow", id));
  }

  using Table = vlp::svc::ReceiverTable<Receiver>;

  static void log_losses(const std::string& id, const Receiver& r) {
    if (r.gaps > 0) spdlog::info("receiver {}: {} sample blocks lost in {} gaps", id, r.blocks_lost, r.gaps);
  }

  void forget(const std::string& id, bool established, bool published, const char* why) {
    spdlog::log(established ? spdlog::level::info : spdlog::level::debug, "receiver {}: {}, forgotten", id, why);
    if (!published) return;  // no instance of ours to end
    vlp_RssFrame key{};
    vlp::svc::set_string(key.receiver_id, id);
    writer_.unregister(key);
  }

  vlp::svc::Service& svc_;
  const DemodServiceConfig& cfg_;
  DemodFactory factory_;
  vlp::svc::Writer<vlp_RssFrame> writer_;
  vlp::RoomMap map_;
  std::vector<vlp_LedRss> leds_;
  std::vector<double> amplitudes_;
  Table receivers_;
};

}  // namespace

int main(int argc, char** argv) {
  return vlp::svc::run_main(argc, argv, [](int ac, char** av) {
    vlp::svc::Service svc("vlp-demod", "Demodulates receiver samples into per-LED RSS frames");
    DemodServiceConfig cfg;
    auto& o = svc.options();
    o.add("map", cfg.map_path, "room map TOML (LED ids and modulation frequencies)");
    vlp::svc::add_receiver_options(o, cfg.rx, "demodulate");
    o.add("rate_limit_factor", cfg.rate_limit_factor,
          "samples/s accepted per receiver, as a multiple of its sample rate");
    o.add("rate_hz", cfg.rate_hz, "RSS frames per second per receiver");
    o.add("window_s", cfg.window_s, "demodulation window length");
    o.add("sample_rate_hz", cfg.sample_rate_hz, "expected receiver sample rate");
    o.add("max_sample_rate_hz", cfg.max_sample_rate_hz, "blocks claiming a higher rate are dropped");
    o.add("window", cfg.window, "window function: hann or blackman_harris");
    o.add("method", cfg.method, "automatic, fft or goertzel");
    svc.parse(ac, av);
    svc.validate(cfg);
    DemodService demod(svc, cfg, vlp::svc::read_config_file(cfg.map_path));
    svc.on_tick([&] { demod.expire(); });
    svc.subscribe<vlp_SampleBlock>(
        [&](const vlp_SampleBlock& b, const dds_sample_info_t&) { demod.on_block(b); });
    const int rc = svc.run();
    demod.log_losses();
    return rc;
  });
}
