// Broken or hostile peers cannot exhaust, lock out or poison the pipeline (issue 9), over
// DDS on loopback (domains 160-164): vlp-demod, vlp-allan and vlp-track run as child
// processes beside hostile_publisher (fresh ids, one id flooding) and an honest receiver
// publishing from here.
//   FreshIdFlood: 8 s of fresh ids on samples and rss leave every service under 120 MB;
//     a receiver joining during them gets a fix for every frame after its first two; an
//     honest receiver joining afterwards gets RSS frames and fixes at its full rate, also
//     after vlp-allan restarts on the state it kept.
//   OneIdFlood: one id at 3400 frames/s for 20 s costs the honest receiver no frame, its
//     latency p99 stays within 2x of the quiet run and its noise estimates within their
//     confidence interval.
//   AbsurdClockAndStrings: a first frame near INT64_MIN and frames far from the host clock
//     are dropped one by one and the receiver keeps getting fixes; ids outside the charset
//     are dropped and counted; `vlp echo` prints valid UTF-8 JSON for any id.
//   RestoredState: vlp-allan's files of 16 receivers that are gone neither lock a new
//     one out nor stay once those receivers expire (but a configured one's does).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "process.hpp"
#include "rss_frame.hpp"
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
using vlp::testing::rss_mb;

constexpr double kRateHz = 10.0;
constexpr std::int64_t kPeriodNs = 100'000'000;

std::string bin(const std::string& name) { return std::string(VLP_BIN_DIR) + "/" + name; }
std::string map_path() { return std::string(VLP_SOURCE_DIR) + "/deploy/maps/paper-darkroom.toml"; }

class TempDir {
 public:
  explicit TempDir(const std::string& tag)
      : path_(fs::temp_directory_path() / ("vlp-hardening-" + tag + "-" + std::to_string(::getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

std::string dom(int d) { return std::to_string(d); }

std::unique_ptr<Process> start_demod(int d, const TempDir& dir) {
  return std::make_unique<Process>(
      std::vector<std::string>{bin("vlp-demod"), "--domain", dom(d), "--map", map_path()}, std::vector<std::string>{},
      dir / "demod.log");
}
std::unique_ptr<Process> start_allan(int d, const TempDir& dir, const std::string& log) {
  return std::make_unique<Process>(std::vector<std::string>{bin("vlp-allan"), "--domain", dom(d), "--state-dir",
                                                            dir / "state", "--min-samples", "20"},
                                   std::vector<std::string>{}, dir / log);
}
std::unique_ptr<Process> start_track(int d, const TempDir& dir) {
  return std::make_unique<Process>(
      std::vector<std::string>{bin("vlp-track"), "--domain", dom(d), "--map", map_path()}, std::vector<std::string>{},
      dir / "track.log");
}

void stop(Process& p, const char* name) {
  p.signal(SIGTERM);
  const auto st = p.wait(10s);
  EXPECT_TRUE(st && WIFEXITED(*st) && WEXITSTATUS(*st) == 0) << name << " did not exit 0:\n" << p.log();
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

// The honest receiver: RSS frames of a static simulated receiver (to vlp-allan and
// vlp-track) under rss_id, sample blocks (to vlp-demod) under samples_id, and what comes
// back for them.
class Honest {
 public:
  Honest(int domain, std::string rss_id, std::string samples_id)
      : rss_id_(std::move(rss_id)),
        samples_id_(std::move(samples_id)),
        map_(vlp::paper_darkroom()),
        sim_(map_, noise(), 11),
        placement_(sim_.place(Eigen::Vector2d(2.2, 2.9))),
        p_(static_cast<dds_domainid_t>(domain)),
        rss_out_(p_),
        samples_out_(p_),
        fix_in_(p_),
        noise_in_(p_),
        leds_(map_.leds.size()),
        adc_(330, 2048),
        fix_ready_(fix_in_.get()),
        noise_ready_(noise_in_.get()),
        ws_(p_) {
    // vlp-demod's frames only when it is sent samples: a reader of rss would also take
    // every frame of a flood on rss, and a process that busy wakes faster than an idle
    // one, which would flatter the latencies during the flood.
    if (!samples_id_.empty()) {
      rss_in_.emplace(p_);
      rss_ready_.emplace(rss_in_->get());
      ws_.attach(rss_ready_->get(), 0);
    }
    ws_.attach(fix_ready_.get(), 1);
    ws_.attach(noise_ready_.get(), 2);
  }

  static vlp::RssNoiseConfig noise() {
    vlp::RssNoiseConfig n;
    n.led_sigma = {0.0020, 0.0040, 0.0030, 0.0050, 0.0025};
    return n;
  }

  bool matched(std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    // rss: vlp-allan, vlp-track (and our own reader); samples: vlp-demod; fixes: vlp-track;
    // noise: vlp-allan.
    const std::uint32_t rss_readers = rss_in_ ? 3 : 2;
    while (rss_out_.matched() < rss_readers || samples_out_.matched() < 1 || fix_in_.matched() < 1 ||
           noise_in_.matched() < 1) {
      if (Clock::now() > end) return false;
      std::this_thread::sleep_for(20ms);
    }
    return true;
  }

  // seconds of the receiver at its physical rates: 10 RSS frames/s, 100 blocks/s.
  void run(double seconds) {
    const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
    auto next = Clock::now();
    int k = 0;
    while (Clock::now() < end) {
      if (k % 10 == 0 && !rss_id_.empty()) send_rss(realtime_ns());
      if (!samples_id_.empty()) send_block();
      ++k;
      next += 10ms;
      drain_until(next);
    }
    drain_until(Clock::now() + 500ms);
  }
  // Takes what arrives until t, woken by the readers' data: a fix's latency is the
  // pipeline's, not a polling period's.
  void drain_until(Clock::time_point t) {
    for (auto left = t - Clock::now(); left > Clock::duration::zero(); left = t - Clock::now()) {
      ws_.wait(left);
      drain();
    }
  }

  // record: the frame counts in fixed_since() (false for frames meant to be dropped).
  void send_rss(std::int64_t t_ns, bool record = true) {
    const Eigen::VectorXd y = sim_.measure(placement_, 1.0 / kRateHz);
    for (std::size_t i = 0; i < map_.leds.size(); ++i) {
      set_string(leds_[i].led_id, map_.leds[i].id);
      leds_[i].rss = y[static_cast<Eigen::Index>(i)];
      leds_[i].valid = true;
    }
    send_rss_as(rss_id_, t_ns);
    if (record) sent_.push_back(t_ns);
  }
  void send_rss_as(const std::string& id, std::int64_t t_ns) {
    ASSERT_TRUE(rss_out_.write(vlp::testing::rss_frame(id, t_ns, leds_)));
  }
  void send_block() {
    vlp_SampleBlock b{};
    set_string(b.receiver_id, samples_id_);
    b.seq = seq_++;
    b.sample_rate_hz = 33000.0;
    b.host_time_ns = realtime_ns();
    b.rss_units_per_count = 1.0 / 4096;
    b.samples._buffer = adc_.data();
    b.samples._length = b.samples._maximum = static_cast<std::uint32_t>(adc_.size());
    b.samples._release = false;
    samples_out_.write(b);
  }

  void drain() {
    if (rss_in_)
      rss_in_->take_each([&](const vlp_RssFrame& f, const dds_sample_info_t&) {
        if (get_string(f.receiver_id) == samples_id_) ++demod_frames_;
      });
    fix_in_.take_each([&](const vlp_Fix& f, const dds_sample_info_t&) {
      if (get_string(f.receiver_id) != rss_id_) return;
      fixes_[f.source_time_ns] = static_cast<double>(realtime_ns() - f.source_time_ns) * 1e-6;
    });
    noise_in_.take_each([&](const vlp_NoiseEstimate& e, const dds_sample_info_t&) {
      if (get_string(e.receiver_id) != rss_id_ || !e.ok) return;
      ++noise_ok_;
      noise_[std::string(get_string(e.led_id))] = {e.sigma, e.sample_count};
    });
  }

  // Of the frames sent at or after t_ns: how many got a fix, and their latencies (ms).
  std::pair<std::size_t, std::size_t> fixed_since(std::int64_t t_ns, std::vector<double>* lat = nullptr) const {
    std::size_t sent = 0, fixed = 0;
    for (const std::int64_t t : sent_) {
      if (t < t_ns) continue;
      ++sent;
      const auto it = fixes_.find(t);
      if (it == fixes_.end()) continue;
      ++fixed;
      if (lat) lat->push_back(it->second);
    }
    return {sent, fixed};
  }
  std::size_t demod_frames() const { return demod_frames_; }
  // The last estimate of every LED against the simulator's sigma: within the 3-sigma
  // confidence interval of an Allan deviation at tau0 from n samples, 3 / sqrt(2 (n - 1)).
  void expect_noise_within_ci() const {
    const Eigen::VectorXd truth = sim_.white_sigma(placement_);
    for (std::size_t i = 0; i < map_.leds.size(); ++i) {
      const auto it = noise_.find(map_.leds[i].id);
      ASSERT_NE(it, noise_.end()) << map_.leds[i].id;
      const auto [sigma, n] = it->second;
      const double ci = 3.0 / std::sqrt(2.0 * static_cast<double>(n - 1));
      EXPECT_NEAR(sigma / truth[static_cast<Eigen::Index>(i)], 1.0, ci)
          << map_.leds[i].id << ": " << n << " samples";
    }
  }
  std::size_t noise_ok() const { return noise_ok_; }
  void reset_counts() { demod_frames_ = noise_ok_ = 0; }

 private:
  std::string rss_id_, samples_id_;
  vlp::RoomMap map_;
  vlp::RssSimulator sim_;
  vlp::Placement placement_;
  vlp::svc::Participant p_;
  vlp::svc::Writer<vlp_RssFrame> rss_out_;
  vlp::svc::Writer<vlp_SampleBlock> samples_out_;
  std::optional<vlp::svc::Reader<vlp_RssFrame>> rss_in_;
  vlp::svc::Reader<vlp_Fix> fix_in_;
  vlp::svc::Reader<vlp_NoiseEstimate> noise_in_;
  std::vector<vlp_LedRss> leds_;
  std::vector<std::uint16_t> adc_;
  vlp::svc::ReadCondition fix_ready_, noise_ready_;
  std::optional<vlp::svc::ReadCondition> rss_ready_;
  vlp::svc::WaitSet ws_;
  std::uint32_t seq_ = 0;
  std::vector<std::int64_t> sent_;
  std::map<std::int64_t, double> fixes_;
  std::size_t demod_frames_ = 0, noise_ok_ = 0;
  std::map<std::string, std::pair<double, std::uint64_t>> noise_;  // LED -> last ok sigma, samples
};

TEST(Hardening, FreshIdFloodLeavesMemoryBoundedAndLetsAnHonestReceiverIn) {
  constexpr int kDomain = 160;
  TempDir dir("churn");
  auto demod = start_demod(kDomain, dir);
  auto allan = start_allan(kDomain, dir, "allan.log");
  auto track = start_track(kDomain, dir);
  {
    Process churn({bin("hostile_publisher"), "churn", "--topic", "both", "--seconds", "8", "--domain", dom(kDomain)},
                  {}, dir / "churn.log");
    double peak[3] = {0, 0, 0};
    // A receiver of ours keeps publishing meanwhile: the flood must not stall its frames
    // (a reader that refused the flood's instances would block DDS delivery for all).
    Honest during(kDomain, "rx-during", "");
    std::this_thread::sleep_for(1500ms);  // the flood is on
    const std::int64_t t_during = realtime_ns();
    while (!churn.wait(0ms)) {
      during.run(0.5);
      const pid_t pids[3] = {demod->pid(), allan->pid(), track->pid()};
      for (int i = 0; i < 3; ++i) peak[i] = std::max(peak[i], rss_mb(pids[i]));
    }
    // rx-during joined during the flood: refused as busy like the flood's ids, it is
    // admitted at its third frame (ReceiverTable: an id that keeps knocking), and from
    // then on every frame gets a fix (vlp-track holds a new id's first outputs and
    // publishes them with its second good frame), also across the readers' renewals.
    const auto [sent_d, fixed_d] = during.fixed_since(t_during);
    const auto [sent_late, fixed_late] = during.fixed_since(t_during + 1'000'000'000);
    std::printf("during the flood: %zu of %zu frames of rx-during got a fix, %zu of %zu after its first second\n",
                fixed_d, sent_d, fixed_late, sent_late);
    EXPECT_GE(sent_d, 40u);
    EXPECT_GE(fixed_d + 2, sent_d) << "frames of a receiver of ours lost during the flood";
    EXPECT_EQ(fixed_late, sent_late) << "frames of a receiver of ours lost during the flood";
    std::printf("%s\npeak RSS during the flood: vlp-demod %.1f MB, vlp-allan %.1f MB, vlp-track %.1f MB\n",
                churn.log().c_str(), peak[0], peak[1], peak[2]);
    EXPECT_LT(peak[0], 120.0) << "vlp-demod";
    EXPECT_LT(peak[1], 120.0) << "vlp-allan";
    EXPECT_LT(peak[2], 120.0) << "vlp-track";
  }
  // An honest receiver joins after the flood: every RSS frame after the first second gets
  // a fix; vlp-demod publishes its frames at 10/s.
  Honest honest(kDomain, "rx-honest", "rx-honest-s");
  ASSERT_TRUE(honest.matched(10s));
  const std::int64_t t_join = realtime_ns();
  honest.run(5.0);
  const auto [sent, fixed] = honest.fixed_since(t_join + 1'000'000'000);
  EXPECT_GE(sent, 35u);
  EXPECT_EQ(fixed, sent) << "fixes for the honest receiver after the flood";
  EXPECT_GE(honest.demod_frames(), 40u) << "RSS frames of vlp-demod for the honest receiver in 5 s";
  EXPECT_GE(honest.noise_ok(), 1u) << "noise estimates of the honest receiver\n" << allan->log();

  // vlp-allan restarts on the state it kept: the honest receiver's noise is back and fixes go on.
  stop(*allan, "vlp-allan");
  const std::string before = allan->log();
  EXPECT_EQ(before.find("too_many_receivers"), std::string::npos) << before;
  allan = start_allan(kDomain, dir, "allan2.log");
  ASSERT_TRUE(honest.matched(10s));
  honest.reset_counts();
  const std::int64_t t_restart = realtime_ns();
  honest.run(4.0);
  const auto [sent2, fixed2] = honest.fixed_since(t_restart + 1'000'000'000);
  EXPECT_EQ(fixed2, sent2);
  EXPECT_GE(honest.noise_ok(), 1u) << "noise estimates after the restart";
  stop(*allan, "vlp-allan");
  EXPECT_EQ(allan->log().find("too_many_receivers"), std::string::npos) << allan->log();
  stop(*track, "vlp-track");
  stop(*demod, "vlp-demod");
  EXPECT_EQ(track->log().find("too_many_receivers"), std::string::npos);
  EXPECT_EQ(demod->log().find("too_many_receivers"), std::string::npos);
}

TEST(Hardening, OneIdFloodCostsTheOthersNothing) {
  constexpr int kDomain = 161;
  TempDir dir("flood");
  auto allan = start_allan(kDomain, dir, "allan.log");
  auto track = start_track(kDomain, dir);
  auto demod = start_demod(kDomain, dir);  // for matched(); it sees no samples here
  Honest honest(kDomain, "rx-quiet", "");
  ASSERT_TRUE(honest.matched(10s));
  honest.run(1.0);  // warm-up
  // The quiet run as long as the flood's: both p99s from as many frames (from 60, the
  // quiet one was its second-largest latency, and the check hung on one scheduling delay).
  const std::int64_t t_quiet = realtime_ns();
  honest.run(18.5);
  std::vector<double> quiet;
  const auto [sent_q, fixed_q] = honest.fixed_since(t_quiet, &quiet);
  const std::int64_t t_flood = realtime_ns() + 1'500'000'000;
  {
    Process flood({bin("hostile_publisher"), "flood", "--topic", "rss", "--id", "rx-flood", "--rate", "3400",
                   "--seconds", "20", "--domain", dom(kDomain)},
                  {}, dir / "flood.log");
    honest.run(20.0);
    flood.wait(10s);
    std::printf("%s", flood.log().c_str());
  }
  std::vector<double> all, during;
  honest.fixed_since(t_quiet, &all);
  const auto [sent_f, fixed_f] = honest.fixed_since(t_flood, &during);
  during.resize(std::min(during.size(), all.size() - quiet.size()));
  const double p99_quiet = quantile(quiet, 0.99), p99_flood = quantile(during, 0.99);
  std::printf("honest receiver: quiet %zu/%zu fixes, p99 %.2f ms; during the flood %zu/%zu fixes, p99 %.2f ms\n",
              fixed_q, sent_q, p99_quiet, fixed_f, sent_f, p99_flood);
  EXPECT_EQ(fixed_q, sent_q);
  EXPECT_EQ(fixed_f, sent_f) << "frames of the honest receiver lost during the flood";
  EXPECT_LE(p99_flood, 2.0 * p99_quiet);
  honest.expect_noise_within_ci();
  stop(*track, "vlp-track");
  stop(*allan, "vlp-allan");
  stop(*demod, "vlp-demod");
  EXPECT_NE(track->log().find("dropped (rate_limited)"), std::string::npos) << track->log();
  EXPECT_NE(allan->log().find("dropped (rate_limited)"), std::string::npos) << allan->log();
}

TEST(Hardening, AbsurdClockAndBadIdsAreDroppedFrameByFrame) {
  constexpr int kDomain = 162;
  TempDir dir("clock");
  auto allan = start_allan(kDomain, dir, "allan.log");
  auto track = start_track(kDomain, dir);
  auto demod = start_demod(kDomain, dir);
  Honest honest(kDomain, "rx-clock", "");
  ASSERT_TRUE(honest.matched(10s));
  // The receiver's first frame is stamped near INT64_MIN, a later one a year ahead; ids
  // with an escape sequence, invalid UTF-8 or a space never get in.
  honest.send_rss(std::numeric_limits<std::int64_t>::min() + 1, false);
  honest.send_rss(realtime_ns() + 365LL * 86400 * 1'000'000'000, false);
  honest.send_rss_as("rx\x1b]0;owned\x07", realtime_ns());
  honest.send_rss_as("rx\xff\xfe", realtime_ns());
  honest.send_rss_as("rx 1", realtime_ns());
  const std::int64_t t0 = realtime_ns();
  honest.run(3.0);
  // Every frame, the first two too (vlp-track holds a new id's first outputs, not drops them).
  const auto [sent, fixed] = honest.fixed_since(t0);
  EXPECT_GE(sent, 25u);
  EXPECT_EQ(fixed, sent) << "fixes after an absurd first frame";
  stop(*track, "vlp-track");
  stop(*allan, "vlp-allan");
  stop(*demod, "vlp-demod");
  for (const auto* p : {track.get(), allan.get()}) {
    const std::string log = p->log();
    EXPECT_NE(log.find("dropped (bad_clock): 2 in total"), std::string::npos) << log;
    EXPECT_NE(log.find("dropped (bad_id): 3 in total"), std::string::npos) << log;
    EXPECT_EQ(log.find('\x1b'), std::string::npos) << "an escape sequence reached the log";
    EXPECT_EQ(log.find("bad_time"), std::string::npos) << log;
  }
}

// State files of receivers that are gone never lock a new one out: 16 restored
// receivers fill max_receivers (16) but are on probation, so the honest one gets in and
// gets estimates; the restored ones expire after receiver_expiry_s, their files deleted,
// except the configured receiver's.
TEST(Hardening, RestoredStateNeitherLocksOutNorStays) {
  constexpr int kDomain = 164;
  TempDir dir("restore");
  fs::create_directories(dir / "state");
  const auto state_file = [&](const std::string& rx) {
    std::ofstream(dir / ("state/noise-" + rx + ".json"))
        << R"({"format": "vlp-noise-state", "version": 1, "receiver_id": ")" << rx
        << R"(", "estimates": [{"led_id": "LED1", "sigma": 0.002, "N": 0.0006, "rate_hz": 10,)"
        << R"( "sample_count": 5000, "fit_tau_lo_s": 0.1, "fit_tau_hi_s": 3.2, "ok": true, "message": "",)"
        << R"( "curve": [[0.1, 0.002, 4999]]}]})";
  };
  for (int i = 0; i < 16; ++i) state_file("gone-" + std::to_string(i));
  state_file("rx-kept");
  auto allan = std::make_unique<Process>(
      std::vector<std::string>{bin("vlp-allan"), "--domain", dom(kDomain), "--state-dir", dir / "state",
                               "--min-samples", "20", "--max-receivers", "16", "--receiver-expiry-s", "6", "--receivers", "rx-kept",
                               "--receivers", "rx-*", "--receivers", "gone-*"},
      std::vector<std::string>{}, dir / "allan.log");
  auto track = start_track(kDomain, dir);
  auto demod = start_demod(kDomain, dir);
  Honest honest(kDomain, "rx-new", "");
  ASSERT_TRUE(honest.matched(10s));
  honest.run(4.0);
  EXPECT_GE(honest.noise_ok(), 1u) << allan->log();
  std::this_thread::sleep_for(4s);  // the restored receivers stay silent past receiver_expiry_s
  stop(*allan, "vlp-allan");
  stop(*track, "vlp-track");
  stop(*demod, "vlp-demod");
  const std::string log = allan->log();
  EXPECT_EQ(log.find("too_many_receivers"), std::string::npos) << log;
  std::size_t left = 0;
  for (const auto& e : fs::directory_iterator(dir / "state")) left += e.path().filename().string().rfind("noise-gone-", 0) == 0;
  EXPECT_EQ(left, 0u) << "state files of expired receivers";
  EXPECT_TRUE(fs::exists(dir / "state/noise-rx-kept.json")) << "the configured receiver's state";
  EXPECT_TRUE(fs::exists(dir / "state/noise-rx-new.json")) << "the honest receiver's state";
}

// vlp echo prints valid UTF-8 JSON, one line per sample, whatever bytes an id holds.
TEST(Hardening, EchoPrintsValidJsonForAnyId) {
  constexpr int kDomain = 163;
  TempDir dir("echo");
  vlp::svc::Participant p(kDomain);
  vlp::svc::Writer<vlp_Fix> out(p);
  Process echo({bin("vlp"), "echo", "fix", "--count", "2", "--timeout", "20", "--domain", dom(kDomain)}, {},
               dir / "echo.log");
  const auto end = Clock::now() + 10s;
  while (out.matched() < 1 && Clock::now() < end) std::this_thread::sleep_for(20ms);
  ASSERT_EQ(out.matched(), 1u);
  vlp_Fix f{};
  set_string(f.receiver_id, "rx\xff\xc3(\x1b[2J");
  set_string(f.status, "ok\xe2\x82");
  f.time_ns = f.source_time_ns = realtime_ns();
  ASSERT_TRUE(out.write(f));
  set_string(f.receiver_id, "rx-fine");
  ASSERT_TRUE(out.write(f));
  const auto st = echo.wait(20s);
  ASSERT_TRUE(st && WIFEXITED(*st)) << echo.log();
  EXPECT_EQ(WEXITSTATUS(*st), 0) << echo.log();
  std::istringstream lines(echo.log());
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    // parse() rejects invalid UTF-8.
    EXPECT_NO_THROW({ EXPECT_TRUE(nlohmann::json::parse(line).contains("receiver_id")); }) << line;
    EXPECT_EQ(line.find('\x1b'), std::string::npos);
    ++n;
  }
  EXPECT_EQ(n, 2);
}

}  // namespace
