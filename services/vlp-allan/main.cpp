// vlp-allan: white RSS noise of every LED at every receiver from Allan variance
// (Section III.B, Table I). Per (receiver, LED) the RSS series of the RssFrames feeds an
// Allan accumulator at the frame rate over octave cluster sizes up to max_tau_s; the
// white-noise fit over the -1/2 region gives the per-sample sigma that ALSQ and the EKF
// put into R (Eq. 22). Estimates are published on NoiseEstimate (reliable, transient-local,
// keep-last 1 per instance) and kept on disk, so a restart republishes them at once.
//
// Gaps: a frame more than 1.5 periods after the previous one, or an invalid RSS of one
// LED, ends that series' current segment; segments are pooled (pooled_allan.hpp), so no
// cluster difference spans a gap. A segment counts only for the taus it is long enough
// for, and not at all when shorter than min_segment_s: loss never yields an estimate
// from spans too short for it. A frame less than half a
// period after the previous one is dropped (the series stays at the configured rate). A
// change of the demodulator settings (sample_rate_hz or window_samples of the frames)
// restarts the receiver's accumulators: the noise of other settings is other noise.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "noise_store.hpp"
#include "pooled_allan.hpp"
#include "vlp/allan.hpp"
#include "vlp/config_error.hpp"
#include "vlp/svc/frame_clock.hpp"
#include "vlp/svc/receiver_config.hpp"
#include "vlp/svc/service.hpp"

namespace {

using vlp::ConfigError;
using vlp::svc::FrameClock;
using vlp::svc::NoiseRecord;

std::string default_state_dir() {
  // systemd's StateDirectory= may list several directories, separated by ':'.
  if (const char* s = std::getenv("STATE_DIRECTORY"); s && *s) {
    const std::string dirs(s);
    return dirs.substr(0, dirs.find(':'));
  }
  return "state";
}

struct AllanServiceConfig {
  vlp::svc::ReceiverConfig rx;         // allow-list, admission, expiry, time window
  double rate_limit_factor = 2.0;      // frames/s accepted per receiver, x rate_hz
  double rate_hz = 10.0;               // RSS frame rate (vlp-demod --rate-hz)
  double max_tau_s = 60.0;             // longest cluster time of the curve
  double publish_period_s = 1.0;       // republish at least this often (frame time)
  double min_change = 0.02;            // ... or when sigma moved by this fraction
  std::size_t min_samples = 100;       // no estimate from fewer samples
  double min_segment_s = 2.0;          // gap-free spans shorter than this count for nothing
  std::string state_dir = default_state_dir();
  double state_period_s = 1.0;         // write the state at most this often

  void validate() const {
    const char* s = "AllanServiceConfig";
    rx.validate();
    if (!(std::isfinite(rate_limit_factor) && rate_limit_factor >= 1.0))
      throw ConfigError(s, 0, "rate_limit_factor", "must be finite and >= 1");
    auto positive = [&](double v, const char* key) {
      if (!(std::isfinite(v) && v > 0.0)) throw ConfigError(s, 0, key, "must be finite and > 0");
    };
    positive(rate_hz, "rate_hz");
    positive(max_tau_s, "max_tau_s");
    positive(publish_period_s, "publish_period_s");
    positive(state_period_s, "state_period_s");
    if (!(std::isfinite(min_change) && min_change >= 0.0))
      throw ConfigError(s, 0, "min_change", "must be finite and >= 0");
    // The fit needs at least two cluster sizes, 1 and 2 samples.
    if (max_tau_s * rate_hz < 2.0)
      throw ConfigError(s, 0, "max_tau_s", "must span at least 2 frames (max_tau_s * rate_hz >= 2)");
    if (min_samples < 5) throw ConfigError(s, 0, "min_samples", "must be >= 5");
    if (!(std::isfinite(min_segment_s) && min_segment_s >= 0.0 && min_segment_s <= max_tau_s))
      throw ConfigError(s, 0, "min_segment_s", "must be finite, >= 0 and <= max_tau_s");
    if (state_dir.empty()) throw ConfigError(s, 0, "state_dir", "must not be empty");
  }
};

class AllanService {
 public:
  AllanService(vlp::svc::Service& svc, const AllanServiceConfig& cfg)
      : svc_(svc),
        cfg_(cfg),
        writer_(svc.participant()),
        store_(cfg.state_dir),
        m_list_(vlp::tau_multiples(
            2 * static_cast<std::size_t>(std::floor(cfg.max_tau_s * cfg.rate_hz)) + 1,
            vlp::TauSet::octave)),
        period_ns_(1e9 / cfg.rate_hz),
        receivers_(cfg.rx.limits(cfg.rate_limit_factor * cfg.rate_hz), cfg.rx.filter(),
                   [this](const std::string& id, Table::Entry& e, const char* why) { forget(id, e, why); }) {
    spdlog::info("{} frames/s, cluster sizes {}..{} ({} taus), state in {}; receivers: {}",
                 cfg.rate_hz, m_list_.front(), m_list_.back(), m_list_.size(),
                 store_.dir().string(), receivers_.filter().describe());
  }

  // Forgets receivers silent for receiver_expiry_s.
  void expire() { receivers_.expire(vlp::svc::monotonic_s()); }

  // Publishes the stored estimates before the loop starts; the writer keeps them for
  // readers that join later.
  void restore() {
    std::size_t n = 0;
    const double now_s = vlp::svc::monotonic_s();
    for (NoiseRecord& r : store_.load()) {
      // Restored receivers are on probation (unless configured) until they send again:
      // stored state never locks a new receiver out.
      Table::Entry* e = receivers_.admit(r.receiver_id, now_s);
      if (!e) continue;
      e->state.stored = true;
      Led& led = e->state.leds[r.led_id];
      led.published = r;
      publish(led.published);
      ++n;
    }
    spdlog::info("restored {} noise estimates", n);
  }

  void on_frame(const vlp_RssFrame& f) {
    auto& drops = svc_.drops();
    const auto checked = vlp::svc::checked_id(vlp::svc::get_string(f.receiver_id), drops);
    if (!checked) return;
    const std::string& id = *checked;
    if (!(std::isfinite(f.sample_rate_hz) && f.sample_rate_hz > 0.0) || f.window_samples == 0)
      return drops.drop("bad_frame", fmt::format("{}: sample_rate_hz {}, window_samples {}", id,
                                                 f.sample_rate_hz, f.window_samples));
    const std::int64_t t = f.window_end_time_ns;
    if (!vlp::svc::within_clock_window(t, vlp::svc::realtime_ns(), cfg_.rx.time_window_s))
      return drops.drop("bad_clock", fmt::format("{}: window_end_time_ns {} more than {} s from the host clock",
                                                 id, t, cfg_.rx.time_window_s));
    const double now_s = vlp::svc::monotonic_s();
    Table::Entry* e = receivers_.admit(id, now_s, drops);
    if (!e) return;  // refused (counted), or not in the allow-list
    if (!e->bucket.take(now_s))
      return drops.drop("rate_limited", fmt::format("{}: more than {:.0f} frames/s", id, e->bucket.rate()));
    Receiver& r = e->state;
    // Frames less than half a period apart are too early: the series stays at rate_hz.
    if (!r.clock.started()) r.clock = FrameClock(10, std::llround(0.5 * period_ns_));
    const std::int64_t prev_ns = r.clock.last_ns();
    const FrameClock::Step step = r.clock.advance(t);
    const double dt = static_cast<double>(step.step_ns);
    switch (step.verdict) {
      case FrameClock::Verdict::bad_time:
        return drops.drop("bad_time", fmt::format("{}: frame at {} ns after one at {} ns", id, t, prev_ns));
      case FrameClock::Verdict::out_of_order:
        return drops.drop("out_of_order", fmt::format("{}: frame at {} ns after one at {} ns", id,
                                                      t, prev_ns));
      case FrameClock::Verdict::first:
        spdlog::debug("receiver {}: first frame, {} LEDs", id, f.leds._length);
        break;
      case FrameClock::Verdict::restart:
        drops.drop("clock_step_back", fmt::format("{}: frames {:.3f} s back in time; segment closed",
                                                  id, -dt * 1e-9));
        for (auto& [led_id, led] : r.leds)
          if (led.allan) led.allan->break_segment();
        break;
      case FrameClock::Verdict::too_early:  // the series stays at the configured rate
        return drops.drop("too_early", fmt::format("{}: frame {:.1f} ms after the previous one "
                                                   "(rate_hz {})", id, dt * 1e-6, cfg_.rate_hz));
      case FrameClock::Verdict::forward:
        if (receivers_.good(*e)) spdlog::info("receiver {}: established", id);
        if (dt > 1.5 * period_ns_) {
          drops.drop("frame_gap", fmt::format("{}: {:.0f} ms without frames; segment closed", id,
                                              dt * 1e-6));
          for (auto& [led_id, led] : r.leds)
            if (led.allan) led.allan->break_segment();
        }
        break;
    }
    if (step.verdict != FrameClock::Verdict::first &&
        (f.sample_rate_hz != r.sample_rate_hz || f.window_samples != r.window_samples)) {
      // Counted and rate-limited like a drop: the history of other settings is dropped.
      drops.drop("demod_settings_changed",
                 fmt::format("{}: demodulator now {} Hz, {} samples per window; noise "
                             "accumulation restarts", id, f.sample_rate_hz, f.window_samples));
      for (auto& [led_id, led] : r.leds) led.allan.reset();
    }
    r.sample_rate_hz = f.sample_rate_hz;
    r.window_samples = f.window_samples;

    for (std::uint32_t i = 0; i < f.leds._length; ++i) {
      const vlp_LedRss& in = f.leds._buffer[i];
      const std::string_view led_view = vlp::svc::get_string(in.led_id);
      if (!vlp::svc::valid_id(led_view)) {
        drops.drop("bad_led", fmt::format("{}: led_id '{}'", id, vlp::svc::printable(led_view)));
        continue;
      }
      const std::string led_id(led_view);
      auto lit = r.leds.find(led_id);
      if (lit == r.leds.end()) {
        if (r.leds.size() >= vlp_MAX_LEDS) {
          drops.drop("too_many_leds", fmt::format("{}: LED {} ignored", id, led_id));
          continue;
        }
        lit = r.leds.emplace(led_id, Led{}).first;
      }
      Led& led = lit->second;
      if (!led.allan)
        led.allan.emplace(cfg_.rate_hz, m_list_,
                          static_cast<std::size_t>(std::llround(cfg_.min_segment_s * cfg_.rate_hz)));
      if (led.last_time_ns == t) {
        drops.drop("duplicate_led", fmt::format("{}: LED {} twice in one frame", id, led_id));
        continue;
      }
      // An LED missing from the previous frame has a hole in its series.
      if (led.last_time_ns != prev_ns) led.allan->break_segment();
      led.last_time_ns = t;
      if (!in.valid || !std::isfinite(in.rss)) {
        drops.drop("invalid_rss", fmt::format("{}: LED {} not demodulated; segment closed", id, led_id));
        led.allan->break_segment();
        continue;
      }
      led.allan->add(in.rss);
      update(r, id, led_id, led, t);
    }
    maybe_save(false);
  }

  // Writes whatever changed since the last save (at the end of run()).
  void flush() { maybe_save(true); }

 private:
  struct Led {
    std::optional<vlp::svc::PooledAllan> allan;
    std::int64_t last_time_ns = 0;
    NoiseRecord published;               // last estimate published (ok or not)
    std::int64_t published_time_ns = 0;  // frame time of that publication
    bool published_now = false;          // published by this run
  };
  struct Receiver {
    FrameClock clock;
    double sample_rate_hz = 0.0;
    std::uint32_t window_samples = 0;
    std::map<std::string, Led> leds;
    bool dirty = false;
    bool stored = false;  // has a state file (saved or restored)
  };

  void update(Receiver& rx_state, const std::string& rx, const std::string& led_id, Led& led,
              std::int64_t t) {
    const vlp::svc::PooledAllan& a = *led.allan;
    if (a.samples() < cfg_.min_samples) return;
    // A restored estimate may rest on far more samples than this run has seen: it stays
    // until this run has as many, or 10 x min_samples.
    if (!led.published_now && led.published.ok &&
        a.samples() < std::min<std::uint64_t>(led.published.sample_count, 10 * cfg_.min_samples))
      return;
    const auto curve = a.curve();
    const vlp::WhiteNoiseFit fit = vlp::fit_white_noise(curve, a.rate_hz());  // Table I steps 3-4
    const bool due = !led.published_now ||
                     // |..|: after the clock stepped back, not silent until it is back.
                     std::abs(static_cast<double>(t) - static_cast<double>(led.published_time_ns)) >=
                         cfg_.publish_period_s * 1e9;
    if (fit.ok) {
      const double prev = led.published.sigma;
      const bool moved = !led.published.ok || std::abs(fit.sigma_tau0 - prev) > cfg_.min_change * prev;
      if (!moved && !due) return;
    } else {
      // A good estimate (restored or earlier) stays published; readers keep only the last one.
      if (led.published.ok || !due) {
        spdlog::debug("{}/{}: no white-noise fit: {}", rx, led_id, fit.message);
        return;
      }
    }
    NoiseRecord r;
    r.receiver_id = rx;
    r.led_id = led_id;
    r.sigma = fit.sigma_tau0;
    r.N = fit.N;
    r.rate_hz = a.rate_hz();
    r.sample_count = a.samples();
    r.fit_tau_lo_s = fit.fit_tau_lo_s;
    r.fit_tau_hi_s = fit.fit_tau_hi_s;
    for (const auto& p : curve) r.curve.push_back({p.tau_s, p.oadev, p.clusters});
    r.ok = fit.ok;
    r.message = fit.ok ? fmt::format("{} samples in {} segments, {} points fitted", a.samples(),
                                     a.segments(), fit.points)
                       : fit.message;
    if (fit.ok && !led.published.ok)
      spdlog::info("{}/{}: sigma {:.4g} from {} samples (fit {}..{} s)", rx, led_id, r.sigma,
                   r.sample_count, r.fit_tau_lo_s, r.fit_tau_hi_s);
    led.published = std::move(r);
    led.published_time_ns = t;
    led.published_now = true;
    publish(led.published);
    if (led.published.ok) rx_state.dirty = true;
  }

  using Table = vlp::svc::ReceiverTable<Receiver>;

  // A receiver gone: its estimates leave the topic, and the disk unless it is configured
  // (a configured receiver's noise is worth keeping for its return).
  void forget(const std::string& id, Table::Entry& e, const char* why) {
    // Only what was published or stored: a fresh id costs no message and no disk access.
    for (const auto& [led_id, led] : e.state.leds) {
      if (!led.published_now && !led.published.ok) continue;
      vlp_NoiseEstimate key{};
      vlp::svc::set_string(key.receiver_id, id);
      vlp::svc::set_string(key.led_id, led_id);
      writer_.unregister(key);
    }
    bool removed = false;
    if (!e.configured && e.state.stored) {
      try {
        removed = store_.remove(id);
      } catch (const std::exception& ex) {
        svc_.drops().drop("state_write_failed", fmt::format("{}: {}", id, ex.what()));
      }
    }
    spdlog::log(receivers_.established(e) || removed ? spdlog::level::info : spdlog::level::debug,
                "receiver {}: {}, forgotten{}", id, why, removed ? " (state file removed)" : "");
  }

  void publish(const NoiseRecord& r) {
    const vlp_NoiseEstimate s = vlp::svc::to_sample(r, points_);
    if (!writer_.write(s))
      svc_.drops().drop("noise_write_timeout",
                        fmt::format("{}/{}: a reliable reader is too slow", r.receiver_id, r.led_id));
  }

  void maybe_save(bool force) {
    const auto now = std::chrono::steady_clock::now();
    if (!force && now - last_save_ < std::chrono::duration<double>(cfg_.state_period_s)) return;
    bool wrote = false;
    receivers_.for_each([&](const std::string& rx, Table::Entry& e) {
      Receiver& r = e.state;
      if (!r.dirty) return;
      std::vector<NoiseRecord> recs;
      for (const auto& [led_id, led] : r.leds)
        if (led.published.ok) recs.push_back(led.published);
      try {
        store_.save(rx, recs);
        r.dirty = false;
        r.stored = true;
      } catch (const std::exception& ex) {
        svc_.drops().drop("state_write_failed", fmt::format("{}: {}", rx, ex.what()));
      }
      wrote = true;
    });
    if (wrote) last_save_ = now;
  }

  vlp::svc::Service& svc_;
  const AllanServiceConfig& cfg_;
  vlp::svc::Writer<vlp_NoiseEstimate> writer_;
  vlp::svc::NoiseStore store_;
  std::vector<std::size_t> m_list_;
  double period_ns_;
  Table receivers_;
  std::vector<vlp_AllanPointT> points_;
  std::chrono::steady_clock::time_point last_save_{};
};

}  // namespace

int main(int argc, char** argv) {
  return vlp::svc::run_main(argc, argv, [](int ac, char** av) {
    vlp::svc::Service svc("vlp-allan", "White RSS noise per LED from Allan variance");
    AllanServiceConfig cfg;
    auto& o = svc.options();
    vlp::svc::add_receiver_options(o, cfg.rx, "measure");
    o.add("rate_limit_factor", cfg.rate_limit_factor, "frames/s accepted per receiver, as a multiple of rate_hz");
    o.add("rate_hz", cfg.rate_hz, "RSS frame rate (as vlp-demod --rate-hz)");
    o.add("max_tau_s", cfg.max_tau_s, "longest Allan cluster time (octave steps from 1 frame)");
    o.add("publish_period_s", cfg.publish_period_s, "republish each estimate at least this often");
    o.add("min_change", cfg.min_change, "also republish when sigma moved by this fraction");
    o.add("min_samples", cfg.min_samples, "frames needed before the first estimate");
    o.add("min_segment_s", cfg.min_segment_s, "gap-free spans shorter than this do not count");
    o.add("state_dir", cfg.state_dir, "where the estimates persist (default $STATE_DIRECTORY or ./state)");
    o.add("state_period_s", cfg.state_period_s, "write the state at most this often");
    svc.parse(ac, av);
    svc.validate(cfg);
    AllanService allan(svc, cfg);
    allan.restore();
    svc.on_tick([&] { allan.expire(); });
    svc.subscribe<vlp_RssFrame>(
        [&](const vlp_RssFrame& f, const dds_sample_info_t&) { allan.on_frame(f); });
    const int rc = svc.run();
    allan.flush();
    return rc;
  });
}
