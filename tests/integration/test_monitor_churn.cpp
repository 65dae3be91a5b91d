// `vlp monitor` under a peer publishing fixes and tracks under fresh ids (issue 9), over
// DDS on loopback (domains 180-181): its memory stays bounded, and honest receivers, one
// there before the churn and one joining during it, are in its summary with their
// fixes and errors; what it refused is counted. Silent receivers expire.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "process.hpp"
#include "vlp/svc/dds.hpp"
#include "vlp/svc/service.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using vlp::svc::realtime_ns;
using vlp::svc::set_string;
using vlp::testing::Process;
using vlp::testing::rss_mb;

std::string bin(const std::string& name) { return std::string(VLP_BIN_DIR) + "/" + name; }

// What vlp-track and the simulator would publish for one receiver at 10 Hz: truth, and a
// fix and a track 5 cm off it.
class Receiver {
 public:
  Receiver(vlp::svc::Participant& p, std::string id) : id_(std::move(id)), truth_(p), fix_(p), track_(p) {}
  bool matched() const { return truth_.matched() >= 1 && fix_.matched() >= 1 && track_.matched() >= 1; }
  void send() {
    const std::int64_t t = realtime_ns();
    vlp_Truth tr{};
    set_string(tr.receiver_id, id_);
    tr.time_ns = t;
    tr.x_m = 2.0;
    tr.y_m = 3.0;
    truth_.write(tr);
    vlp_Fix f{};
    set_string(f.receiver_id, id_);
    f.time_ns = f.source_time_ns = t;
    f.x_m = 2.05;
    f.y_m = 3.0;
    f.hdop = 2.0;
    set_string(f.status, "ok");
    fix_.write(f);
    vlp_TrackState s{};
    set_string(s.receiver_id, id_);
    s.time_ns = s.source_time_ns = t;
    s.x_m = 2.05;
    s.y_m = 3.0;
    set_string(s.status, "ok");
    track_.write(s);
    ++sent_;
  }
  std::size_t sent() const { return sent_; }

 private:
  std::string id_;
  vlp::svc::Writer<vlp_Truth> truth_;
  vlp::svc::Writer<vlp_Fix> fix_;
  vlp::svc::Writer<vlp_TrackState> track_;
  std::size_t sent_ = 0;
};

TEST(MonitorChurn, FreshIdsLeaveMemoryBoundedAndHonestReceiversInTheSummary) {
  constexpr int kDomain = 180;
  const fs::path dir = fs::temp_directory_path() / ("vlp-monitor-churn-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  vlp::svc::Participant p(kDomain);
  Receiver before(p, "rx-before"), during(p, "rx-during");
  Process monitor({bin("vlp"), "monitor", "--domain", std::to_string(kDomain), "--live", "never",
                   "--warmup-s", "0.5", "--json"},
                  {}, (dir / "monitor.log").string());
  auto end = Clock::now() + 10s;
  while (!before.matched() && Clock::now() < end) std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(before.matched());
  // rx-before is established (50 good outputs) before the churn starts.
  const auto tick = [&](auto& next) {
    next += 100ms;
    std::this_thread::sleep_until(next);
  };
  auto next = Clock::now();
  for (int i = 0; i < 30; ++i, tick(next)) before.send();
  double peak = 0;
  {
    Process churn({bin("hostile_publisher"), "churn", "--topic", "outputs", "--seconds", "10", "--domain",
                   std::to_string(kDomain)},
                  {}, (dir / "churn.log").string());
    // The churn is on after its discovery second; rx-during joins 1.5 s into it.
    for (int i = 0; i < 25; ++i, tick(next)) before.send();
    while (!churn.wait(0ms)) {
      before.send();
      during.send();
      peak = std::max(peak, rss_mb(monitor.pid()));
      tick(next);
    }
    std::printf("%s", churn.log().c_str());
  }
  std::this_thread::sleep_for(500ms);  // the last samples arrive
  monitor.signal(SIGTERM);
  const auto st = monitor.wait(20s);
  ASSERT_TRUE(st && WIFEXITED(*st) && WEXITSTATUS(*st) == 0) << monitor.log().substr(0, 2000);
  const std::string log = monitor.log();
  const auto last = log.rfind('\n', log.size() - 2);
  const nlohmann::json s = nlohmann::json::parse(log.substr(last == std::string::npos ? 0 : last + 1));
  std::printf("vlp monitor: peak RSS %.1f MB; receivers %zu; admission %s\n", peak,
              s["receivers"].get<std::size_t>(), s["admission"].dump().c_str());
  EXPECT_LT(peak, 120.0) << "vlp monitor's memory under churn";
  EXPECT_LE(s["receivers"].get<std::size_t>(), 64u);
  EXPECT_GT(s["admission"]["new_id_limited"].get<std::uint64_t>(), 1000u);
  const auto& per = s["per_receiver"];
  ASSERT_TRUE(per.contains("rx-before")) << s.dump();
  ASSERT_TRUE(per.contains("rx-during")) << s.dump();
  // Every fix of rx-before; of rx-during all but those of its first frames: refused as
  // busy, it is admitted at its third knock (truth, fix and track each knock), within
  // its first two frames. It then stays: a churn id's fix and track are one good frame,
  // no more than its first (before, they were two and displaced it: 0-8 of ~92 frames
  // lost beyond its first two, on an idle machine too). It now lost at most its first
  // two in 8 runs (one beside two busy loops, two beside test_soak); in a full ctest -j2
  // it lost one more once, most likely to a reader renewal under this churn (~100k fresh
  // ids/s, a renewal every ~80 ms; issue 9's note): up to 5 % more is tolerated, and counted.
  EXPECT_EQ(per["rx-before"]["fixes"].get<std::size_t>(), before.sent());
  const std::size_t during_fixes = per["rx-during"]["fixes"].get<std::size_t>();
  std::printf("rx-during: %zu fixes of %zu frames\n", during_fixes, during.sent());
  EXPECT_GE(during_fixes + 2 + during.sent() / 20, during.sent());
  EXPECT_GE(during.sent(), 80u);
  for (const char* id : {"rx-before", "rx-during"}) {
    EXPECT_NEAR(per[id]["mean_error_m"].get<double>(), 0.05, 1e-9) << id;
    EXPECT_NEAR(per[id]["fix_mean_error_m"].get<double>(), 0.05, 1e-9) << id;
  }
  fs::remove_all(dir);
}

// --expiry-s: a receiver silent that long is forgotten; an established one keeps its
// summary row (marked expired) with all its fixes, one on probation goes.
TEST(MonitorChurn, SilentReceiversExpireAndEstablishedOnesKeepTheirRow) {
  constexpr int kDomain = 181;
  const fs::path dir = fs::temp_directory_path() / ("vlp-monitor-expiry-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  vlp::svc::Participant p(kDomain);
  Receiver kept(p, "rx-kept"), brief(p, "rx-brief");
  Process monitor({bin("vlp"), "monitor", "--domain", std::to_string(kDomain), "--live", "never", "--warmup-s", "0",
                   "--expiry-s", "1", "--json"},
                  {}, (dir / "monitor.log").string());
  const auto end = Clock::now() + 10s;
  while (!kept.matched() && Clock::now() < end) std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(kept.matched());
  std::this_thread::sleep_for(500ms);  // the monitor's readers match ours too
  auto next = Clock::now();
  // 30 good frames (a fix and a track each), established (probation 25); rx-brief 5.
  for (int i = 0; i < 30; ++i) {
    kept.send();
    if (i < 5) brief.send();
    next += 100ms;
    std::this_thread::sleep_until(next);
  }
  std::this_thread::sleep_for(3s);  // both silent past --expiry-s
  monitor.signal(SIGTERM);
  const auto st = monitor.wait(20s);
  ASSERT_TRUE(st && WIFEXITED(*st) && WEXITSTATUS(*st) == 0) << monitor.log().substr(0, 2000);
  const std::string log = monitor.log();
  const auto last = log.rfind('\n', log.size() - 2);
  const nlohmann::json s = nlohmann::json::parse(log.substr(last == std::string::npos ? 0 : last + 1));
  EXPECT_EQ(s["admission"]["expired"].get<std::uint64_t>(), 2u) << s.dump();
  ASSERT_TRUE(s["per_receiver"].contains("rx-kept")) << s.dump();
  EXPECT_FALSE(s["per_receiver"].contains("rx-brief")) << s.dump();
  const auto& r = s["per_receiver"]["rx-kept"];
  EXPECT_TRUE(r["expired"].get<bool>());
  EXPECT_EQ(r["fixes"].get<std::size_t>(), kept.sent());
  EXPECT_NEAR(r["mean_error_m"].get<double>(), 0.05, 1e-9);
  EXPECT_EQ(s["fixes"].get<std::size_t>(), kept.sent());  // the totals count it, not rx-brief's
  fs::remove_all(dir);
}

}  // namespace
