// vlp-track: positions from RSS frames. Per receiver, a vlp::Tracker (libvlp
// tracker.hpp, the same code as `vlp track`) turns every RssFrame into an ALSQ fix (Eqs.
// 13-27) and an EKF step (Table II), with R from the receiver's noise estimates
// (NoiseEstimate from vlp-allan: sigma of Eq. 22) plus the channel model's error
// (noise_model.hpp), or the paper's R. Fixes go out on Fix, the filtered state on
// TrackState, both stamped with the frame's window_end_time_ns as source_time_ns. A
// receiver's carrier heading (Heading, from its gyro or odometry) turns its estimated
// tilt with the carrier before each frame (Tracker::turn).
#include <spdlog/spdlog.h>

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "vlp/alsq.hpp"
#include "vlp/config_error.hpp"
#include "vlp/map.hpp"
#include "vlp/tracker.hpp"
#include "vlp/svc/frame_clock.hpp"
#include "vlp/svc/receiver_config.hpp"
#include "vlp/svc/service.hpp"

namespace {

using vlp::ConfigError;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::uint64_t kQuietFrames = 2;  // good frames of a new id before it is published

struct TrackServiceConfig {
  std::string map_path;
  vlp::svc::ReceiverConfig rx;         // allow-list, admission, expiry, time window
  double max_frame_rate_hz = 25.0;     // RSS frames/s accepted per receiver (10 Hz physical)
  std::string solver = "alsq";
  double accel_noise_mps2 = vlp::walking_ekf().accel_noise_mps2;
  double default_variance = vlp::AlsqConfig{}.default_variance;  // C_R of Eq. 15
  double max_gap_s = vlp::EkfConfig{}.max_dt_s;
  std::string noise_model = "model_error";  // or paper (Eq. 22 as printed)
  double model_error = vlp::NoiseModelConfig{}.default_model_error;  // e of LEDs the map gives none
  std::string tilt = "map";                 // map (known or level) or estimate
  double tilt_sigma = vlp::EkfConfig{}.tilt_sigma;  // with tilt estimate: the tilt's sigma, slope
  std::string gain = "fixed";               // or estimate: a gain common to all LEDs (EkfConfig::estimate_gain)
  double max_ok_sigma_m = vlp::EkfConfig{}.max_ok_sigma_m;  // a larger position sigma is degraded, not ok
  double max_blocking_ms = 10.0;   // longest a slow reliable reader may hold a write

  void validate() const {
    const char* s = "TrackServiceConfig";
    if (map_path.empty()) throw ConfigError(s, 0, "map", "is required");
    solver_kind();
    if (!(std::isfinite(max_blocking_ms) && max_blocking_ms >= 0.0))
      throw ConfigError(s, 0, "max_blocking_ms", "must be finite and >= 0");
    rx.validate();
    if (!(std::isfinite(max_frame_rate_hz) && max_frame_rate_hz > 0.0))
      throw ConfigError(s, 0, "max_frame_rate_hz", "must be finite and > 0");
    if (noise_model != "model_error" && noise_model != "paper")
      throw ConfigError(s, 0, "noise_model", "must be model_error or paper");
    if (tilt != "map" && tilt != "estimate") throw ConfigError(s, 0, "tilt", "must be map or estimate");
    if (gain != "fixed" && gain != "estimate") throw ConfigError(s, 0, "gain", "must be fixed or estimate");
    tracker_config().validate();
  }
  vlp::SolverKind solver_kind() const {
    if (solver == "alsq") return vlp::SolverKind::alsq;
    if (solver == "lm") return vlp::SolverKind::lm;
    throw ConfigError("TrackServiceConfig", 0, "solver", "must be alsq or lm");
  }
  vlp::AlsqConfig alsq_config() const {
    vlp::AlsqConfig c;
    c.solver = solver_kind();
    c.default_variance = default_variance;
    return c;
  }
  vlp::TrackerConfig tracker_config() const {
    vlp::TrackerConfig c;
    c.alsq = alsq_config();
    c.ekf.accel_noise_mps2 = accel_noise_mps2;
    c.ekf.default_variance = default_variance;
    c.ekf.max_dt_s = max_gap_s;
    c.ekf.estimate_tilt = tilt == "estimate";
    c.ekf.tilt_sigma = tilt_sigma;
    c.ekf.estimate_gain = gain == "estimate";
    c.ekf.max_ok_sigma_m = max_ok_sigma_m;
    c.noise.kind = noise_model == "paper" ? vlp::NoiseModelKind::paper : vlp::NoiseModelKind::model_error;
    c.noise.default_model_error = model_error;
    return c;
  }
};

vlp::svc::Qos writer_qos(vlp::svc::Qos q, double max_blocking_ms) {
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE,
                       static_cast<dds_duration_t>(std::llround(max_blocking_ms * 1e6)));
  return q;
}

class TrackService {
 public:
  TrackService(vlp::svc::Service& svc, const TrackServiceConfig& cfg, vlp::RoomMap map)
      : svc_(svc),
        cfg_(cfg),
        map_(std::move(map)),
        tilt_estimated_(vlp::tracker_config_for(map_, cfg.tracker_config()).ekf.estimate_tilt),
        fix_writer_(svc.participant(), writer_qos(vlp::svc::fix_qos(), cfg.max_blocking_ms)),
        track_writer_(svc.participant(), writer_qos(vlp::svc::track_qos(), cfg.max_blocking_ms)),
        used_(new vlp_LedId[vlp_MAX_LEDS]),
        dropped_(new vlp_LedId[vlp_MAX_LEDS]),
        receivers_(cfg.rx.limits(cfg.max_frame_rate_hz), cfg.rx.filter(),
                   [this](const std::string& id, Table::Entry& e, const char* why) {
                     forget(id, receivers_.established(e), e.state && e.state->published, why);
                   }) {
    if (map_.leds.size() > vlp_MAX_LEDS)
      throw ConfigError(cfg.map_path, 0, "leds",
                        "more than " + std::to_string(vlp_MAX_LEDS) + " LEDs do not fit a Fix");
    for (const auto& led : map_.leds)
      if (led.id.size() >= sizeof(vlp_LedId))
        throw ConfigError(cfg.map_path, 0, "leds", "LED id '" + led.id + "' longer than " +
                                                       std::to_string(sizeof(vlp_LedId) - 1));
    const vlp::EkfConfig ekf = vlp::tracker_config_for(map_, cfg.tracker_config()).ekf;
    spdlog::info("map {}: {} LEDs; solver {}, accel noise {} m/s^2, noise model {}, tilt {}{}, gain {}, ok up to a "
                 "position sigma of {} m; receivers: {}",
                 cfg.map_path, map_.leds.size(), cfg.solver, cfg.accel_noise_mps2, cfg.noise_model,
                 tilt_estimated_ ? "estimate" : cfg.tilt,
                 tilt_estimated_ ? fmt::format(" (sigma {}{})", ekf.tilt_sigma,
                                               cfg.tilt == "estimate" ? "" : ", the map's model_tilt_error")
                                 : std::string(),
                 cfg.gain, cfg.max_ok_sigma_m, receivers_.filter().describe());
  }

  // Forgets receivers silent for receiver_expiry_s.
  void expire() { receivers_.expire(vlp::svc::monotonic_s()); }

  void on_noise(const vlp_NoiseEstimate& e) {
    const auto checked = vlp::svc::checked_id(vlp::svc::get_string(e.receiver_id), svc_.drops());
    if (!checked) return;
    const std::string& id = *checked;
    if (!e.ok) return;  // vlp-allan keeps its last good estimate published
    const std::string_view led_id = vlp::svc::get_string(e.led_id);
    const auto idx = map_.find(led_id);
    if (!idx)
      return svc_.drops().drop("unknown_noise_led", fmt::format("{}: noise estimate of LED {} not in the map",
                                                                id, vlp::svc::printable(led_id)));
    if (!vlp::usable_sigma(e.sigma))
      return svc_.drops().drop("bad_noise", fmt::format("{}/{}: sigma {}", id, led_id, e.sigma));
    Table::Entry* entry = receiver(id);
    if (!entry) return;
    Receiver* r = &*entry->state;
    if (!r->has_sigma[*idx]) spdlog::info("{}/{}: noise sigma {:.4g}, R from Allan variance", id, led_id, e.sigma);
    r->has_sigma[*idx] = true;
    r->tracker.set_noise_sigma(*idx, e.sigma);
  }

  // The latest heading of a receiver we track; the next frame turns the tilt by its
  // change. A heading never admits a receiver: only its frames do.
  void on_heading(const vlp_Heading& h) {
    auto& drops = svc_.drops();
    const auto checked = vlp::svc::checked_id(vlp::svc::get_string(h.receiver_id), drops);
    if (!checked) return;
    const std::string& id = *checked;
    if (!tilt_estimated_)
      return drops.drop("heading_unused",
                        fmt::format("{}: a heading, but the tilt is not estimated (--tilt estimate, or a map "
                                    "with model_tilt_error)", id));
    if (!std::isfinite(h.heading_rad))
      return drops.drop("bad_heading", fmt::format("{}: heading {} rad", id, h.heading_rad));
    if (!vlp::svc::within_clock_window(h.time_ns, vlp::svc::realtime_ns(), cfg_.rx.time_window_s))
      return drops.drop("bad_clock", fmt::format("{}: heading time_ns {} more than {} s from the host clock", id,
                                                 h.time_ns, cfg_.rx.time_window_s));
    Table::Entry* entry = receivers_.find(id);
    if (!entry || !entry->state)
      return drops.drop("heading_unknown_receiver", fmt::format("{}: a heading before its first frame", id));
    Receiver& r = *entry->state;
    if (h.time_ns < r.heading_ns)
      return drops.drop("heading_out_of_order",
                        fmt::format("{}: heading at {} ns after one at {} ns", id, h.time_ns, r.heading_ns));
    if (!std::isfinite(r.heading_rad)) spdlog::info("{}: carrier heading arrives, the tilt turns with it", id);
    r.heading_rad = h.heading_rad;
    r.heading_ns = h.time_ns;
  }

  void on_frame(const vlp_RssFrame& f) {
    auto& drops = svc_.drops();
    const auto checked = vlp::svc::checked_id(vlp::svc::get_string(f.receiver_id), drops);
    if (!checked) return;
    const std::string& id = *checked;
    const std::int64_t t_ns = f.window_end_time_ns;
    if (!vlp::svc::within_clock_window(t_ns, vlp::svc::realtime_ns(), cfg_.rx.time_window_s))
      return drops.drop("bad_clock", fmt::format("{}: window_end_time_ns {} more than {} s from the host clock",
                                                 id, t_ns, cfg_.rx.time_window_s));
    Table::Entry* entry = receiver(id);
    if (!entry) return;
    if (!entry->bucket.take(vlp::svc::monotonic_s()))
      return drops.drop("rate_limited", fmt::format("{}: more than {:.0f} frames/s", id, entry->bucket.rate()));
    Receiver* r = &*entry->state;
    const std::int64_t prev_ns = r->clock.last_ns();
    const vlp::svc::FrameClock::Step order = r->clock.advance(t_ns);
    switch (order.verdict) {
      case vlp::svc::FrameClock::Verdict::bad_time:
        return drops.drop("bad_time", fmt::format("{}: frame at {} ns after one at {} ns", id, t_ns, prev_ns));
      case vlp::svc::FrameClock::Verdict::too_early:  // not with min_step_ns 1; listed for -Wswitch
      case vlp::svc::FrameClock::Verdict::out_of_order:
        return drops.drop("out_of_order", fmt::format("{}: frame at {} ns after one at {} ns", id,
                                                      t_ns, prev_ns));
      case vlp::svc::FrameClock::Verdict::first:
        spdlog::debug("receiver {}: first frame", id);
        r->epoch_ns = t_ns;
        break;
      case vlp::svc::FrameClock::Verdict::restart:
        drops.drop("clock_step_back", fmt::format("{}: frames {:.3f} s back in time; the track restarts",
                                                  id, static_cast<double>(-order.step_ns) * 1e-9));
        r->tracker.restart();
        r->epoch_ns = t_ns;
        break;
      case vlp::svc::FrameClock::Verdict::forward:
        if (receivers_.good(*entry)) spdlog::info("receiver {}: established", id);
        break;
    }

    const auto n = static_cast<Eigen::Index>(map_.leds.size());
    Eigen::VectorXd rss = Eigen::VectorXd::Constant(n, kNaN);
    std::vector<bool> seen(map_.leds.size(), false);
    for (std::uint32_t i = 0; i < f.leds._length; ++i) {
      const vlp_LedRss& in = f.leds._buffer[i];
      const std::string_view led_id = vlp::svc::get_string(in.led_id);
      const auto idx = map_.find(led_id);
      if (!idx) {
        drops.drop("unknown_led", fmt::format("{}: LED '{}' not in the map", id, vlp::svc::printable(led_id)));
        continue;
      }
      if (seen[*idx]) {
        drops.drop("duplicate_led", fmt::format("{}: LED {} twice in one frame", id, led_id));
        continue;
      }
      seen[*idx] = true;
      if (!in.valid || !std::isfinite(in.rss)) {
        drops.drop("invalid_rss", fmt::format("{}: LED {} not demodulated", id, led_id));
        continue;
      }
      rss[static_cast<Eigen::Index>(*idx)] = in.rss;
    }
    // Seconds since the receiver's first frame (or clock restart): doubles keep ns resolution.
    std::int64_t since_epoch_ns = 0;
    if (!vlp::svc::checked_sub(t_ns, r->epoch_ns, since_epoch_ns))
      return drops.drop("bad_time", fmt::format("{}: frame at {} ns, track started at {} ns", id, t_ns, r->epoch_ns));
    const double t_s = static_cast<double>(since_epoch_ns) * 1e-9;
    if (std::isfinite(r->heading_rad)) {
      if (std::isfinite(r->turned_rad))
        r->tracker.turn(std::remainder(r->heading_rad - r->turned_rad, 2.0 * std::numbers::pi));
      r->turned_rad = r->heading_rad;
    }
    vlp::TrackerOutput out = r->tracker.step(t_s, rss);
    // A new id's outputs are held until its kQuietFrames-th good frame: a stream of fresh
    // ids (one frame each) then never reaches our writers and their readers, where every
    // instance costs memory for as long as it lives, and a real receiver loses nothing.
    if (!entry->configured && entry->good < kQuietFrames) {
      r->held.push_back({t_ns, std::move(out)});
      return;
    }
    for (auto& [held_ns, held] : r->held) emit(id, *r, held_ns, held);
    r->held.clear();
    emit(id, *r, t_ns, out);
  }

 private:
  struct Receiver {
    vlp::svc::FrameClock clock;
    std::int64_t epoch_ns = 0;  // tracker time origin
    vlp::Tracker tracker;
    std::vector<bool> has_sigma;  // per map LED: a NoiseEstimate arrived
    bool last_fix_ok = false;
    bool published = false;  // a Fix went out: the writers hold its instance
    std::vector<std::pair<std::int64_t, vlp::TrackerOutput>> held;  // of a new id, not yet published
    double heading_rad = kNaN;  // the carrier's latest (Heading), and its time
    std::int64_t heading_ns = std::numeric_limits<std::int64_t>::min();
    double turned_rad = kNaN;   // the heading the tracker's tilt was last turned to
  };

  void emit(const std::string& id, Receiver& r, std::int64_t t_ns, const vlp::TrackerOutput& out) {
    r.published = true;
    publish_fix(id, t_ns, out.fix);
    if (out.fix.ok() != r.last_fix_ok)
      spdlog::info("{}: fix {}{}{}", id, vlp::to_string(out.fix.status), out.fix.message.empty() ? "" : ": ",
                   out.fix.message);
    r.last_fix_ok = out.fix.ok();
    if (out.step.status == vlp::TrackStatus::reset && out.step.message != "initialised from the fix")
      spdlog::info("{}: {}", id, out.step.message);
    if (out.have_track) publish_track(id, t_ns, out);
  }

  using Table = vlp::svc::ReceiverTable<std::optional<Receiver>>;

  Table::Entry* receiver(const std::string& id) {
    Table::Entry* e = receivers_.admit(id, vlp::svc::monotonic_s(), svc_.drops());
    if (!e) return nullptr;  // refused (counted), or not in the allow-list
    if (!e->state)
      e->state.emplace(Receiver{vlp::svc::FrameClock{}, 0, vlp::Tracker(map_, cfg_.tracker_config()),
                                std::vector<bool>(map_.leds.size(), false), false, false, {}, kNaN,
                                std::numeric_limits<std::int64_t>::min(), kNaN});
    return e;
  }

  void forget(const std::string& id, bool established, bool published, const char* why) {
    spdlog::log(established ? spdlog::level::info : spdlog::level::debug, "receiver {}: {}, forgotten", id, why);
    if (!published) return;  // no instance of ours to end
    vlp_Fix fix{};
    vlp::svc::set_string(fix.receiver_id, id);
    fix_writer_.unregister(fix);
    vlp_TrackState track{};
    vlp::svc::set_string(track.receiver_id, id);
    track_writer_.unregister(track);
  }

  std::uint32_t fill_ids(vlp_LedId* out, const std::vector<std::size_t>& idx) const {
    std::uint32_t k = 0;
    for (const std::size_t i : idx) {
      if (k == vlp_MAX_LEDS || i >= map_.leds.size()) break;
      vlp::svc::set_string(out[k++], map_.leds[i].id);
    }
    return k;
  }

  void publish_fix(const std::string& id, std::int64_t source_ns, const vlp::Fix& fix) {
    vlp_Fix s{};
    vlp::svc::set_string(s.receiver_id, id);
    s.time_ns = vlp::svc::realtime_ns();
    s.source_time_ns = source_ns;
    s.x_m = fix.position_m.x();
    s.y_m = fix.position_m.y();
    s.z_m = fix.position_m.z();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) s.covariance[3 * i + j] = fix.covariance(i, j);
    s.hdop = fix.hdop;
    s.iterations = static_cast<std::uint32_t>(std::max(0, fix.iterations));
    s.chi2 = fix.chi2;
    vlp::svc::set_string(s.status, vlp::to_string(fix.status));
    vlp::svc::set_string(s.message, fix.message);
    s.leds_used._buffer = used_.get();
    s.leds_used._length = s.leds_used._maximum = fill_ids(used_.get(), fix.used);
    s.leds_dropped._buffer = dropped_.get();
    s.leds_dropped._length = s.leds_dropped._maximum = fill_ids(dropped_.get(), fix.dropped);
    if (!fix_writer_.write(s))
      svc_.drops().drop("fix_write_timeout", fmt::format("{}: a reliable reader is too slow", id));
  }

  void publish_track(const std::string& id, std::int64_t source_ns, const vlp::TrackerOutput& out) {
    vlp_TrackState s{};
    vlp::svc::set_string(s.receiver_id, id);
    s.time_ns = vlp::svc::realtime_ns();
    s.source_time_ns = source_ns;
    s.x_m = out.position_m.x();
    s.y_m = out.position_m.y();
    s.vx_mps = out.velocity_mps.x();
    s.vy_mps = out.velocity_mps.y();
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) s.covariance[4 * i + j] = out.covariance(i, j);
    s.leds_used = static_cast<std::uint32_t>(std::max(0, out.step.leds_used));
    s.leds_gated = static_cast<std::uint32_t>(std::max(0, out.step.leds_gated));
    vlp::svc::set_string(s.status, vlp::to_string(out.step.status));
    vlp::svc::set_string(s.message, out.step.message);
    if (!track_writer_.write(s))
      svc_.drops().drop("track_write_timeout", fmt::format("{}: a reliable reader is too slow", id));
  }

  vlp::svc::Service& svc_;
  const TrackServiceConfig& cfg_;
  vlp::RoomMap map_;
  const bool tilt_estimated_;  // tilt = estimate, or the map gives model_tilt_error (tracker_config_for)
  vlp::svc::Writer<vlp_Fix> fix_writer_;
  vlp::svc::Writer<vlp_TrackState> track_writer_;
  std::unique_ptr<vlp_LedId[]> used_;
  std::unique_ptr<vlp_LedId[]> dropped_;
  Table receivers_;
};

}  // namespace

int main(int argc, char** argv) {
  return vlp::svc::run_main(argc, argv, [](int ac, char** av) {
    vlp::svc::Service svc("vlp-track", "Positions (ALSQ) and tracks (EKF) receivers from RSS frames");
    TrackServiceConfig cfg;
    auto& o = svc.options();
    o.add("map", cfg.map_path, "room map TOML (LED ids, positions, orders, gains)");
    vlp::svc::add_receiver_options(o, cfg.rx, "track");
    o.add("max_frame_rate_hz", cfg.max_frame_rate_hz, "RSS frames/s accepted per receiver");
    o.add("solver", cfg.solver, "alsq (Eqs. 19-21) or lm (Levenberg-Marquardt)");
    o.add("accel_noise", cfg.accel_noise_mps2, "EKF white-acceleration noise sqrt(q), m/s^2");
    o.add("default_variance", cfg.default_variance, "C_R of Eq. 15 until noise estimates arrive");
    o.add("max_gap_s", cfg.max_gap_s, "a longer gap between frames restarts the EKF");
    o.add("noise_model", cfg.noise_model, "R: model_error (Allan sigma^2 + (e P)^2) or paper (Eq. 22)");
    o.add("model_error", cfg.model_error, "relative model error e of LEDs the map gives none (negative: estimated online)");
    o.add("tilt", cfg.tilt, "receiver tilt: map (the map's roll/pitch, or level) or estimate");
    o.add("tilt_sigma", cfg.tilt_sigma, "with tilt estimate: sigma of the receiver's tilt, slope of its normal");
    o.add("gain", cfg.gain, "fixed, or estimate a gain common to all LEDs with the track");
    o.add("max_ok_sigma_m", cfg.max_ok_sigma_m, "a track is ok only while its position sigma is at most this, m");
    o.add("max_blocking_ms", cfg.max_blocking_ms, "longest a slow reliable reader may block a write");
    svc.parse(ac, av);
    svc.validate(cfg);
    TrackService track(svc, cfg, vlp::parse_map(vlp::svc::read_config_file(cfg.map_path), cfg.map_path));
    svc.on_tick([&] { track.expire(); });
    svc.subscribe<vlp_NoiseEstimate>(
        [&](const vlp_NoiseEstimate& e, const dds_sample_info_t&) { track.on_noise(e); });
    // A heading taken after the frame it preceded turns the tilt at the next frame.
    svc.subscribe<vlp_Heading>([&](const vlp_Heading& h, const dds_sample_info_t&) { track.on_heading(h); });
    svc.subscribe<vlp_RssFrame>(
        [&](const vlp_RssFrame& f, const dds_sample_info_t&) { track.on_frame(f); });
    return svc.run();
  });
}
