// hostile_publisher: a peer on the pipeline's topics that sends well-formed data the way a
// broken or hostile one would (issue 9), for tests/integration/test_hardening and
// tools/soak. It keeps every instance registered (never unregisters), the worst case for
// the readers.
//   churn: a fresh receiver id for every sample (prefix + counter), as fast as it can or
//          at --rate per second
//   flood: one id (--id) at --rate per second
// --topic samples (SampleBlock, 330 samples at 33 kHz), rss (RssFrame, the paper
// darkroom's LED ids), both (samples and rss), or outputs (Fix and TrackState, what
// vlp-track publishes: for `vlp monitor` and vlp-web); --seconds of it, then it prints
// what it sent and exits.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "vlp/svc/dds.hpp"
#include "vlp/svc/service.hpp"

namespace {

using namespace vlp::svc;
using Clock = std::chrono::steady_clock;

// The topic's QoS with no resource limits and a short blocking time: a hostile writer
// does not bound itself, and does not wait for readers that refuse its samples.
Qos hostile_qos(TopicKind kind) {
  Qos q = topic_qos(kind);
  dds_qset_resource_limits(q.get(), DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  if (kind != TopicKind::samples) dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(1));
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
  return q;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("hostile DDS publisher for the hardening tests");
  std::string mode = "churn", topic = "both", id = "flood", prefix = "bogus-";
  double seconds = 8.0, rate = 0.0;
  int domain = -1;
  app.add_option("mode", mode, "churn or flood")->check(CLI::IsMember({"churn", "flood"}));
  app.add_option("--topic", topic, "samples, rss, both or outputs")
      ->check(CLI::IsMember({"samples", "rss", "both", "outputs"}));
  app.add_option("--id", id, "the id of flood");
  app.add_option("--prefix", prefix, "the ids of churn: prefix + counter");
  app.add_option("--seconds", seconds, "how long");
  app.add_option("--rate", rate, "samples per second per topic (0: as fast as possible)");
  app.add_option("--domain", domain, "DDS domain id");
  CLI11_PARSE(app, argc, argv);

  Participant p(domain < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(domain));
  Writer<vlp_SampleBlock> samples(p, hostile_qos(TopicKind::samples));
  Writer<vlp_RssFrame> rss(p, hostile_qos(TopicKind::rss));
  Writer<vlp_Fix> fix(p, hostile_qos(TopicKind::fix));
  Writer<vlp_TrackState> track(p, hostile_qos(TopicKind::track));
  const bool do_outputs = topic == "outputs";
  const bool do_samples = topic == "samples" || topic == "both", do_rss = topic == "rss" || topic == "both";
  std::this_thread::sleep_for(std::chrono::seconds(1));  // discovery

  std::vector<std::uint16_t> adc(330);
  for (std::size_t k = 0; k < adc.size(); ++k)
    adc[k] = static_cast<std::uint16_t>(2048 + 500 * std::sin(2 * M_PI * 1000.0 * static_cast<double>(k) / 33000.0));
  const char* leds[] = {"LED1", "LED2", "LED3", "LED4", "LED5"};
  std::vector<vlp_LedRss> led_rss(5);
  for (std::size_t i = 0; i < 5; ++i) {
    set_string(led_rss[i].led_id, leds[i]);
    led_rss[i].rss = 0.1;
    led_rss[i].valid = true;
  }

  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  const auto period = rate > 0 ? std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate))
                               : Clock::duration::zero();
  auto next = Clock::now();
  std::uint64_t n = 0, sent = 0, refused = 0;
  for (; Clock::now() < end; ++n) {
    const std::string rx = mode == "churn" ? prefix + std::to_string(n) : id;
    const std::int64_t now = realtime_ns();
    if (do_samples) {
      vlp_SampleBlock b{};
      set_string(b.receiver_id, rx);
      b.seq = static_cast<std::uint32_t>(n);
      b.sample_rate_hz = 33000.0;
      b.host_time_ns = now;
      b.rss_units_per_count = 1.0 / 4096;
      b.samples._buffer = adc.data();
      b.samples._length = b.samples._maximum = static_cast<std::uint32_t>(adc.size());
      b.samples._release = false;
      samples.write(b) ? ++sent : ++refused;
    }
    if (do_rss) {
      vlp_RssFrame f{};
      set_string(f.receiver_id, rx);
      f.window_end_time_ns = now;
      f.source_seq = static_cast<std::uint32_t>(n);
      f.sample_rate_hz = 33000.0;
      f.window_samples = 3300;
      f.leds._buffer = led_rss.data();
      f.leds._length = f.leds._maximum = 5;
      f.leds._release = false;
      rss.write(f) ? ++sent : ++refused;
    }
    if (do_outputs) {
      vlp_Fix f{};
      set_string(f.receiver_id, rx);
      f.time_ns = f.source_time_ns = now;
      f.x_m = 1.0;
      f.y_m = 1.0;
      f.hdop = 1.0;
      set_string(f.status, "ok");
      fix.write(f) ? ++sent : ++refused;
      vlp_TrackState t{};
      set_string(t.receiver_id, rx);
      t.time_ns = t.source_time_ns = now;
      t.x_m = 1.0;
      t.y_m = 1.0;
      set_string(t.status, "ok");
      track.write(t) ? ++sent : ++refused;
    }
    if (rate > 0) {
      next += period;
      std::this_thread::sleep_until(next);
    }
  }
  std::printf("hostile_publisher %s: %llu ids/frames, %llu samples sent, %llu refused\n", mode.c_str(),
              static_cast<unsigned long long>(n), static_cast<unsigned long long>(sent),
              static_cast<unsigned long long>(refused));
  return 0;
}
