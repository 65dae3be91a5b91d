// vlp monitor: watches the pipeline's outputs for every receiver (truth, fix, track,
// noise, status) and shows, once a second, each receiver's tracked position, its error
// to the simulator's truth, the HDOP of its last fix, fix and track rates, the per-LED
// noise sigma of vlp-allan (on the row's next line) and the serial frames vlp-acquire lost,
// marked STALE after --stale-s without a fix and DISCONNECTED when vlp-acquire reports the
// receiver's link down (monitor_view.hpp: rows fit 80 columns, ids are shown printable
// only). At the end (--seconds
// or SIGINT/SIGTERM) it prints a summary; with --json the summary is one JSON object on
// the last line.
//
// Error: the track position (and, apart, the fix position) minus the truth interpolated (linearly, between truth
// samples at most 0.5 s apart) at the track's source_time_ns, the host time of the last
// ADC sample of the RSS window the track used. Latency: the track's arrival here
// (CLOCK_REALTIME) minus that source_time_ns, i.e. acquire -> demod -> track -> here.
// Both statistics skip each receiver's first --warmup-s seconds of tracks (counted from
// its first track's arrival): the EKF starts from a C_R-weighted fix before vlp-allan's
// estimates arrive, and DDS discovery can deliver a backlog at match time.
//
// Any peer can publish under ids it invents (issue 9): the receivers are a ReceiverTable
// (vlp/svc/receivers.hpp) like the services', at most --max-receivers besides the ones
// --receiver names, forgotten after --expiry-s of silence, new ids admitted at a limited
// rate and displacing only receivers on probation (fewer than 25 frames with an ok fix or
// track; the fewest first). The summary counts what was refused and removed, and keeps
// the row of an established receiver that expired (as many as --max-receivers), so a
// run's honest receivers stay in it.
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "command.hpp"
#include "monitor_view.hpp"
#include "vlp/svc/dds.hpp"
#include "vlp/svc/receivers.hpp"
#include "quantile_sketch.hpp"

namespace {

using nlohmann::json;
using vlp::svc::get_string;

struct MonitorOptions {
  double seconds = 0.0;  // 0: until SIGINT/SIGTERM
  double warmup_s = 3.0;
  double stale_s = 1.0;
  bool json = false;
  std::string live = "auto";  // auto: when stdout is a terminal
  int domain = -1;
  std::vector<std::string> receivers;  // allow-list (IdFilter); empty: all
  std::size_t max_receivers = 64;
  double expiry_s = 300.0;
};

double monotonic_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// Arrivals over the scored period: n arrivals span n - 1 intervals.
struct RateCounter {
  std::size_t n = 0;
  std::int64_t first_ns = 0, last_ns = 0;
  void add(std::int64_t t_ns) {
    if (n++ == 0) first_ns = t_ns;
    last_ns = t_ns;
  }
  double hz() const {
    const double span_s = static_cast<double>(last_ns - first_ns) * 1e-9;
    return n >= 2 && span_s > 0 ? static_cast<double>(n - 1) / span_s : std::nan("");
  }
};

struct TruthSample {
  std::int64_t t_ns;
  double x, y;
};

struct Receiver {
  std::deque<TruthSample> truth;  // ascending time
  struct Pending {
    std::int64_t source_ns;
    double x, y;
    bool scored;  // past the warm-up
    bool is_fix;  // a static fix, scored apart from the tracks
  };
  std::deque<Pending> pending;  // tracks and fixes newer than the newest truth

  std::size_t fixes = 0, fixes_ok = 0, tracks = 0, tracks_ok = 0;
  std::int64_t first_track_arrival_ns = 0, first_fix_arrival_ns = 0;
  std::optional<std::int64_t> last_fix_arrival_ns;
  RateCounter scored_tracks, scored_fixes;  // arrivals past the warm-up
  double last_hdop = std::nan(""), last_x = std::nan(""), last_y = std::nan("");
  double last_error = std::nan("");
  std::string last_track_status, last_fix_status;
  // Errors and latencies in constant memory (the monitor runs as long as the pipeline).
  vlp::tool::StreamStats errors, fix_errors, latencies_ms;
  double last_latency_ms = std::nan("");
  // Arrivals within the last second, for the live rates.
  std::deque<std::int64_t> recent_fixes, recent_tracks;
  std::map<std::string, double> sigma;  // LED id -> per-sample sigma (ok estimates only)
  double rss_rate_hz = std::nan("");
  bool have_status = false, connected = false;
  std::uint64_t frames_ok = 0, frames_lost = 0, crc_errors = 0, reopen_count = 0;

  // Truth at t_ns, or nothing when t_ns is not bracketed by samples at most 0.5 s apart.
  std::optional<std::pair<double, double>> truth_at(std::int64_t t_ns) const {
    const auto it = std::lower_bound(truth.begin(), truth.end(), t_ns,
                                     [](const TruthSample& s, std::int64_t t) { return s.t_ns < t; });
    if (it == truth.end() || it == truth.begin()) {
      if (it != truth.end() && it->t_ns == t_ns) return std::pair{it->x, it->y};
      return std::nullopt;
    }
    const TruthSample& b = *it;
    const TruthSample& a = *(it - 1);
    if (b.t_ns - a.t_ns > 500'000'000) return std::nullopt;
    const double w = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    return std::pair{a.x + w * (b.x - a.x), a.y + w * (b.y - a.y)};
  }

  void add_pending(const Pending& p) {
    pending.push_back(p);
    // Truth comes within milliseconds of the outputs it scores: outputs 5 s older than the
    // newest are never scored (no truth for this receiver, as for a real one) and go. In
    // double: any peer can publish a time near the ends of int64.
    while (pending.size() > 2000 ||
           static_cast<double>(p.source_ns) - static_cast<double>(pending.front().source_ns) > 5e9)
      pending.pop_front();
    score_pending();
  }

  void score_pending() {
    while (!pending.empty()) {
      const Pending& p = pending.front();
      if (truth.empty() || truth.back().t_ns < p.source_ns) break;
      if (const auto xy = truth_at(p.source_ns)) {
        const double e = std::hypot(p.x - xy->first, p.y - xy->second);
        if (p.is_fix) {
          if (p.scored) fix_errors.add(e);
        } else {
          last_error = e;
          if (p.scored) errors.add(e);
        }
      }
      pending.pop_front();
    }
  }
};

void trim(std::deque<std::int64_t>& q, std::int64_t now_ns) {
  while (!q.empty() && q.front() < now_ns - 1'000'000'000) q.pop_front();
}

class Monitor {
 public:
  explicit Monitor(const MonitorOptions& o)
      : o_(o), receivers_(limits(o), vlp::svc::IdFilter(o.receivers), [this](const std::string& id, Entry& e, const char* why) {
          removed(id, e, why);
        }) {}

  // Forgets the receivers silent for --expiry-s.
  void expire() { receivers_.expire(monotonic_s()); }

  void on_truth(const vlp_Truth& s) {
    Entry* e = rx(s.receiver_id);
    if (!e) return;
    Receiver& r = e->state;
    const TruthSample t{s.time_ns, s.x_m, s.y_m};
    // Best-effort samples may come out of order: insert in place.
    const auto it = std::upper_bound(r.truth.begin(), r.truth.end(), t.t_ns,
                                     [](std::int64_t v, const TruthSample& a) { return v < a.t_ns; });
    r.truth.insert(it, t);
    while (r.truth.size() > 2 && r.truth.front().t_ns < r.truth.back().t_ns - 30'000'000'000)
      r.truth.pop_front();
    r.score_pending();
  }

  void on_fix(const vlp_Fix& s, std::int64_t now_ns) {
    Entry* e = rx(s.receiver_id);
    if (!e) return;
    Receiver& r = e->state;
    ++r.fixes;
    r.last_fix_status = get_string(s.status);
    const bool ok = r.last_fix_status == "ok" || r.last_fix_status == "outliers_dropped";
    if (ok) {
      ++r.fixes_ok;
      receivers_.good(*e, s.source_time_ns);  // a frame's fix and track: one good frame
    }
    if (std::isfinite(s.hdop)) r.last_hdop = s.hdop;
    if (r.first_fix_arrival_ns == 0) r.first_fix_arrival_ns = now_ns;
    r.last_fix_arrival_ns = now_ns;
    const bool scored = now_ns - r.first_fix_arrival_ns >= warmup_ns();
    if (scored) r.scored_fixes.add(now_ns);
    r.recent_fixes.push_back(now_ns);
    trim(r.recent_fixes, now_ns);  // also without the live table, which trims it too
    // Errors of every position, ambiguous ones too (leaving them out would flatter).
    const bool positioned = ok || r.last_fix_status == "ambiguous";
    if (positioned && std::isfinite(s.x_m) && std::isfinite(s.y_m))
      r.add_pending({s.source_time_ns, s.x_m, s.y_m, scored, true});
  }

  void on_track(const vlp_TrackState& s, std::int64_t now_ns) {
    Entry* e = rx(s.receiver_id);
    if (!e) return;
    Receiver& r = e->state;
    ++r.tracks;
    r.last_track_status = get_string(s.status);
    if (r.last_track_status == "ok") {
      ++r.tracks_ok;
      receivers_.good(*e, s.source_time_ns);  // a frame's fix and track: one good frame
    }
    r.last_x = s.x_m;
    r.last_y = s.y_m;
    if (r.first_track_arrival_ns == 0) r.first_track_arrival_ns = now_ns;
    const bool scored = now_ns - r.first_track_arrival_ns >= warmup_ns();
    if (scored) {
      r.scored_tracks.add(now_ns);
      r.last_latency_ms = (static_cast<double>(now_ns) - static_cast<double>(s.source_time_ns)) * 1e-6;
      r.latencies_ms.add(r.last_latency_ms);
    }
    r.recent_tracks.push_back(now_ns);
    trim(r.recent_tracks, now_ns);
    if (std::isfinite(s.x_m) && std::isfinite(s.y_m))
      r.add_pending({s.source_time_ns, s.x_m, s.y_m, scored, false});
  }

  void on_noise(const vlp_NoiseEstimate& s) {
    Entry* e = rx(s.receiver_id);
    if (!e) return;
    Receiver& r = e->state;
    if (s.ok && std::isfinite(s.sigma)) r.sigma[vlp::svc::printable(get_string(s.led_id), vlp::svc::kMaxIdLength)] = s.sigma;
    if (std::isfinite(s.rate_hz)) r.rss_rate_hz = s.rate_hz;
  }

  void on_status(const vlp_AcquireStatus& s) {
    Entry* e = rx(s.receiver_id);
    if (!e) return;
    Receiver& r = e->state;
    r.have_status = true;
    r.connected = s.connected;
    r.frames_ok = s.frames_ok;
    r.frames_lost = s.lost_frames;
    r.crc_errors = s.crc_errors;
    r.reopen_count = s.reopen_count;
  }

  // The live table, for a terminal (redrawn in place) or a log (appended).
  void show(double elapsed_s, bool redraw, std::int64_t now_ns) {
    namespace mv = vlp::tool::monitor;
    std::string out;
    if (redraw) out += "\033[H\033[2J";
    char line[128];
    std::snprintf(line, sizeof line, "vlp monitor  %.0f s%s  %zu receiver(s)\n", elapsed_s,
                  o_.seconds > 0 ? (" of " + fmt(o_.seconds, "%.0f")).c_str() : "",
                  receivers_.size());
    out += line;
    out += mv::header();
    receivers_.for_each([&](const std::string& id, Entry& e) {
      Receiver& r = e.state;
      trim(r.recent_fixes, now_ns);
      trim(r.recent_tracks, now_ns);
      mv::Row row;
      row.id = id;
      row.x_m = r.last_x;
      row.y_m = r.last_y;
      row.error_m = r.last_error;
      row.hdop = r.last_hdop;
      row.latency_ms = r.last_latency_ms;
      row.fixes_per_s = r.recent_fixes.size();
      row.tracks_per_s = r.recent_tracks.size();
      if (r.have_status) row.frames_lost = r.frames_lost;
      row.mark = mark(r, now_ns);
      row.sigma = r.sigma;
      out += mv::format_row(row);
    });
    std::fputs(out.c_str(), stdout);
    std::fflush(stdout);
  }

  vlp::tool::monitor::Mark mark(const Receiver& r, std::int64_t now_ns) const {
    return vlp::tool::monitor::mark(r.have_status, r.connected, r.last_fix_arrival_ns, now_ns, o_.stale_s);
  }

  // The summary of one receiver.
  json row(const Receiver& r, std::int64_t now_ns) const {
    json sigma = json::object();
    for (const auto& [led, v] : r.sigma) sigma[led] = v;
    return {{"fixes", r.fixes},
            {"fixes_ok", r.fixes_ok},
            {"tracks", r.tracks},
            {"tracks_ok", r.tracks_ok},
            {"scored_tracks", r.scored_tracks.n},
            {"errors_scored", r.errors.count()},
            {"track_rate_hz", num(r.scored_tracks.hz())},
            {"fix_rate_hz", num(r.scored_fixes.hz())},
            {"rss_rate_hz", num(r.rss_rate_hz)},
            {"mean_error_m", num(r.errors.mean())},
            {"p95_error_m", num(r.errors.quantile(0.95))},
            {"fix_mean_error_m", num(r.fix_errors.mean())},
            {"fix_p95_error_m", num(r.fix_errors.quantile(0.95))},
            {"max_error_m", num(r.errors.max())},
            {"latency_ms_p50", num(r.latencies_ms.quantile(0.5))},
            {"latency_ms_p99", num(r.latencies_ms.quantile(0.99))},
            {"last_x_m", num(r.last_x)},
            {"last_y_m", num(r.last_y)},
            {"last_hdop", num(r.last_hdop)},
            {"last_track_status", r.last_track_status},
            {"last_fix_status", r.last_fix_status},
            {"noise_sigma", sigma},
            {"connected", r.connected},
            {"mark", vlp::tool::monitor::to_string(mark(r, now_ns))},
            {"frames_ok", r.frames_ok},
            {"frames_lost", r.frames_lost},
            {"crc_errors", r.crc_errors},
            {"reopen_count", r.reopen_count},
            {"expired", false}};
  }

  json summary(double elapsed_s) const {
    const std::int64_t now_ns = realtime_ns();
    json per = json::object();
    vlp::tool::StreamStats errors, latencies;
    std::size_t fixes = 0, tracks = 0;
    std::uint64_t lost = 0;
    const auto add = [&](const Receiver& r) {
      errors.merge(r.errors);
      latencies.merge(r.latencies_ms);
      fixes += r.fixes;
      tracks += r.tracks;
      lost += r.frames_lost;
    };
    // An expired receiver that came back is shown as it is now; its totals still count.
    for (const auto& [id, g] : gone_) {
      add(g.stats);
      per[id] = g.row;
    }
    receivers_.for_each([&](const std::string& id, const Entry& e) {
      add(e.state);
      per[id] = row(e.state, now_ns);
    });
    return {{"seconds", elapsed_s},
            {"warmup_s", o_.warmup_s},
            {"receivers", per.size()},
            {"fixes", fixes},
            {"tracks", tracks},
            {"errors_scored", errors.count()},
            {"mean_error_m", num(errors.mean())},
            {"p95_error_m", num(errors.quantile(0.95))},
            {"latency_ms_p50", num(latencies.quantile(0.5))},
            {"latency_ms_p99", num(latencies.quantile(0.99))},
            {"latency_ms_max", num(latencies.max())},
            {"frames_lost", lost},
            {"admission", {{"max_receivers", o_.max_receivers},
                           {"expiry_s", o_.expiry_s},
                           {"allowed", receivers_.filter().describe()},
                           {"new_id_limited", refused_busy_},
                           {"too_many_receivers", refused_full_},
                           {"not_allowed", refused_filter_},
                           {"displaced", displaced_},
                           {"expired", expired_}}},
            {"per_receiver", per}};
  }

  void print_summary(const json& s) const {
    std::printf("summary after %.1f s (errors and latency skip each receiver's first %.1f s):\n",
                s["seconds"].get<double>(), o_.warmup_s);
    for (const auto& [id, r] : s["per_receiver"].items()) {
      std::printf(
          "  %-10s fixes %zu (ok %zu)  tracks %zu  track rate %s Hz  track error mean %s m p95 %s m  "
          "fix error mean %s m  latency p50 %s ms p99 %s ms  frames lost %llu\n",
          vlp::tool::monitor::printable(id, 64).c_str(), r["fixes"].get<std::size_t>(), r["fixes_ok"].get<std::size_t>(),
          r["tracks"].get<std::size_t>(), jfmt(r["track_rate_hz"], "%.2f").c_str(),
          jfmt(r["mean_error_m"], "%.3f").c_str(), jfmt(r["p95_error_m"], "%.3f").c_str(),
          jfmt(r["fix_mean_error_m"], "%.3f").c_str(),
          jfmt(r["latency_ms_p50"], "%.2f").c_str(), jfmt(r["latency_ms_p99"], "%.2f").c_str(),
          static_cast<unsigned long long>(r["frames_lost"].get<std::uint64_t>()));
    }
    std::printf("  all        fixes %zu  tracks %zu  error mean %s m p95 %s m  latency p50 %s ms "
                "p99 %s ms  frames lost %llu\n",
                s["fixes"].get<std::size_t>(), s["tracks"].get<std::size_t>(),
                jfmt(s["mean_error_m"], "%.3f").c_str(), jfmt(s["p95_error_m"], "%.3f").c_str(),
                jfmt(s["latency_ms_p50"], "%.2f").c_str(), jfmt(s["latency_ms_p99"], "%.2f").c_str(),
                static_cast<unsigned long long>(s["frames_lost"].get<std::uint64_t>()));
    std::fflush(stdout);
  }

 private:
  std::int64_t warmup_ns() const { return static_cast<std::int64_t>(o_.warmup_s * 1e9); }
  static std::string fmt(double v, const char* f) {
    if (!std::isfinite(v)) return "-";
    char b[32];
    std::snprintf(b, sizeof b, f, v);
    return b;
  }
  static std::string jfmt(const json& v, const char* f) {
    return v.is_number() ? fmt(v.get<double>(), f) : "-";
  }
  using Table = vlp::svc::ReceiverTable<Receiver>;
  using Entry = Table::Entry;

  static vlp::svc::ReceiverLimits limits(const MonitorOptions& o) {
    vlp::svc::ReceiverLimits l;
    l.max_receivers = o.max_receivers;
    l.expiry_s = o.expiry_s;
    l.probation_frames = 25;  // frames, each an ok fix and track (2.5 s at 10 Hz)
    return l;
  }

  template <std::size_t N>
  Entry* rx(const char (&id)[N]) {
    // Ids are whatever a peer sent: printable ASCII from here on (valid UTF-8 in the JSON,
    // no control characters or escape sequences in the table).
    Table::Refusal why{};
    Entry* e = receivers_.admit(vlp::svc::printable(get_string(id), vlp::svc::kMaxIdLength), monotonic_s(), &why);
    refused_busy_ += why == Table::Refusal::busy;
    refused_full_ += why == Table::Refusal::full;
    refused_filter_ += why == Table::Refusal::not_allowed;
    return e;
  }

  // An established receiver that expires keeps its row (and its totals), at most
  // max_receivers of them, the oldest going first.
  void removed(const std::string& id, Entry& e, const char* why) {
    if (std::string_view(why) != "expired") {
      ++displaced_;
      return;
    }
    ++expired_;
    if (!receivers_.established(e)) return;
    Receiver stats;  // the totals only, not the samples behind the statistics
    stats.fixes = e.state.fixes;
    stats.tracks = e.state.tracks;
    stats.frames_lost = e.state.frames_lost;
    stats.errors = e.state.errors;
    stats.latencies_ms = e.state.latencies_ms;
    json r = row(e.state, realtime_ns());
    r["expired"] = true;
    if (gone_.erase(id) == 0 && gone_.size() >= o_.max_receivers) {
      gone_.erase(gone_order_.front());
      gone_order_.pop_front();
    }
    std::erase(gone_order_, id);
    gone_order_.push_back(id);
    gone_.emplace(id, Gone{std::move(r), std::move(stats)});
  }

  struct Gone {
    json row;
    Receiver stats;
  };

  const MonitorOptions& o_;
  Table receivers_;
  std::map<std::string, Gone> gone_;
  std::deque<std::string> gone_order_;  // of gone_, oldest first
  std::uint64_t refused_busy_ = 0, refused_full_ = 0, refused_filter_ = 0, displaced_ = 0, expired_ = 0;
};

// A reader and its condition on the wait set. Renewed, with a new condition, when it
// has taken samples of kReaderInstanceBudget instances (dds.hpp): a peer's fresh ids
// never unregistered would otherwise grow its cache without bound, as in the services.
template <class T>
class Watched {
 public:
  Watched(vlp::svc::Participant& p, vlp::svc::WaitSet& ws, dds_attach_t tag) : reader_(p), ws_(ws), tag_(tag) {
    attach();
  }
  template <class F>
  void take(F f) {
    reader_.take_each(f);
    if (!reader_.renewal_due()) return;
    ws_.detach(cond_->get());
    cond_.reset();
    reader_.renew();
    attach();
  }
  std::uint64_t renewals() const { return reader_.renewals(); }

 private:
  void attach() {
    cond_.emplace(reader_.get());
    ws_.attach(cond_->get(), tag_);
  }
  vlp::svc::Reader<T> reader_;
  vlp::svc::WaitSet& ws_;
  dds_attach_t tag_;
  std::optional<vlp::svc::ReadCondition> cond_;
};

int run(const MonitorOptions& o) {
  using namespace vlp::svc;
  // Blocked before DDS starts its threads (they inherit the mask), taken below.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  const bool live = o.live == "always" || (o.live == "auto" && isatty(STDOUT_FILENO));
  const bool redraw = live && isatty(STDOUT_FILENO);
  Participant p(o.domain < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(o.domain));
  WaitSet ws(p);
  Watched<vlp_Truth> truth(p, ws, 0);
  Watched<vlp_Fix> fix(p, ws, 1);
  Watched<vlp_TrackState> track(p, ws, 2);
  Watched<vlp_NoiseEstimate> noise(p, ws, 3);
  Watched<vlp_AcquireStatus> status(p, ws, 4);

  Monitor m(o);
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  auto next_show = start + std::chrono::seconds(1);
  auto next_expiry = start + std::chrono::seconds(1);
  const auto elapsed_s = [&] { return std::chrono::duration<double>(clock::now() - start).count(); };
  for (;;) {
    const timespec zero{0, 0};
    if (sigtimedwait(&stop_signals, nullptr, &zero) > 0) break;
    if (o.seconds > 0 && elapsed_s() >= o.seconds) break;
    // Short waits: signals are polled, and the display keeps its one-second beat.
    ws.wait(std::chrono::milliseconds(100));
    // Truth first: a track is scored against truth that arrived before it.
    truth.take([&](const vlp_Truth& s, const dds_sample_info_t&) { m.on_truth(s); });
    status.take([&](const vlp_AcquireStatus& s, const dds_sample_info_t&) { m.on_status(s); });
    noise.take([&](const vlp_NoiseEstimate& s, const dds_sample_info_t&) { m.on_noise(s); });
    fix.take([&](const vlp_Fix& s, const dds_sample_info_t&) { m.on_fix(s, realtime_ns()); });
    track.take(
        [&](const vlp_TrackState& s, const dds_sample_info_t&) { m.on_track(s, realtime_ns()); });
    if (clock::now() >= next_expiry) {
      m.expire();
      next_expiry += std::chrono::seconds(1);
    }
    if (live && clock::now() >= next_show) {
      m.show(elapsed_s(), redraw, realtime_ns());
      next_show += std::chrono::seconds(1);
    }
  }
  json s = m.summary(elapsed_s());
  s["admission"]["reader_renewals"] =
      truth.renewals() + fix.renewals() + track.renewals() + noise.renewals() + status.renewals();
  m.print_summary(s);
  // Ids are not checked for UTF-8 on the wire: invalid bytes become U+FFFD.
  if (o.json) std::cout << s.dump(-1, ' ', false, json::error_handler_t::replace) << '\n' << std::flush;
  return 0;
}

const vlp::tool::Registrar reg{
    "monitor",
    "live per-receiver position, error to truth, rates, noise and losses; summary at the end "
    "(DDS; honours $CYCLONEDDS_URI)",
    [](CLI::App& app) -> vlp::tool::Runner {
      auto o = std::make_shared<MonitorOptions>();
      app.add_option("--seconds", o->seconds, "stop after this many seconds (0: at SIGINT/SIGTERM)")
          ->check(CLI::NonNegativeNumber)
          ->capture_default_str();
      app.add_option("--warmup-s", o->warmup_s,
                     "per receiver, tracks of the first seconds are not scored (error, latency)")
          ->check(CLI::NonNegativeNumber)
          ->capture_default_str();
      app.add_option("--stale-s", o->stale_s, "a receiver without a fix this long is marked STALE")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
      app.add_flag("--json", o->json, "end with the summary as one JSON object on the last line");
      app.add_option("--live", o->live, "live table every second: auto (on a terminal), always, never")
          ->check(CLI::IsMember({"auto", "always", "never"}))
          ->capture_default_str();
      app.add_option("--domain", o->domain, "DDS domain id; -1: the one of $CYCLONEDDS_URI")
          ->capture_default_str();
      app.add_option("--receiver", o->receivers,
                     "watch only these receivers: exact ids (always admitted) or fnmatch patterns "
                     "(repeatable; default all)");
      app.add_option("--max-receivers", o->max_receivers,
                     "receivers watched at most besides the --receiver ids (a new id displaces only "
                     "one with fewer than 25 good frames; bounds memory)")
          ->check(CLI::Range(std::size_t{1}, std::size_t{100000}))
          ->capture_default_str();
      app.add_option("--expiry-s", o->expiry_s,
                     "a receiver silent this long is forgotten (its summary row is kept if it was established)")
          ->check(CLI::PositiveNumber)
          ->capture_default_str();
      return [o]() { return run(*o); };
    }};

}  // namespace
