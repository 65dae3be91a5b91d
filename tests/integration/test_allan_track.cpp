// vlp-allan and vlp-track end to end over DDS on loopback (domains 60-65): the RssFrames
// of a static simulated receiver (paper darkroom, unequal white noise per LED) go to
// both services; the noise estimates are checked against the simulator's sigma, the
// fixes and track against the CRLB and the same frames solved here. Then: kill -9 and
// restart of each service, corrupt state files, garbage input, systemd notification and
// a clean SIGTERM stop.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "process.hpp"
#include "rss_frame.hpp"
#include "vlp/alsq.hpp"
#include "vlp/crlb.hpp"
#include "vlp/map.hpp"
#include "vlp/sim.hpp"
#include "vlp/svc/dds.hpp"
#include "vlp/svc/service.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using vlp::svc::get_string;
using vlp::svc::realtime_ns;
using vlp::svc::set_string;
using vlp::testing::Process;

const std::string kReceiver = "rx-test";
constexpr double kRateHz = 10.0;
constexpr auto kPeriodNs = static_cast<std::int64_t>(1e9 / kRateHz);
// Per-LED white sigma (RSS units), unequal so that R = diag(sigma^2) matters.
const std::vector<double> kSigma = {0.0020, 0.0040, 0.0030, 0.0050, 0.0025};
const Eigen::Vector2d kXy(3.2, 1.7);

std::string bin(const std::string& name) { return std::string(VLP_BIN_DIR) + "/" + name; }
std::string map_path() { return std::string(VLP_SOURCE_DIR) + "/deploy/maps/paper-darkroom.toml"; }

bool exited_cleanly(const std::optional<int>& st) {
  return st && WIFEXITED(*st) && WEXITSTATUS(*st) == 0;
}

// A scratch directory per test, removed afterwards.
class TempDir {
 public:
  explicit TempDir(const std::string& tag)
      : path_(fs::temp_directory_path() / ("vlp-allan-track-" + tag + "-" + std::to_string(::getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

// The rigs publish frames up to 10x faster than real time (the frames' times are 0.1 s
// apart whatever the pace): above the services' default per-receiver rate limits.
std::unique_ptr<Process> start_allan(int domain, const TempDir& dir, const std::string& log,
                                     std::vector<std::string> env = {}) {
  return std::make_unique<Process>(
      std::vector<std::string>{bin("vlp-allan"), "--domain", std::to_string(domain), "--state-dir",
                               dir / "state", "--rate-limit-factor", "20"},
      env, dir / log);
}

std::unique_ptr<Process> start_track(int domain, const TempDir& dir, const std::string& log,
                                     std::vector<std::string> env = {}) {
  return std::make_unique<Process>(
      std::vector<std::string>{bin("vlp-track"), "--domain", std::to_string(domain), "--map",
                               map_path(), "--max-frame-rate-hz", "200"},
      env, dir / log);
}

// SIGTERM must end the service with exit code 0.
void stop(Process& p, const char* name) {
  p.signal(SIGTERM);
  const auto st = p.wait(10s);
  EXPECT_TRUE(exited_cleanly(st)) << name << " did not exit 0 after SIGTERM:\n" << p.log();
}

template <class E>
bool wait_matched(const E& e, std::uint32_t want, std::chrono::milliseconds timeout) {
  const auto end = Clock::now() + timeout;
  while (e.matched() < want) {
    if (Clock::now() > end) return false;
    std::this_thread::sleep_for(10ms);
  }
  return true;
}

// The simulated receiver, a frame publisher and collectors of everything the services say.
class Rig {
 public:
  explicit Rig(int domain)
      : map_(vlp::paper_darkroom()),
        sim_(map_, noise(), 7),
        placement_(sim_.place(kXy)),
        truth_sigma_(sim_.white_sigma(placement_)),
        p_(static_cast<dds_domainid_t>(domain)),
        rss_out_(p_),
        noise_in_(p_),
        fix_in_(p_),
        track_in_(p_),
        ws_(p_),
        c1_(noise_in_.get()),
        c2_(fix_in_.get()),
        c3_(track_in_.get()),
        leds_(map_.leds.size() + 1),
        t0_(realtime_ns()) {
    ws_.attach(c1_.get(), 1);
    ws_.attach(c2_.get(), 2);
    ws_.attach(c3_.get(), 3);
  }

  static vlp::RssNoiseConfig noise() {
    vlp::RssNoiseConfig n;
    n.led_sigma = kSigma;
    return n;
  }
  const vlp::RoomMap& map() const { return map_; }
  const Eigen::VectorXd& truth_sigma() const { return truth_sigma_; }
  Eigen::Vector2d truth_xy() const { return placement_.position_m.head<2>(); }
  double crlb_rmse() const {
    return vlp::crlb(map_, noise().white_model(map_.leds.size()), placement_.position_m,
                     placement_.normal)
        .rmse_m;
  }
  vlp::svc::Writer<vlp_RssFrame>& rss_out() { return rss_out_; }
  vlp::svc::Reader<vlp_Fix>& fix_in() { return fix_in_; }

  // Publishes frames k0 .. k0 + n - 1 at pace_hz wall-clock frames per second (their
  // timestamps are 1 / kRateHz apart whatever the pace), taking in what arrives
  // meanwhile. With garbage: every 10th frame one LED not demodulated (valid false or
  // NaN), every 15th an LED the map does not know, every 20th an old frame repeated (out
  // of order) and a frame without a receiver id.
  void publish(int n, double pace_hz, bool garbage = false) {
    const auto pace = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / pace_hz));
    auto next = Clock::now();
    for (int j = 0; j < n; ++j, ++k_) {
      const std::int64_t t_ns = t0_ + k_ * kPeriodNs;
      const Eigen::VectorXd y = sim_.measure(placement_, 1.0 / kRateHz);
      Eigen::VectorXd used = y;
      for (std::size_t i = 0; i < map_.leds.size(); ++i) {
        set_string(leds_[i].led_id, map_.leds[i].id);
        leds_[i].rss = y[static_cast<Eigen::Index>(i)];
        leds_[i].valid = true;
      }
      std::size_t n_leds = map_.leds.size();
      if (garbage && k_ % 10 == 3) {
        const std::size_t i = static_cast<std::size_t>(k_ / 10) % map_.leds.size();
        leds_[i].rss = NAN;
        leds_[i].valid = (k_ / 10) % 2 == 0;  // NaN flagged valid, too
        used[static_cast<Eigen::Index>(i)] = NAN;
      }
      if (garbage && k_ % 15 == 7) {
        set_string(leds_[n_leds].led_id, "LED-unknown");
        leds_[n_leds].rss = 0.1;
        leds_[n_leds].valid = true;
        ++n_leds;
      }
      send(kReceiver, t_ns, n_leds);
      sent_[t_ns] = used;
      if (garbage && k_ % 20 == 11) {
        send(kReceiver, t_ns - 5 * kPeriodNs, map_.leds.size());
        send("", t_ns, map_.leds.size());
      }
      next += pace;
      while (Clock::now() < next) {
        ws_.wait(std::chrono::duration_cast<std::chrono::nanoseconds>(next - Clock::now()));
        drain();
      }
    }
  }

  // Takes in what arrives until pred() or the timeout.
  template <class Pred>
  bool collect_until(Pred pred, std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    for (;;) {
      drain();
      if (pred()) return true;
      if (Clock::now() > end) return false;
      ws_.wait(20ms);
    }
  }
  bool noise_complete() const {
    std::size_t n = 0;
    for (const auto& [led, e] : noise_) n += e.ok;
    return n == map_.leds.size();
  }
  // From now on the frames' clock reads ns more (less, when negative).
  void step_clock(std::int64_t ns) { t0_ += ns; }
  std::int64_t next_frame_ns() const { return t0_ + k_ * kPeriodNs; }
  // Frames with times in [lo, hi] that got a fix, and a track state with status ok.
  std::pair<std::size_t, std::size_t> answered(std::int64_t lo, std::int64_t hi) const {
    std::size_t fixes = 0, tracks = 0;
    for (auto it = got_.lower_bound(lo); it != got_.end() && it->first <= hi; ++it) {
      fixes += it->second.has_fix;
      tracks += it->second.has_track && it->second.track_status.substr(0, 3) == "ok ";
    }
    return {fixes, tracks};
  }
  bool last_fix_in() const {
    if (sent_.empty()) return true;
    const auto it = got_.find(sent_.rbegin()->first);
    return it != got_.end() && it->second.has_fix;
  }

  void expect_noise_accurate(double tolerance) const {
    for (std::size_t i = 0; i < map_.leds.size(); ++i) {
      const auto it = noise_.find(map_.leds[i].id);
      ASSERT_NE(it, noise_.end()) << "no estimate for " << map_.leds[i].id;
      const double truth = truth_sigma_[static_cast<Eigen::Index>(i)];
      EXPECT_TRUE(it->second.ok) << map_.leds[i].id;
      EXPECT_NEAR(it->second.sigma / truth, 1.0, tolerance)
          << map_.leds[i].id << ": sigma " << it->second.sigma << ", true " << truth << ", "
          << it->second.sample_count << " samples";
      EXPECT_DOUBLE_EQ(it->second.rate_hz, kRateHz);
    }
  }

  // The fixes and track states of the last 100 frames (when vlp-allan's estimates are in
  // R: they start after min_samples = 100 frames): fix error below 3 x the CRLB RMSE and
  // not above 1.25 x that of the same frames solved here with the true R (Eq. 22); the
  // track below 3 x the CRLB RMSE too.
  void expect_positions_accurate() const {
    std::size_t fixes = 0, tracks = 0;
    for (const auto& [t, g] : got_) fixes += g.has_fix, tracks += g.has_track;
    EXPECT_GE(fixes, sent_.size() * 95 / 100) << "fixes for " << sent_.size() << " frames";
    EXPECT_GE(tracks, sent_.size() * 90 / 100) << "track states for " << sent_.size() << " frames";
    const vlp::PositionSolver offline(map_);
    double e_svc = 0, e_off = 0, e_trk = 0;
    int n_fix = 0, n_trk = 0, k = 0;
    for (const auto& [t_ns, y] : sent_) {
      if (k++ < static_cast<int>(sent_.size()) - 100) continue;
      const auto g = got_.find(t_ns);
      if (g == got_.end()) continue;
      if (g->second.has_fix) {
        EXPECT_TRUE(g->second.fix_status == "ok" || g->second.fix_status == "outliers_dropped")
            << g->second.fix_status;
        e_svc += (g->second.fix - truth_xy()).norm();
        e_off += (offline.solve(y, truth_sigma_).position_m.head<2>() - truth_xy()).norm();
        ++n_fix;
      }
      if (g->second.has_track) {
        EXPECT_EQ(g->second.track_status.substr(0, 3), "ok ") << g->second.track_status;
        e_trk += (g->second.track - truth_xy()).norm();
        ++n_trk;
      }
    }
    ASSERT_GE(n_fix, 90);
    ASSERT_GE(n_trk, 90);
    e_svc /= n_fix;
    e_off /= n_fix;
    e_trk /= n_trk;
    const double bound = crlb_rmse();
    std::printf("mean errors over the last %d frames: fix %.4f m (offline, true R: %.4f m), "
                "track %.4f m; CRLB RMSE %.4f m\n", n_fix, e_svc, e_off, e_trk, bound);
    EXPECT_LT(e_svc, 3.0 * bound);
    EXPECT_LE(e_svc, 1.25 * e_off);
    EXPECT_LT(e_trk, 3.0 * bound);
  }

 private:
  struct Got {
    bool has_fix = false, has_track = false;
    Eigen::Vector2d fix, track;
    std::string fix_status, track_status;
  };

  void send(const std::string& rx, std::int64_t t_ns, std::size_t n_leds) {
    rss_out_.write(vlp::testing::rss_frame(rx, t_ns, leds_, static_cast<std::uint32_t>(k_), n_leds));
  }

  void drain() {
    noise_in_.take_each([&](const vlp_NoiseEstimate& e, const dds_sample_info_t&) {
      if (get_string(e.receiver_id) != kReceiver) return;
      vlp_NoiseEstimate copy = e;
      copy.curve = {};  // the loan's buffer goes back
      noise_[std::string(get_string(e.led_id))] = copy;
    });
    fix_in_.take_each([&](const vlp_Fix& f, const dds_sample_info_t&) {
      if (get_string(f.receiver_id) != kReceiver) return;
      Got& g = got_[f.source_time_ns];
      g.has_fix = true;
      g.fix = {f.x_m, f.y_m};
      g.fix_status = std::string(get_string(f.status));
    });
    track_in_.take_each([&](const vlp_TrackState& s, const dds_sample_info_t&) {
      if (get_string(s.receiver_id) != kReceiver) return;
      Got& g = got_[s.source_time_ns];
      g.has_track = true;
      g.track = {s.x_m, s.y_m};
      g.track_status = std::string(get_string(s.status)) + " " + std::string(get_string(s.message));
    });
  }

  vlp::RoomMap map_;
  vlp::RssSimulator sim_;
  vlp::Placement placement_;
  Eigen::VectorXd truth_sigma_;
  vlp::svc::Participant p_;
  vlp::svc::Writer<vlp_RssFrame> rss_out_;
  vlp::svc::Reader<vlp_NoiseEstimate> noise_in_;
  vlp::svc::Reader<vlp_Fix> fix_in_;
  vlp::svc::Reader<vlp_TrackState> track_in_;
  vlp::svc::WaitSet ws_;
  vlp::svc::ReadCondition c1_, c2_, c3_;
  std::vector<vlp_LedRss> leds_;
  std::int64_t t0_;
  std::int64_t k_ = 0;
  std::map<std::string, vlp_NoiseEstimate> noise_;
  std::map<std::int64_t, Eigen::VectorXd> sent_;  // frames that should give fixes, by time
  std::map<std::int64_t, Got> got_;               // by source_time_ns
};

Eigen::VectorXd true_sigma() {
  vlp::RssSimulator sim(vlp::paper_darkroom(), Rig::noise(), 7);
  return sim.white_sigma(sim.place(kXy));
}

// A fresh subscriber (own participant): the time until it holds ok estimates of every
// map LED, or nullopt at the timeout; the estimates in sigma.
std::optional<double> fresh_noise_subscriber(int domain, std::int64_t since_ns,
                                             std::map<std::string, double>& sigma,
                                             bool& frame_writer_seen) {
  vlp::svc::Participant p(static_cast<dds_domainid_t>(domain));
  vlp::svc::Reader<vlp_NoiseEstimate> in(p);
  vlp::svc::Reader<vlp_RssFrame> rss_in(p);
  vlp::svc::WaitSet ws(p);
  vlp::svc::ReadCondition c(in.get());
  ws.attach(c.get(), 1);
  const auto end = Clock::now() + 5s;
  while (sigma.size() < kSigma.size() && Clock::now() < end) {
    ws.wait(20ms);
    in.take_each([&](const vlp_NoiseEstimate& e, const dds_sample_info_t&) {
      if (get_string(e.receiver_id) == kReceiver && e.ok)
        sigma[std::string(get_string(e.led_id))] = e.sigma;
    });
  }
  frame_writer_seen = rss_in.matched() > 0;
  if (sigma.size() < kSigma.size()) return std::nullopt;
  return static_cast<double>(realtime_ns() - since_ns) * 1e-9;
}

TEST(AllanTrack, PipelineEstimatesNoiseAndPositions) {
  TempDir dir("pipeline");
  const int domain = 60;
  vlp::testing::NotifySocket notify_allan(dir / "notify-allan");
  vlp::testing::NotifySocket notify_track(dir / "notify-track");
  auto allan = start_allan(domain, dir, "allan.log", {"NOTIFY_SOCKET=" + notify_allan.name()});
  auto track = start_track(domain, dir, "track.log", {"NOTIFY_SOCKET=" + notify_track.name()});
  EXPECT_TRUE(notify_allan.wait_for("READY=1", 10s)) << allan->log();
  EXPECT_TRUE(notify_track.wait_for("READY=1", 10s)) << track->log();
  Rig rig(domain);
  ASSERT_TRUE(wait_matched(rig.rss_out(), 2, 10s)) << allan->log() << track->log();
  ASSERT_TRUE(wait_matched(rig.fix_in(), 1, 10s));
  rig.publish(300, 50.0);  // 30 s of 10 Hz frames in 6 s
  rig.collect_until([&] { return rig.noise_complete() && rig.last_fix_in(); }, 5s);
  rig.collect_until([] { return false; }, 300ms);  // the last estimates of the run
  rig.expect_noise_accurate(0.15);
  rig.expect_positions_accurate();
  stop(*allan, "vlp-allan");
  stop(*track, "vlp-track");
  EXPECT_TRUE(notify_allan.wait_for("STOPPING=1", 1s));
  EXPECT_TRUE(notify_track.wait_for("STOPPING=1", 1s));
  EXPECT_NE(allan->log().find("no input dropped"), std::string::npos) << allan->log();
}

TEST(AllanTrack, AllanRestartAfterKillRepublishesPersistedEstimatesAtOnce) {
  TempDir dir("allan-restart");
  const int domain = 61;
  auto allan = start_allan(domain, dir, "allan.log");
  {
    Rig rig(domain);
    ASSERT_TRUE(wait_matched(rig.rss_out(), 1, 10s)) << allan->log();
    rig.publish(300, 50.0);
    ASSERT_TRUE(rig.collect_until([&] { return rig.noise_complete(); }, 5s)) << allan->log();
    rig.expect_noise_accurate(0.15);
  }  // the frame publisher is gone: what comes after the restart is from the state
  allan->signal(SIGKILL);
  ASSERT_TRUE(allan->wait(5s));
  bool found = false;
  for (const auto& e : fs::directory_iterator(dir.path() / "state"))
    found = found || e.path().filename() == "noise-rx-test.json";
  ASSERT_TRUE(found) << "no state file";

  const std::int64_t restart_ns = realtime_ns();
  allan = start_allan(domain, dir, "allan2.log");
  std::map<std::string, double> sigma;
  bool frame_writer = true;
  const auto after_s = fresh_noise_subscriber(domain, restart_ns, sigma, frame_writer);
  ASSERT_TRUE(after_s) << "only " << sigma.size() << " estimates\n" << allan->log();
  std::printf("persisted estimates %.0f ms after the restart\n", *after_s * 1e3);
  EXPECT_LT(*after_s, 1.0);
  EXPECT_FALSE(frame_writer);
  const vlp::RoomMap map = vlp::paper_darkroom();
  const Eigen::VectorXd truth = true_sigma();
  for (std::size_t i = 0; i < map.leds.size(); ++i)
    EXPECT_NEAR(sigma[map.leds[i].id] / truth[static_cast<Eigen::Index>(i)], 1.0, 0.15)
        << map.leds[i].id;
  stop(*allan, "vlp-allan");
}

TEST(AllanTrack, CorruptStateFilesAreLoggedMovedAsideAndIgnored) {
  TempDir dir("allan-corrupt");
  const int domain = 62;
  auto allan = start_allan(domain, dir, "allan.log");
  {
    Rig rig(domain);
    ASSERT_TRUE(wait_matched(rig.rss_out(), 1, 10s)) << allan->log();
    rig.publish(300, 100.0);
    ASSERT_TRUE(rig.collect_until([&] { return rig.noise_complete(); }, 5s)) << allan->log();
  }
  stop(*allan, "vlp-allan");  // a clean stop writes the state
  const fs::path state = dir.path() / "state";
  const std::string head = R"({"format": "vlp-noise-state", "version": 1, "receiver_id": )";
  std::ofstream(state / "noise-rx-cut.json") << head << R"("rx-cut", "estim)";
  std::ofstream(state / "noise-rx-neg.json")
      << head << R"("rx-neg", "estimates": [{"led_id": "LED1", "sigma": -1, "N": 1, )"
      << R"("rate_hz": 10, "sample_count": 5, "fit_tau_lo_s": 0.1, "fit_tau_hi_s": 0.2, )"
      << R"("ok": true, "message": "", "curve": []}]})";
  std::ofstream(state / "noise-rx-bin.json", std::ios::binary) << std::string("\x00\xff\x01\x80zz", 6);

  const std::int64_t restart_ns = realtime_ns();
  allan = start_allan(domain, dir, "allan2.log");
  std::map<std::string, double> sigma;
  bool frame_writer = true;
  const auto after_s = fresh_noise_subscriber(domain, restart_ns, sigma, frame_writer);
  ASSERT_TRUE(after_s) << allan->log();
  EXPECT_LT(*after_s, 1.0);
  EXPECT_TRUE(allan->wait(0ms) == std::nullopt) << "vlp-allan ended:\n" << allan->log();
  const std::string log = allan->log();
  for (const std::string rx : {"rx-cut", "rx-neg", "rx-bin"}) {
    const std::string name = "noise-" + rx + ".json";
    EXPECT_FALSE(fs::exists(state / name)) << name;
    std::size_t aside = 0;
    for (const auto& e : fs::directory_iterator(state))
      aside += e.path().filename().string().rfind(name + ".corrupt-", 0) == 0;
    EXPECT_EQ(aside, 1u) << name;
    EXPECT_NE(log.find(name + " is corrupt"), std::string::npos) << log;
  }
  EXPECT_TRUE(fs::exists(state / "noise-rx-test.json"));
  stop(*allan, "vlp-allan");
}

TEST(AllanTrack, TrackRestartAfterKillGivesFixesWithinThreeSeconds) {
  TempDir dir("track-restart");
  const int domain = 63;
  auto track = start_track(domain, dir, "track.log");
  Rig rig(domain);
  ASSERT_TRUE(wait_matched(rig.rss_out(), 1, 10s)) << track->log();
  std::atomic<bool> done{false};
  // Real-time frames throughout, from a thread; this one watches the fixes.
  std::thread publisher([&] {
    while (!done) rig.publish(1, 10.0);
  });
  vlp::svc::Participant p(static_cast<dds_domainid_t>(domain));
  vlp::svc::Reader<vlp_Fix> fixes(p);
  auto first_ok_fix_after = [&](std::int64_t since_ns, std::chrono::seconds timeout) {
    const auto end = Clock::now() + timeout;
    bool seen = false;
    while (!seen && Clock::now() < end) {
      std::this_thread::sleep_for(20ms);
      fixes.take_each([&](const vlp_Fix& f, const dds_sample_info_t&) {
        const std::string_view st = get_string(f.status);
        seen = seen || (f.time_ns >= since_ns && (st == "ok" || st == "outliers_dropped"));
      });
    }
    return seen;
  };
  EXPECT_TRUE(first_ok_fix_after(realtime_ns(), 10s)) << track->log();
  track->signal(SIGKILL);
  ASSERT_TRUE(track->wait(5s));
  const std::int64_t restart_ns = realtime_ns();
  track = start_track(domain, dir, "track2.log");
  const bool back = first_ok_fix_after(restart_ns, 3s);
  const double after_s = static_cast<double>(realtime_ns() - restart_ns) * 1e-9;
  done = true;
  publisher.join();
  ASSERT_TRUE(back) << track->log();
  std::printf("fixes back %.0f ms after the restart\n", after_s * 1e3);
  EXPECT_LT(after_s, 3.0);
  stop(*track, "vlp-track");
}

// A service's drop count for reason from the summary at exit: "dropped (<reason>): <n>
// in total".
long counted(const std::string& log, const std::string& reason) {
  const auto at = log.rfind("dropped (" + reason + "): ");  // the summary comes last
  if (at == std::string::npos) return 0L;
  const auto line = log.substr(at, log.find('\n', at) - at);
  const auto total = line.rfind(" in total");
  if (total == std::string::npos) return 0L;
  return std::stol(line.substr(line.rfind(' ', total - 1) + 1));
}

TEST(AllanTrack, GarbageInputIsCountedAndHarmless) {
  TempDir dir("garbage");
  const int domain = 64;
  auto allan = start_allan(domain, dir, "allan.log");
  auto track = start_track(domain, dir, "track.log");
  Rig rig(domain);
  ASSERT_TRUE(wait_matched(rig.rss_out(), 2, 10s)) << allan->log() << track->log();
  ASSERT_TRUE(wait_matched(rig.fix_in(), 1, 10s));
  rig.publish(300, 50.0, true);
  rig.collect_until([&] { return rig.noise_complete() && rig.last_fix_in(); }, 5s);
  rig.collect_until([] { return false; }, 300ms);
  rig.expect_noise_accurate(0.15);
  rig.expect_positions_accurate();
  stop(*allan, "vlp-allan");
  stop(*track, "vlp-track");
  const std::string a = allan->log(), t = track->log();
  // 300 frames: 30 with a bad LED, 15 repeated old frames, 15 without a receiver id.
  EXPECT_EQ(counted(a, "invalid_rss"), 30) << a;
  EXPECT_EQ(counted(a, "out_of_order"), 15) << a;
  EXPECT_EQ(counted(a, "bad_id"), 15) << a;
  EXPECT_EQ(counted(t, "invalid_rss"), 30) << t;
  EXPECT_EQ(counted(t, "out_of_order"), 15) << t;
  EXPECT_EQ(counted(t, "bad_id"), 15) << t;
  EXPECT_EQ(counted(t, "unknown_led"), 20) << t;
}

// The senders' clock steps back 30 s (NTP, say). The first frames after it are out of
// order; the tenth in a row restarts the stream (allan: a new segment, track: a new
// EKF), so the receiver is answered again instead of silenced for 30 s.
TEST(AllanTrack, ClockSteppedBackRestartsTheStream) {
  TempDir dir("clockstep");
  const int domain = 65;
  auto allan = start_allan(domain, dir, "allan.log");
  auto track = start_track(domain, dir, "track.log");
  Rig rig(domain);
  ASSERT_TRUE(wait_matched(rig.rss_out(), 2, 10s)) << allan->log() << track->log();
  ASSERT_TRUE(wait_matched(rig.fix_in(), 1, 10s));
  rig.publish(150, 50.0);
  rig.step_clock(-30'000'000'000);
  const std::int64_t lo = rig.next_frame_ns();
  rig.publish(150, 50.0);
  const std::int64_t hi = rig.next_frame_ns();
  rig.collect_until([] { return false; }, 500ms);
  const auto [fixes, tracks] = rig.answered(lo, hi);
  EXPECT_GE(fixes, 141u * 95 / 100) << track->log();   // all but the 9 out-of-order frames
  EXPECT_GE(tracks, 141u * 90 / 100) << track->log();
  rig.expect_noise_accurate(0.15);
  stop(*allan, "vlp-allan");
  stop(*track, "vlp-track");
  const std::string a = allan->log(), t = track->log();
  EXPECT_EQ(counted(a, "clock_step_back"), 1) << a;
  EXPECT_EQ(counted(a, "out_of_order"), 9) << a;
  EXPECT_EQ(counted(t, "clock_step_back"), 1) << t;
  EXPECT_EQ(counted(t, "out_of_order"), 9) << t;
}

}  // namespace
