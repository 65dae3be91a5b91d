// vlp-security-probe: one DDS participant, configured only by $CYCLONEDDS_URI (plain, or
// with the DDS Security credentials of some identity), that tries one thing on a vlp
// topic for --seconds and prints what happened as one JSON object. Used by
// tests/integration/test_security.sh to play the outsider and the over-reaching
// consumer against the secured pipeline:
//
//   vlp-security-probe --domain D --seconds S read TOPIC     count samples, per receiver
//   vlp-security-probe --domain D --seconds S write TOPIC    publish forged samples
//   vlp-security-probe --domain D --seconds S discover       list what discovery shows
//
// TOPIC is samples, status, rss, noise, fix, track or truth. A refused participant,
// topic, reader or writer is a result ("participant": "refused: ..."), not an error:
// the exit status is 0 whenever the probe ran, 1 on another DDS error, 2 on a usage
// error. `read` also reports, per receiver, the gaps in source_time_ns (fix, track) and
// the breaks in source_seq (rss), which tests/integration/test_multihost.sh uses to
// count the windows a link cut cost.
//
// Forged samples carry receiver_id "forged" and impossible values (x = 99 m, sigma
// 1e-9, ...), so a reader that got one can tell.
#include <dds/dds.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "vlp/svc/dds.hpp"

namespace {

using nlohmann::json;
using vlp::svc::DdsError;
using vlp::svc::get_string;
using vlp::svc::set_string;
using Clock = std::chrono::steady_clock;

constexpr const char* kForged = "forged";

void forge(vlp_SampleBlock& s, std::uint32_t i) {
  s.seq = i;
  s.sample_rate_hz = 33000.0;
}
void forge(vlp_AcquireStatus& s, std::uint32_t) { s.connected = true; }
void forge(vlp_RssFrame& s, std::uint32_t i) {
  s.source_seq = i;
  s.sample_rate_hz = 33000.0;
}
void forge(vlp_NoiseEstimate& s, std::uint32_t) {
  set_string(s.led_id, "L1");
  s.sigma = 1e-9;
  s.ok = true;
}
void forge(vlp_Fix& s, std::uint32_t) {
  s.x_m = 99.0;
  s.y_m = 99.0;
  set_string(s.status, "ok");
}
void forge(vlp_TrackState& s, std::uint32_t) {
  s.x_m = 99.0;
  s.y_m = 99.0;
  set_string(s.status, "ok");
}
void forge(vlp_Truth& s, std::uint32_t) { s.x_m = 99.0; }
void forge(vlp_Heading& s, std::uint32_t k) { s.heading_rad = 0.1 * k; }

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

template <class T>
void stamp(T& s) {
  if constexpr (requires { s.time_ns; }) s.time_ns = now_ns();
  if constexpr (requires { s.source_time_ns; }) s.source_time_ns = now_ns();
  if constexpr (requires { s.host_time_ns; }) s.host_time_ns = now_ns();
  if constexpr (requires { s.window_end_time_ns; }) s.window_end_time_ns = now_ns();
}

std::string refused(const DdsError& e) { return std::string("refused: ") + e.what(); }

// Per receiver, the intervals between consecutive source times (window ends, for fixes
// and tracks) that exceed 1.5 times their median: where windows are missing.
json source_gaps(const std::map<std::string, std::vector<std::int64_t>>& times) {
  json out = json::object();
  for (const auto& [id, t] : times) {
    std::vector<double> d;
    for (std::size_t i = 1; i < t.size(); ++i) d.push_back(static_cast<double>(t[i] - t[i - 1]) / 1e6);
    if (d.empty()) continue;
    std::vector<double> sorted = d;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                     sorted.end());
    const double median = sorted[sorted.size() / 2];
    json gaps = json::array();
    for (double x : d)
      if (x > 1.5 * median) gaps.push_back(x);
    out[id] = {{"median_interval_ms", median}, {"gaps_ms", gaps}};
  }
  return out;
}

// Per receiver (RSS frames), the most common step of source_seq between consecutive
// frames (the blocks per window) and every step that differs from it.
json seq_breaks(const std::map<std::string, std::vector<std::uint32_t>>& seqs) {
  json out = json::object();
  for (const auto& [id, q] : seqs) {
    std::map<std::uint32_t, std::size_t> steps;
    for (std::size_t i = 1; i < q.size(); ++i) ++steps[q[i] - q[i - 1]];
    if (steps.empty()) continue;
    const auto mode = std::max_element(steps.begin(), steps.end(), [](const auto& a, const auto& b) {
                        return a.second < b.second;
                      })->first;
    json breaks = json::array();
    for (std::size_t i = 1; i < q.size(); ++i)
      if (q[i] - q[i - 1] != mode) breaks.push_back({{"from", q[i - 1]}, {"to", q[i]}});
    out[id] = {{"step", mode}, {"breaks", breaks}, {"first", q.front()}, {"last", q.back()}};
  }
  return out;
}

template <class T>
void read_topic(const vlp::svc::Participant& p, double seconds, json& out) {
  std::unique_ptr<vlp::svc::Reader<T>> reader;
  try {
    reader = std::make_unique<vlp::svc::Reader<T>>(p);
  } catch (const DdsError& e) {
    out["reader"] = refused(e);
    return;
  }
  out["reader"] = "ok";
  std::map<std::string, std::uint64_t> per_receiver;
  std::map<std::string, std::vector<std::int64_t>> source_times;
  std::map<std::string, std::vector<std::uint32_t>> source_seqs;
  std::uint64_t n = 0, max_matched = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    n += reader->take_each([&](const T& s, const dds_sample_info_t&) {
      const std::string id(get_string(s.receiver_id));
      ++per_receiver[id];
      if constexpr (requires { s.source_time_ns; }) source_times[id].push_back(s.source_time_ns);
      if constexpr (requires { s.source_seq; }) source_seqs[id].push_back(s.source_seq);
    });
    max_matched = std::max<std::uint64_t>(max_matched, reader->matched());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  out["samples"] = n;
  out["per_receiver"] = per_receiver;
  out["forged_samples"] = per_receiver.count(kForged) ? per_receiver[kForged] : 0;
  out["max_matched_writers"] = max_matched;
  if constexpr (requires(T s) { s.source_time_ns; }) out["source_gaps"] = source_gaps(source_times);
  if constexpr (requires(T s) { s.source_seq; }) out["seq_breaks"] = seq_breaks(source_seqs);
}

template <class T>
void write_topic(const vlp::svc::Participant& p, double seconds, json& out) {
  std::unique_ptr<vlp::svc::Writer<T>> writer;
  try {
    writer = std::make_unique<vlp::svc::Writer<T>>(p);
  } catch (const DdsError& e) {
    out["writer"] = refused(e);
    return;
  }
  out["writer"] = "ok";
  T s{};
  set_string(s.receiver_id, kForged);
  std::uint64_t written = 0, failed = 0, max_matched = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  for (std::uint32_t i = 0; Clock::now() < end; ++i) {
    forge(s, i);
    stamp(s);
    try {
      (writer->write(s) ? written : failed) += 1;
    } catch (const DdsError&) {
      ++failed;
    }
    max_matched = std::max<std::uint64_t>(max_matched, writer->matched());
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  out["written"] = written;
  out["write_failures"] = failed;
  out["max_matched_readers"] = max_matched;
}

std::string guid_string(const dds_guid_t& g) {
  static const char* hex = "0123456789abcdef";
  std::string s;
  for (unsigned char b : g.v) {
    s += hex[b >> 4];
    s += hex[b & 15];
  }
  return s;
}

std::string prefix_of(const dds_guid_t& g) { return guid_string(g).substr(0, 24); }

// Remote participants and endpoints seen on the builtin discovery topics.
void discover(const vlp::svc::Participant& p, double seconds, json& out) {
  dds_guid_t self{};
  vlp::svc::check(dds_get_guid(p.get(), &self), "dds_get_guid");
  const std::string own = prefix_of(self);
  vlp::svc::Entity parts(vlp::svc::check(
      dds_create_reader(p.get(), DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr),
      "dds_create_reader(DCPSParticipant)"));
  vlp::svc::Entity pubs(vlp::svc::check(
      dds_create_reader(p.get(), DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr),
      "dds_create_reader(DCPSPublication)"));
  vlp::svc::Entity subs(vlp::svc::check(
      dds_create_reader(p.get(), DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr),
      "dds_create_reader(DCPSSubscription)"));
  std::set<std::string> participants, publications, subscriptions, topics;
  auto take_endpoints = [&](dds_entity_t reader, std::set<std::string>& into) {
    void* buf[16] = {};
    dds_sample_info_t info[16];
    dds_return_t n;
    while ((n = dds_take(reader, buf, info, 16, 16)) > 0) {
      for (dds_return_t i = 0; i < n; ++i) {
        if (!info[i].valid_data) continue;
        const auto* e = static_cast<const dds_builtintopic_endpoint_t*>(buf[i]);
        if (prefix_of(e->participant_key) == own) continue;
        into.insert(guid_string(e->key));
        topics.insert(e->topic_name);
      }
      dds_return_loan(reader, buf, n);
    }
  };
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    void* buf[16] = {};
    dds_sample_info_t info[16];
    dds_return_t n;
    while ((n = dds_take(parts.get(), buf, info, 16, 16)) > 0) {
      for (dds_return_t i = 0; i < n; ++i) {
        if (!info[i].valid_data) continue;
        const auto* q = static_cast<const dds_builtintopic_participant_t*>(buf[i]);
        if (prefix_of(q->key) != own) participants.insert(guid_string(q->key));
      }
      dds_return_loan(parts.get(), buf, n);
    }
    take_endpoints(pubs.get(), publications);
    take_endpoints(subs.get(), subscriptions);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  out["participants"] = participants.size();
  out["publications"] = publications.size();
  out["subscriptions"] = subscriptions.size();
  json t = json::array();
  for (const auto& name : topics)
    if (name.rfind("DCPS", 0) != 0) t.push_back(name);
  out["topics"] = t;
}

template <class F>
bool dispatch(const std::string& topic, F&& f) {
  if (topic == "samples") return f(vlp_SampleBlock{}), true;
  if (topic == "status") return f(vlp_AcquireStatus{}), true;
  if (topic == "rss") return f(vlp_RssFrame{}), true;
  if (topic == "noise") return f(vlp_NoiseEstimate{}), true;
  if (topic == "fix") return f(vlp_Fix{}), true;
  if (topic == "track") return f(vlp_TrackState{}), true;
  if (topic == "truth") return f(vlp_Truth{}), true;
  if (topic == "heading") return f(vlp_Heading{}), true;
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vlp-security-probe: try to read, write or discover as this participant"};
  int domain = -1;
  double seconds = 5.0;
  std::string mode, topic;
  app.add_option("--domain", domain, "DDS domain id (default: that of $CYCLONEDDS_URI)");
  app.add_option("--seconds", seconds, "how long to try")->check(CLI::PositiveNumber);
  app.add_option("mode", mode, "read, write or discover")
      ->required()
      ->check(CLI::IsMember({"read", "write", "discover"}));
  app.add_option("topic", topic, "samples, status, rss, noise, fix, track or truth");
  CLI11_PARSE(app, argc, argv);
  const bool known = dispatch(topic, [](auto) {});
  if (mode != "discover" && !known) {
    std::cerr << "vlp-security-probe: " << mode << " needs a topic (samples, status, rss, "
              << "noise, fix, track, truth), got '" << topic << "'\n";
    return 2;
  }

  json out{{"mode", mode}};
  if (!topic.empty()) out["topic"] = topic;
  try {
    std::unique_ptr<vlp::svc::Participant> p;
    try {
      p = std::make_unique<vlp::svc::Participant>(domain < 0 ? DDS_DOMAIN_DEFAULT
                                                             : static_cast<dds_domainid_t>(domain));
    } catch (const DdsError& e) {
      out["participant"] = refused(e);
      std::cout << out.dump() << std::endl;
      return 0;
    }
    out["participant"] = "ok";
    if (mode == "discover") {
      discover(*p, seconds, out);
    } else {
      dispatch(topic, [&](auto sample) {
        using T = decltype(sample);
        if (mode == "read")
          read_topic<T>(*p, seconds, out);
        else
          write_topic<T>(*p, seconds, out);
      });
    }
  } catch (const std::exception& e) {
    out["error"] = e.what();
    std::cout << out.dump() << std::endl;
    return 1;
  }
  std::cout << out.dump() << std::endl;
  return 0;
}
