// vlp echo TOPIC: prints the samples of one pipeline topic as JSON, one line each.
// Samples blocks are abbreviated (count and the first 8 values) unless --json asks for
// every field in full.
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "command.hpp"
#include "sample_json.hpp"
#include "vlp/svc/dds.hpp"

namespace {

using nlohmann::json;
using vlp::svc::get_string;
using vlp::tool::to_json;

struct EchoOptions {
  std::string topic;
  std::string receiver;
  std::size_t count = 0;  // 0: until the timeout (or forever)
  bool full = false;
  int domain = -1;
  double timeout_s = 0.0;  // 0: no timeout
};

// Returns 0 when --count samples arrived (or, without --count, when the timeout ends
// the run), 1 when the timeout came first.
template <class T>
int echo(const EchoOptions& o) {
  using namespace vlp::svc;
  Participant p(o.domain < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(o.domain));
  Reader<T> reader(p);
  ReadCondition rc(reader.get());
  WaitSet ws(p);
  ws.attach(rc.get(), 1);
  using clock = std::chrono::steady_clock;
  const std::optional<clock::time_point> deadline =
      o.timeout_s > 0 ? std::optional(clock::now() + std::chrono::duration_cast<clock::duration>(
                                                          std::chrono::duration<double>(o.timeout_s)))
                      : std::nullopt;
  std::size_t printed = 0;
  while (o.count == 0 || printed < o.count) {
    std::chrono::nanoseconds wait(-1);
    if (deadline) {
      const auto left = *deadline - clock::now();
      if (left <= clock::duration::zero()) {
        if (o.count == 0) return 0;
        std::cerr << "vlp echo: timeout after " << o.timeout_s << " s with " << printed << " of "
                  << o.count << " samples\n";
        return 1;
      }
      wait = std::chrono::duration_cast<std::chrono::nanoseconds>(left);
    }
    ws.wait(wait);
    reader.take_each([&](const T& s, const dds_sample_info_t&) {
      if (o.count != 0 && printed >= o.count) return;
      if (!o.receiver.empty() && get_string(s.receiver_id) != o.receiver) return;
      // Ids and messages are whatever a peer sent: invalid UTF-8 becomes U+FFFD, and
      // control characters are escaped by JSON itself.
      std::cout << to_json(s, o.full).dump(-1, ' ', false, json::error_handler_t::replace) << '\n'
                << std::flush;
      ++printed;
    });
  }
  return 0;
}

const std::map<std::string, int (*)(const EchoOptions&)> kTopics = {
    {"samples", &echo<vlp_SampleBlock>}, {"status", &echo<vlp_AcquireStatus>},
    {"rss", &echo<vlp_RssFrame>},        {"noise", &echo<vlp_NoiseEstimate>},
    {"fix", &echo<vlp_Fix>},             {"track", &echo<vlp_TrackState>},
    {"truth", &echo<vlp_Truth>},         {"heading", &echo<vlp_Heading>}};

std::vector<std::string> topic_names() {
  std::vector<std::string> names;
  for (const auto& [name, run] : kTopics) names.push_back(name);
  return names;
}

const vlp::tool::Registrar reg{
    "echo", "print a pipeline topic as JSON lines (DDS; honours $CYCLONEDDS_URI)",
    [](CLI::App& app) -> vlp::tool::Runner {
      auto o = std::make_shared<EchoOptions>();
      app.add_option("topic", o->topic, "samples, status, rss, noise, fix, track, truth or heading")
          ->required()
          ->check(CLI::IsMember(topic_names()));
      app.add_option("--receiver", o->receiver, "only this receiver id");
      app.add_option("--count", o->count, "stop after this many samples (exit 1 if the timeout "
                                          "comes first)");
      app.add_flag("--json", o->full, "every field in full (sample values, Allan curve)");
      app.add_option("--domain", o->domain, "DDS domain id; -1: the one of $CYCLONEDDS_URI")
          ->capture_default_str();
      app.add_option("--timeout", o->timeout_s, "give up after this many seconds (0: never)")
          ->check(CLI::NonNegativeNumber);
      return [o]() { return kTopics.at(o->topic)(*o); };
    }};

}  // namespace
