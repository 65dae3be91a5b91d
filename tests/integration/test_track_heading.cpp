// vlp-track turns a receiver's estimated tilt with its carrier's heading (vlp/v2/heading,
// issue 6), over DDS on loopback (domain 185). Two receivers send the same RSS of a
// receiver tilted on a cart that goes round a square, stopping and turning at each
// corner; only one of them is told the cart's heading. Its track is closer to the truth
// (as Tracker.TiltTurnsWithTheCarrierWhenToldItsTurns in libvlp). Headings of a receiver
// vlp-track does not know, not finite or older than the last are dropped and counted.
// A map that gives model_tilt_error has the headings used without --tilt estimate.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "process.hpp"
#include "rss_frame.hpp"
#include "vlp/eval.hpp"
#include "vlp/lambertian.hpp"
#include "vlp/map.hpp"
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
using vlp::testing::rss_frame;

constexpr int kDomain = 185;
const double kLapS = vlp::track_path_lap_s(vlp::TrackPath::stop_and_go);

// Stop and go round a 3 m square (vlp/eval.hpp); the cart's heading is that of the side
// it is on.
Eigen::Vector2d stop_and_go(double t) { return vlp::track_path_position(vlp::TrackPath::stop_and_go, t); }
double heading(double t) { return std::min(3, static_cast<int>(std::fmod(t, kLapS) / 5.0)) * std::numbers::pi / 2.0; }

TEST(TrackHeading, TheToldReceiversTiltTurnsWithItsCart) {
  const fs::path dir = fs::temp_directory_path() / ("vlp-track-heading-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  Process track({std::string(VLP_BIN_DIR) + "/vlp-track", "--domain", std::to_string(kDomain), "--map",
                 std::string(VLP_SOURCE_DIR) + "/deploy/maps/paper-darkroom.toml", "--tilt", "estimate", "--receivers",
                 "rx-told", "--receivers", "rx-blind"},
                {}, (dir / "track.log").string());
  vlp::svc::Participant p(kDomain);
  vlp::svc::Writer<vlp_RssFrame> rss_out(p);
  vlp::svc::Writer<vlp_NoiseEstimate> noise_out(p);
  vlp::svc::Writer<vlp_Heading> heading_out(p);
  vlp::svc::Reader<vlp_TrackState> track_in(p);
  const auto end = Clock::now() + 10s;
  while ((rss_out.matched() < 1 || heading_out.matched() < 1 || noise_out.matched() < 1 || track_in.matched() < 1) &&
         Clock::now() < end)
    std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(rss_out.matched() >= 1 && heading_out.matched() >= 1 && noise_out.matched() >= 1 &&
              track_in.matched() >= 1)
      << track.log();

  const vlp::RoomMap map = vlp::paper_darkroom();
  const Eigen::VectorXd sigma = (Eigen::VectorXd(5) << 0.0004, 0.001, 0.0002, 0.002, 0.0006).finished();
  const auto send_heading = [&](const char* rx, double h, std::int64_t t_ns) {
    vlp_Heading s{};
    set_string(s.receiver_id, rx);
    s.time_ns = t_ns;
    s.heading_rad = h;
    return heading_out.write(s);
  };
  // Dropped and counted: a receiver vlp-track has not heard of, a heading that is not a
  // number (taken before the next one of its receiver: the topic keeps the latest only).
  ASSERT_TRUE(send_heading("rx-unknown", 0.0, realtime_ns()));
  ASSERT_TRUE(send_heading("rx-told", std::nan(""), realtime_ns()));
  std::this_thread::sleep_for(500ms);
  for (const char* rx : {"rx-told", "rx-blind"})
    for (std::size_t i = 0; i < map.leds.size(); ++i) {  // the noise vlp-allan would publish
      vlp_NoiseEstimate e{};
      set_string(e.receiver_id, rx);
      set_string(e.led_id, map.leds[i].id);
      e.sigma = sigma[static_cast<Eigen::Index>(i)];
      e.ok = true;
      e.sample_count = 10000;
      ASSERT_TRUE(noise_out.write(e));
    }
  std::this_thread::sleep_for(300ms);  // the noise estimates make both receivers known

  // Three laps of frames 0.1 s apart, stamped from 60 s ago so that they can go at 20/s
  // (vlp-track accepts 25/s); each after the heading the cart had then. Both receivers
  // see the same RSS.
  const Eigen::Vector2d cart_tilt(0.0, -0.1);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<vlp_LedRss> leds(map.leds.size());
  const std::int64_t t0_ns = realtime_ns() - 60'000'000'000;
  std::map<std::int64_t, Eigen::Vector2d> truth;
  std::map<std::string, std::map<std::int64_t, Eigen::Vector2d>> tracks;
  const auto drain = [&] {
    track_in.take_each([&](const vlp_TrackState& s, const dds_sample_info_t&) {
      tracks[std::string(get_string(s.receiver_id))][s.source_time_ns] = {s.x_m, s.y_m};
    });
  };
  auto next = Clock::now();
  for (int k = 0; k * 0.1 <= 3.0 * kLapS; ++k) {
    const double t = k * 0.1;
    const Eigen::Vector2d pos = stop_and_go(std::fmod(t, kLapS));
    const Eigen::Vector2d w = Eigen::Rotation2Dd(heading(t)).toRotationMatrix() * cart_tilt;
    const Eigen::Vector3d normal = vlp::slope_normal(w.x(), w.y());
    for (std::size_t i = 0; i < map.leds.size(); ++i) {
      set_string(leds[i].led_id, map.leds[i].id);
      leds[i].rss = vlp::rss(map.leds[i], map.receiver.lambertian_order, {pos.x(), pos.y(), map.receiver.height_m},
                             normal) +
                    sigma[static_cast<Eigen::Index>(i)] * g(rng);
      leds[i].valid = true;
    }
    const std::int64_t t_ns = t0_ns + static_cast<std::int64_t>(k) * 100'000'000;
    truth[t_ns] = pos;
    // On an origin of its own: only changes count. Taken before the frame, mostly.
    ASSERT_TRUE(send_heading("rx-told", heading(t) + 1.0, realtime_ns()));
    std::this_thread::sleep_for(2ms);
    if (k == 10) {  // one stamped before the last: dropped
      std::this_thread::sleep_for(20ms);
      ASSERT_TRUE(send_heading("rx-told", heading(t) + 1.0, realtime_ns() - 10'000'000'000));
      std::this_thread::sleep_for(20ms);
    }
    for (const char* rx : {"rx-told", "rx-blind"}) ASSERT_TRUE(rss_out.write(rss_frame(rx, t_ns, leds)));
    next += 50ms;
    while (Clock::now() < next) {
      drain();
      std::this_thread::sleep_for(5ms);
    }
  }
  const auto tail = Clock::now() + 1s;
  while (Clock::now() < tail) {
    drain();
    std::this_thread::sleep_for(10ms);
  }
  track.signal(SIGTERM);
  const auto st = track.wait(10s);
  ASSERT_TRUE(st && WIFEXITED(*st) && WEXITSTATUS(*st) == 0) << track.log();
  const std::string log = track.log();
  fs::remove_all(dir);

  // Judged after the first lap, as in libvlp's test (0.85 of the error when written).
  std::map<std::string, double> mean;
  for (const char* rx : {"rx-told", "rx-blind"}) {
    double sum = 0.0;
    int n = 0;
    for (const auto& [t_ns, xy] : tracks[rx]) {
      if (t_ns < t0_ns + static_cast<std::int64_t>(kLapS * 1e9)) continue;
      sum += (xy - truth.at(t_ns)).norm();
      ++n;
    }
    EXPECT_GE(n, 350) << rx << " tracks after the first lap";
    mean[rx] = sum / std::max(n, 1);
  }
  std::printf("mean track error after the first lap: told the heading %.4f m, not told %.4f m\n", mean["rx-told"],
              mean["rx-blind"]);
  EXPECT_LT(mean["rx-told"], 0.9 * mean["rx-blind"]);
  EXPECT_NE(log.find("rx-told: carrier heading arrives"), std::string::npos) << log;
  EXPECT_NE(log.find("dropped (heading_unknown_receiver): 1 in total"), std::string::npos) << log;
  EXPECT_NE(log.find("dropped (bad_heading): 1 in total"), std::string::npos) << log;
  EXPECT_NE(log.find("dropped (heading_out_of_order): 1 in total"), std::string::npos) << log;
}

// A map that gives the receiver's model_tilt_error (a calibrated map) has the tilt
// estimated without --tilt estimate (tracker_config_for): vlp-track says so at start-up
// and uses the headings, which it dropped as heading_unused before (domain 186).
TEST(TrackHeading, AMapsTiltErrorHasTheHeadingsUsed) {
  const fs::path dir = fs::temp_directory_path() / ("vlp-track-heading-map-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  {
    std::ifstream in(std::string(VLP_SOURCE_DIR) + "/deploy/maps/paper-darkroom.toml");
    std::ofstream out(dir / "room.toml");
    for (std::string line; std::getline(in, line);) {
      out << line << "\n";
      if (line == "[receiver]") out << "model_tilt_error = 0.1\n";
    }
  }
  Process track({std::string(VLP_BIN_DIR) + "/vlp-track", "--domain", "186", "--map", (dir / "room.toml").string(),
                 "--receivers", "rx"},
                {}, (dir / "track.log").string());
  vlp::svc::Participant p(186);
  vlp::svc::Writer<vlp_RssFrame> rss_out(p);
  vlp::svc::Writer<vlp_Heading> heading_out(p);
  const auto end = Clock::now() + 10s;
  while ((rss_out.matched() < 1 || heading_out.matched() < 1) && Clock::now() < end) std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(rss_out.matched() >= 1 && heading_out.matched() >= 1) << track.log();

  const vlp::RoomMap map = vlp::paper_darkroom();
  std::vector<vlp_LedRss> leds(map.leds.size());
  const std::int64_t t0_ns = realtime_ns() - 10'000'000'000;
  for (int k = 0; k < 4; ++k) {
    if (k == 2) {  // the receiver is known from its first frames; its cart turns
      vlp_Heading h{};
      set_string(h.receiver_id, "rx");
      h.time_ns = realtime_ns();
      h.heading_rad = 0.5;
      ASSERT_TRUE(heading_out.write(h));
      std::this_thread::sleep_for(100ms);
    }
    for (std::size_t i = 0; i < map.leds.size(); ++i) {
      set_string(leds[i].led_id, map.leds[i].id);
      leds[i].rss = vlp::rss(map.leds[i], map.receiver.lambertian_order, {2.0, 2.5, map.receiver.height_m});
      leds[i].valid = true;
    }
    ASSERT_TRUE(rss_out.write(rss_frame("rx", t0_ns + static_cast<std::int64_t>(k) * 100'000'000, leds)));
    std::this_thread::sleep_for(100ms);
  }
  std::this_thread::sleep_for(300ms);
  track.signal(SIGTERM);
  const auto st = track.wait(10s);
  ASSERT_TRUE(st && WIFEXITED(*st) && WEXITSTATUS(*st) == 0) << track.log();
  const std::string log = track.log();
  fs::remove_all(dir);
  EXPECT_NE(log.find("tilt estimate (sigma 0.1, the map's model_tilt_error)"), std::string::npos) << log;
  EXPECT_NE(log.find("rx: carrier heading arrives"), std::string::npos) << log;
  EXPECT_EQ(log.find("heading_unused"), std::string::npos) << log;
}

}  // namespace
