// vlp-demod end to end over DDS on loopback: SampleBlocks of simulated 5-LED PWM in,
// RssFrames out, compared with the channel model; sequence gaps, other sample rates
// and bad blocks; systemd notification and a clean SIGTERM stop.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "process.hpp"
#include "vlp/lambertian.hpp"
#include "vlp/map.hpp"
#include "vlp/sim.hpp"
#include "vlp/svc/dds.hpp"

namespace {

using namespace std::chrono_literals;
using vlp::svc::get_string;

constexpr std::uint32_t kBlock = 512;
// The tests publish blocks faster than real time (one per 2 ms): above vlp-demod's
// default per-receiver rate limit, twice the sample rate. Their times start at the fixed
// kT0 (for exact expected times), so the window around the host clock is off too.
const char* const kFast = "20";
constexpr double kScale = 5e-5;  // RSS units per ADC count
constexpr std::int64_t kT0 = 1'700'000'000'000'000'000;

std::string map_path() { return std::string(VLP_SOURCE_DIR) + "/deploy/maps/paper-darkroom.toml"; }

// Blocks of simulated samples for one receiver, quantised to ADC counts.
class BlockSource {
 public:
  BlockSource(std::string id, double rate_hz, Eigen::Vector3d position, std::uint64_t seed)
      : id_(std::move(id)), rate_hz_(rate_hz), sim_(vlp::paper_darkroom(), sim_config(rate_hz), seed),
        samples_(kBlock), counts_(kBlock) {
    vlp::Placement p;
    p.position_m = position;
    sim_.set_placement(p);
  }

  // The next block; seq is what the frame carries (a test skips numbers for a gap).
  vlp_SampleBlock next(std::uint32_t seq) {
    const std::uint64_t first = sim_.samples_generated();
    sim_.generate(samples_);
    for (std::size_t i = 0; i < kBlock; ++i) {
      const double c = std::round(samples_[i] / kScale);
      EXPECT_GE(c, 0.0);
      EXPECT_LE(c, 65535.0);  // no clipping
      counts_[i] = static_cast<std::uint16_t>(c);
    }
    vlp_SampleBlock b{};
    vlp::svc::set_string(b.receiver_id, id_);
    b.seq = seq;
    b.sample_rate_hz = rate_hz_;
    b.mcu_time_us = static_cast<std::uint64_t>(static_cast<double>(first) * 1e6 / rate_hz_);
    b.host_time_ns = host_time_ns(first + kBlock - 1);  // read when its last sample arrived
    b.rss_units_per_count = kScale;
    b.samples._buffer = counts_.data();
    b.samples._length = b.samples._maximum = kBlock;
    b.samples._release = false;
    return b;
  }

  std::int64_t host_time_ns(std::uint64_t sample) const {
    return kT0 + std::llround(static_cast<double>(sample) * 1e9 / rate_hz_);
  }

 private:
  static vlp::SampleSimConfig sim_config(double rate_hz) {
    vlp::SampleSimConfig c;
    c.sample_rate_hz = rate_hz;
    c.ambient = 0.05;
    return c;
  }
  std::string id_;
  double rate_hz_;
  vlp::SampleSimulator sim_;
  std::vector<float> samples_;
  std::vector<std::uint16_t> counts_;
};

struct Frame {
  std::string receiver_id;
  std::int64_t window_end_time_ns;
  std::uint32_t source_seq;
  double sample_rate_hz;
  std::uint32_t window_samples;
  std::vector<std::string> led_ids;
  std::vector<double> rss;
  std::vector<bool> valid;
};

class Bus {
 public:
  explicit Bus(int domain)
      : participant_(static_cast<dds_domainid_t>(domain)), samples_(participant_), rss_(participant_),
        cond_(rss_.get()), ws_(participant_) {
    ws_.attach(cond_.get(), 1);
  }

  // Both ends of the service matched (best-effort samples sent earlier would be lost).
  bool wait_matched(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (samples_.matched() == 0 || rss_.matched() == 0) {
      if (std::chrono::steady_clock::now() >= end) return false;
      std::this_thread::sleep_for(10ms);
    }
    return true;
  }

  // Matching is not symmetric: our writer may see vlp-demod's reader before vlp-demod
  // has matched our writer, and best-effort blocks sent then are lost. Feed receiver
  // "warmup" until vlp-demod publishes a frame for it: from then on, nothing is lost to
  // discovery. Its frames are left out of later collect() results.
  bool warm_up(std::chrono::milliseconds timeout) {
    BlockSource warm("warmup", 33000.0, Eigen::Vector3d(2.5, 2.5, 1.25), 99);
    const auto end = std::chrono::steady_clock::now() + timeout;
    for (std::uint32_t s = 0; std::chrono::steady_clock::now() < end; ++s) {
      publish(warm.next(s));
      if (!collect_all(1, 0ms).empty()) return true;
    }
    return false;
  }

  // Paced at about 8x real time at 33 kHz: no burst overruns a best-effort socket buffer.
  void publish(const vlp_SampleBlock& b) {
    ASSERT_TRUE(samples_.write(b));
    std::this_thread::sleep_for(2ms);
  }

  // Frames (other than warm-up ones) until n have arrived or the timeout passed.
  std::vector<Frame> collect(std::size_t n, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    std::vector<Frame> out;
    while (out.size() < n) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          end - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      for (auto& f : collect_all(n - out.size(), left))
        if (f.receiver_id != "warmup") out.push_back(std::move(f));
    }
    return out;
  }

 private:
  std::vector<Frame> collect_all(std::size_t n, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    std::vector<Frame> out;
    while (out.size() < n) {
      const auto left = end - std::chrono::steady_clock::now();
      if (left > 0ns) ws_.wait(std::chrono::duration_cast<std::chrono::nanoseconds>(left));
      const std::size_t before = out.size();
      rss_.take_each([&](const vlp_RssFrame& f, const dds_sample_info_t&) {
        Frame fr{std::string(get_string(f.receiver_id)), f.window_end_time_ns, f.source_seq,
                 f.sample_rate_hz, f.window_samples, {}, {}, {}};
        for (std::uint32_t i = 0; i < f.leds._length; ++i) {
          fr.led_ids.emplace_back(get_string(f.leds._buffer[i].led_id));
          fr.rss.push_back(f.leds._buffer[i].rss);
          fr.valid.push_back(f.leds._buffer[i].valid);
        }
        out.push_back(std::move(fr));
      });
      if (left <= 0ns && out.size() == before) break;
    }
    return out;
  }

  vlp::svc::Participant participant_;
  vlp::svc::Writer<vlp_SampleBlock> samples_;
  vlp::svc::Reader<vlp_RssFrame> rss_;
  vlp::svc::ReadCondition cond_;
  vlp::svc::WaitSet ws_;
};

std::vector<double> expected_rss(const Eigen::Vector3d& position) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  std::vector<double> out;
  for (const auto& led : map.leds) out.push_back(vlp::rss(led, map.receiver.lambertian_order, position));
  return out;
}

// Each frame carries every map LED, in map order, valid and within the demodulator's
// 0.5% accuracy (the bound test_demod establishes for PWM with folded harmonics; the
// 5e-5 quantisation adds ~1e-6).
void expect_amplitudes(const Frame& f, const std::vector<double>& truth) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  ASSERT_EQ(f.led_ids.size(), map.leds.size());
  for (std::size_t i = 0; i < map.leds.size(); ++i) {
    EXPECT_EQ(f.led_ids[i], map.leds[i].id);
    EXPECT_TRUE(f.valid[i]) << f.led_ids[i];
    EXPECT_NEAR(f.rss[i], truth[i], 0.005 * truth[i]) << f.led_ids[i];
  }
}

std::string demod_exe() { return std::string(VLP_BIN_DIR) + "/vlp-demod"; }

std::string log_file(const std::string& name) {
  return "/tmp/vlp-it-" + std::to_string(::getpid()) + "-" + name + ".log";
}

TEST(DemodService, PublishesRssOfFiveLedsAndStopsOnSigterm) {
  const int domain = 40;
  vlp::testing::NotifySocket notify("/tmp/vlp-it-" + std::to_string(::getpid()) + "-notify.sock");
  vlp::testing::Process demod({demod_exe(), "--rate-limit-factor", kFast, "--time-window-s", "0", "--map", map_path(), "--domain", std::to_string(domain),
                               "--receiver", "rx1", "--receiver", "warmup"},
                              {"NOTIFY_SOCKET=" + notify.name()}, log_file("demod1"));
  ASSERT_TRUE(notify.wait_for("READY=1", 20s)) << demod.log();
  Bus bus(domain);
  ASSERT_TRUE(bus.wait_matched(20s)) << demod.log();
  ASSERT_TRUE(bus.warm_up(20s)) << demod.log();

  const Eigen::Vector3d where(1.0, 2.0, 1.25);
  BlockSource rx1("rx1", 33000.0, where, 1);
  BlockSource rx9("rx9", 33000.0, where, 2);  // not in --receiver: ignored
  constexpr std::uint32_t kBlocks = 66;        // 33792 samples: 10 windows of 3300
  for (std::uint32_t s = 0; s < kBlocks; ++s) {
    bus.publish(rx1.next(s));
    bus.publish(rx9.next(s));
  }
  const auto frames = bus.collect(10, 20s);
  ASSERT_EQ(frames.size(), 10u) << demod.log();
  const auto truth = expected_rss(where);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    SCOPED_TRACE("frame " + std::to_string(k));
    const Frame& f = frames[k];
    EXPECT_EQ(f.receiver_id, "rx1");
    EXPECT_EQ(f.sample_rate_hz, 33000.0);
    EXPECT_EQ(f.window_samples, 3300u);
    // Window k ends at sample 3300 (k + 1) - 1: its block and its time.
    const std::uint64_t last = 3300 * (k + 1) - 1;
    EXPECT_EQ(f.source_seq, last / kBlock);
    EXPECT_NEAR(static_cast<double>(f.window_end_time_ns - rx1.host_time_ns(last)), 0.0, 1.0);
    expect_amplitudes(f, truth);
  }
  EXPECT_TRUE(bus.collect(1, 300ms).empty()) << "no frame for rx9 nor an 11th for rx1";

  demod.signal(SIGTERM);
  EXPECT_TRUE(notify.wait_for("STOPPING=1", 10s));
  const auto status = demod.wait(10s);
  ASSERT_TRUE(status.has_value()) << "vlp-demod did not stop on SIGTERM";
  EXPECT_TRUE(WIFEXITED(*status)) << demod.log();
  EXPECT_EQ(WEXITSTATUS(*status), 0) << demod.log();
}

TEST(DemodService, GapResetsWindowOtherRateAndBadBlocks) {
  const int domain = 41;
  // An abstract socket name, as systemd uses.
  vlp::testing::NotifySocket notify("@vlp-it-" + std::to_string(::getpid()) + "-notify");
  vlp::testing::Process demod({demod_exe(), "--rate-limit-factor", kFast, "--time-window-s", "0", "--map", map_path(), "--domain", std::to_string(domain)},
                              {"NOTIFY_SOCKET=" + notify.name()}, log_file("demod2"));
  ASSERT_TRUE(notify.wait_for("READY=1", 20s)) << demod.log();
  Bus bus(domain);
  ASSERT_TRUE(bus.wait_matched(20s)) << demod.log();
  ASSERT_TRUE(bus.warm_up(20s)) << demod.log();

  const Eigen::Vector3d where(3.5, 1.0, 1.25);
  // rx1: frames 0..9, then 10 and 11 lost, then 12..21. 5120 samples on each side of
  // the gap: one window each, ending in frames 6 and 12 + 6. A demodulator that ignored
  // the gap would publish its second window from frame 14.
  BlockSource rx1("rx1", 33000.0, where, 3);
  for (std::uint32_t s = 0; s < 22; ++s) {
    const vlp_SampleBlock b = rx1.next(s);
    if (s != 10 && s != 11) bus.publish(b);
  }
  // rx2 at 44.1 kHz: its own demodulator, a 0.1 s window of 4410 samples.
  BlockSource rx2("rx2", 44100.0, where, 4);
  for (std::uint32_t s = 0; s < 9; ++s) bus.publish(rx2.next(s));
  // rx4 at 31 kHz, where the 8th harmonic of LED4 (4500 Hz) folds onto LED2 (5000 Hz):
  // the map cannot be demodulated, every block is a counted drop.
  BlockSource rx4("rx4", 31000.0, where, 6);
  for (std::uint32_t s = 0; s < 8; ++s) bus.publish(rx4.next(s));
  // rx3: blocks no demodulator can use (a rate above max_sample_rate_hz among them).
  BlockSource rx3("rx3", 33000.0, where, 5);
  for (std::uint32_t s = 0; s < 9; ++s) {
    vlp_SampleBlock b = rx3.next(s);
    if (s == 8)
      b.sample_rate_hz = 5e7;
    else if (s % 2 == 0)
      b.rss_units_per_count = std::nan("");
    else
      b.sample_rate_hz = 0.0;
    bus.publish(b);
  }
  // rx5: blocks 100..106, then vlp-acquire restarted and counts from 0: a window from
  // each run, none across the restart.
  BlockSource rx5("rx5", 33000.0, where, 7);
  for (std::uint32_t s = 100; s < 107; ++s) bus.publish(rx5.next(s));
  for (std::uint32_t s = 0; s < 7; ++s) bus.publish(rx5.next(s));

  auto frames = bus.collect(5, 20s);
  const auto extra = bus.collect(1, 300ms);
  frames.insert(frames.end(), extra.begin(), extra.end());
  std::map<std::string, std::vector<Frame>> by_rx;
  for (auto& f : frames) by_rx[f.receiver_id].push_back(f);
  ASSERT_EQ(frames.size(), 5u) << demod.log();
  ASSERT_EQ(by_rx["rx1"].size(), 2u);
  EXPECT_EQ(by_rx["rx1"][0].source_seq, 6u);
  EXPECT_EQ(by_rx["rx1"][1].source_seq, 18u);
  // Sample 3299 after the gap is sample 12 * 512 + 3299 of the simulation.
  EXPECT_NEAR(static_cast<double>(by_rx["rx1"][1].window_end_time_ns -
                                  rx1.host_time_ns(12 * kBlock + 3299)),
              0.0, 1.0);
  ASSERT_EQ(by_rx["rx2"].size(), 1u);
  EXPECT_EQ(by_rx["rx2"][0].sample_rate_hz, 44100.0);
  EXPECT_EQ(by_rx["rx2"][0].window_samples, 4410u);
  EXPECT_EQ(by_rx["rx2"][0].source_seq, 4409u / kBlock);
  ASSERT_EQ(by_rx["rx5"].size(), 2u);
  EXPECT_EQ(by_rx["rx5"][0].source_seq, 106u);
  EXPECT_EQ(by_rx["rx5"][1].source_seq, 6u);
  EXPECT_EQ(by_rx.count("rx3"), 0u);
  EXPECT_EQ(by_rx.count("rx4"), 0u);
  const auto truth = expected_rss(where);
  for (const auto& f : frames) {
    SCOPED_TRACE(f.receiver_id + " frame at seq " + std::to_string(f.source_seq));
    expect_amplitudes(f, truth);
  }

  demod.signal(SIGINT);
  const auto status = demod.wait(10s);
  ASSERT_TRUE(status.has_value());
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << demod.log();
  const std::string log = demod.log();
  EXPECT_NE(log.find("dropped (seq_gap)"), std::string::npos) << log;
  // Each receiver's losses at shutdown: rx1's two blocks, and only those (a restart, rx5,
  // loses none).
  const std::string rx1_lost = "receiver rx1: 2 sample blocks lost in 1 gaps";
  const auto at = log.find(rx1_lost);
  ASSERT_NE(at, std::string::npos) << log;
  EXPECT_EQ(log.find("sample blocks lost"), at + rx1_lost.find("sample")) << log;
  EXPECT_EQ(log.find("sample blocks lost", at + rx1_lost.size()), std::string::npos) << log;
  EXPECT_NE(log.find("dropped (seq_restart)"), std::string::npos) << log;
  EXPECT_EQ(log.find("4294967"), std::string::npos) << "a restart logged as 2^32 lost blocks:\n" << log;
  EXPECT_NE(log.find("dropped (bad_block)"), std::string::npos) << log;
  EXPECT_NE(log.find("dropped (unseparable_rate)"), std::string::npos) << log;
}

// `vlp echo` prints what the pipeline publishes: frames of vlp-demod and raw blocks.
TEST(VlpEcho, PrintsRssFramesAndAbbreviatedSampleBlocks) {
  const int domain = 43;
  vlp::testing::NotifySocket notify("@vlp-it-" + std::to_string(::getpid()) + "-notify-echo");
  vlp::testing::Process demod({demod_exe(), "--rate-limit-factor", kFast, "--time-window-s", "0", "--map", map_path(), "--domain", std::to_string(domain)},
                              {"NOTIFY_SOCKET=" + notify.name()}, log_file("demod-echo"));
  ASSERT_TRUE(notify.wait_for("READY=1", 20s)) << demod.log();
  const std::string vlp = std::string(VLP_BIN_DIR) + "/vlp";
  const std::string d = std::to_string(domain);
  vlp::testing::Process rss({vlp, "echo", "rss", "--receiver", "rx1", "--count", "1", "--domain", d,
                             "--timeout", "30"},
                            {}, log_file("echo-rss"));
  vlp::testing::Process samples({vlp, "echo", "samples", "--count", "1", "--domain", d,
                                 "--timeout", "30"},
                                {}, log_file("echo-samples"));
  Bus bus(domain);
  ASSERT_TRUE(bus.wait_matched(20s)) << demod.log();
  // Until both have printed: each joins whenever its discovery completes.
  const Eigen::Vector3d where(2.0, 3.0, 1.25);
  BlockSource rx1("rx1", 33000.0, where, 7);
  const auto end = std::chrono::steady_clock::now() + 30s;
  std::uint32_t seq = 0;
  while ((!rss.wait(0ms) || !samples.wait(0ms)) && std::chrono::steady_clock::now() < end)
    bus.publish(rx1.next(seq++));
  const auto rs = rss.wait(1s), ss = samples.wait(1s);
  ASSERT_TRUE(rs && WIFEXITED(*rs) && WEXITSTATUS(*rs) == 0) << rss.log();
  ASSERT_TRUE(ss && WIFEXITED(*ss) && WEXITSTATUS(*ss) == 0) << samples.log();

  const auto frame = nlohmann::json::parse(rss.log());
  EXPECT_EQ(frame["receiver_id"], "rx1");
  EXPECT_EQ(frame["window_samples"], 3300);
  const auto truth = expected_rss(where);
  const vlp::RoomMap map = vlp::paper_darkroom();
  ASSERT_EQ(frame["leds"].size(), map.leds.size());
  for (std::size_t i = 0; i < map.leds.size(); ++i) {
    EXPECT_EQ(frame["leds"][i]["led_id"], map.leds[i].id);
    EXPECT_EQ(frame["leds"][i]["valid"], true);
    EXPECT_NEAR(frame["leds"][i]["rss"].get<double>(), truth[i], 0.005 * truth[i]);
  }
  const auto block = nlohmann::json::parse(samples.log());
  EXPECT_EQ(block["receiver_id"], "rx1");
  EXPECT_EQ(block["sample_count"], kBlock);
  EXPECT_EQ(block["samples_head"].size(), 8u);
  EXPECT_FALSE(block.contains("samples"));
  EXPECT_EQ(block["rss_units_per_count"], kScale);
}

// Without --count, --timeout ends `vlp echo` with 0; with --count unmet, 1.
TEST(VlpEcho, TimeoutExitCodes) {
  const std::string vlp = std::string(VLP_BIN_DIR) + "/vlp";
  vlp::testing::Process quiet({vlp, "echo", "fix", "--domain", "44", "--timeout", "0.5"}, {},
                              log_file("echo-quiet"));
  vlp::testing::Process unmet({vlp, "echo", "fix", "--domain", "44", "--timeout", "0.5", "--count", "1"},
                              {}, log_file("echo-unmet"));
  const auto q = quiet.wait(20s), u = unmet.wait(20s);
  ASSERT_TRUE(q && u);
  EXPECT_TRUE(WIFEXITED(*q) && WEXITSTATUS(*q) == 0) << quiet.log();
  EXPECT_TRUE(WIFEXITED(*u) && WEXITSTATUS(*u) == 1) << unmet.log();
  EXPECT_EQ(quiet.log(), "");
}

// Bad configuration ends the service at start-up with exit code 2 and a message that
// names file, line and key.
TEST(DemodService, RejectsUnknownConfigKeyWithFileAndLine) {
  const std::string cfg = "/tmp/vlp-it-" + std::to_string(::getpid()) + "-demod.toml";
  {
    std::ofstream out(cfg);
    out << "rate_hz = 10.0\n\n# typo\nwindow_sec = 0.2\n";
  }
  vlp::testing::Process demod({demod_exe(), "--rate-limit-factor", kFast, "--time-window-s", "0", "--map", map_path(), "--domain", "42", "--config", cfg},
                              {}, log_file("demod3"));
  const auto status = demod.wait(20s);
  ASSERT_TRUE(status.has_value());
  ASSERT_TRUE(WIFEXITED(*status));
  EXPECT_EQ(WEXITSTATUS(*status), 2);
  EXPECT_NE(demod.log().find(cfg + ":4: 'window_sec': unknown key"), std::string::npos)
      << demod.log();
  std::remove(cfg.c_str());
}

TEST(DemodService, RejectsMissingMapAndBadValues) {
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{}, "'map': is required"},
      // Values given as flags are named as the flags.
      {{"--map", map_path(), "--rate-hz", "0"}, "command line: '--rate-hz': must be finite and > 0"},
      {{"--map", map_path(), "--window", "boxcar"}, "command line: '--window': must be hann or blackman_harris"},
      {{"--map", map_path(), "--log-level", "loud"}, "command line: '--log-level'"},
  };
  int n = 0;
  for (const auto& c : cases) {
    std::vector<std::string> argv = {demod_exe(), "--domain", "42"};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    vlp::testing::Process demod(argv, {}, log_file("demod4-" + std::to_string(n++)));
    const auto status = demod.wait(20s);
    ASSERT_TRUE(status.has_value());
    EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 2) << demod.log();
    EXPECT_NE(demod.log().find(c.message), std::string::npos) << demod.log();
  }
}

}  // namespace
