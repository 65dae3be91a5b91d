// vlp record -o FILE [--topics LIST] [--seconds S]: pipeline topics into an MCAP file
// (CDR payloads as they came off the wire, schema = idl/vlp.idl as "omgidl"), the
// container ROS 2 bags and Foxglove use. Samples are taken as serialized data
// (dds_takecdr): nothing is decoded or re-encoded, so a replay publishes the very
// bytes that were recorded.
//
// Timing: log_time is when the recorder took the sample, publish_time the writer's
// source timestamp. Samples taken in one wake-up are written in publish_time order,
// so the file keeps the order in which the pipeline produced them (an RSS frame
// before the noise estimate computed from it) even when the recorder was late.
#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "command.hpp"
#include "interrupts.hpp"
#include "recorded_topics.hpp"
#include "vlp/mcap.hpp"
#include "vlp/svc/dds.hpp"

namespace {

using vlp::svc::check;
using vlp::svc::Entity;

struct RecordOptions {
  std::string output;
  std::vector<std::string> topics;
  double seconds = 0.0;  // 0: until SIGINT/SIGTERM
  int domain = -1;
};

// The topic's own QoS (so that every writer of the pipeline matches), with a deep
// history: the recorder must not lose samples to keep-last while it writes the file.
vlp::svc::Qos recorder_qos(vlp::svc::TopicKind kind) {
  vlp::svc::Qos q = vlp::svc::topic_qos(kind);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1000);
  dds_qset_resource_limits(q.get(), DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  return q;
}

struct Source {
  const vlp::tool::RecordedTopic* topic;
  Entity dds_topic;
  Entity reader;
  std::unique_ptr<vlp::svc::ReadCondition> ready;
  std::uint16_t channel = 0;
  std::uint32_t sequence = 0;
  std::uint64_t count = 0;
};

struct Taken {
  Source* source;
  std::uint64_t publish_time;
  std::string data;
};

// Takes every serialized sample the reader holds (valid data only: disposals and
// unregistrations carry no sample).
void take_all(Source& s, std::vector<Taken>& out) {
  constexpr std::uint32_t batch = 64;
  for (;;) {
    ddsi_serdata* buf[batch] = {};
    dds_sample_info_t info[batch];
    const dds_return_t n = check(dds_takecdr(s.reader.get(), buf, batch, info, DDS_ANY_STATE), "dds_takecdr");
    for (dds_return_t i = 0; i < n; ++i) {
      if (info[i].valid_data) {
        std::string bytes(ddsi_serdata_size(buf[i]), '\0');
        ddsi_serdata_to_ser(buf[i], 0, bytes.size(), bytes.data());
        out.push_back({&s, static_cast<std::uint64_t>(std::max<dds_time_t>(0, info[i].source_timestamp)),
                       std::move(bytes)});
      }
      ddsi_serdata_unref(buf[i]);
    }
    if (n < static_cast<dds_return_t>(batch)) return;
  }
}

std::uint64_t now_ns() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}

int record(const RecordOptions& o) {
  const auto topics = vlp::tool::select_topics(o.topics);
  std::ofstream out(o.output, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(o.output + ": cannot create");

  vlp::tool::Interrupts interrupts;  // before DDS creates its threads
  vlp::svc::Participant participant(o.domain < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(o.domain));
  vlp::svc::GuardCondition stop(participant);
  const vlp::tool::InterruptHandler on_signal(interrupts, [&stop] { stop.trigger(); });

  vlp::mcap::Writer writer(out, {"", "vlp record", 1 << 20});
  // One schema for all: the whole IDL, each type named by its fully qualified name.
  std::map<std::string_view, std::uint16_t> schema_of;
  std::vector<std::unique_ptr<Source>> sources;
  vlp::svc::WaitSet waitset(participant);
  waitset.attach(stop.get(), -1);
  for (const auto* t : topics) {
    auto s = std::make_unique<Source>();
    s->topic = t;
    auto& schema = schema_of[t->type_name()];
    if (schema == 0)
      schema = writer.add_schema(std::string(t->type_name()), "omgidl", std::string(vlp::tool::vlp_idl_text()));
    s->channel = writer.add_channel(schema, std::string(t->name), "cdr");
    const vlp::svc::Qos q = recorder_qos(t->kind);
    s->dds_topic = Entity(check(dds_create_topic(participant.get(), t->descriptor, std::string(t->name).c_str(),
                                                 vlp::svc::topic_qos(t->kind).get(), nullptr),
                                "dds_create_topic"));
    s->reader = Entity(check(dds_create_reader(participant.get(), s->dds_topic.get(), q.get(), nullptr),
                             "dds_create_reader"));
    s->ready = std::make_unique<vlp::svc::ReadCondition>(s->reader.get());
    waitset.attach(s->ready->get(), static_cast<dds_attach_t>(sources.size()));
    sources.push_back(std::move(s));
  }
  writer.flush();
  std::cerr << "vlp record: " << o.output << ": recording " << topics.size() << " topic"
            << (topics.size() == 1 ? "" : "s")
            << (o.seconds > 0 ? " for " + nlohmann::json(o.seconds).dump() + " s" : std::string(" until Ctrl-C"))
            << "\n";

  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  const auto deadline = start + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(o.seconds));
  auto last_flush = start;
  std::vector<Taken> taken;
  while (!interrupts.fired()) {
    std::chrono::nanoseconds wait(-1);
    if (o.seconds > 0) {
      const auto left = deadline - clock::now();
      if (left <= clock::duration::zero()) break;
      wait = std::chrono::duration_cast<std::chrono::nanoseconds>(left);
    }
    waitset.wait(wait);
    const std::uint64_t log_time = now_ns();
    taken.clear();
    for (auto& s : sources) take_all(*s, taken);
    std::stable_sort(taken.begin(), taken.end(),
                     [](const Taken& a, const Taken& b) { return a.publish_time < b.publish_time; });
    for (auto& t : taken) {
      writer.write({t.source->channel, t.source->sequence++, log_time, t.publish_time, t.data});
      ++t.source->count;
    }
    if (clock::now() - last_flush >= std::chrono::seconds(1)) {
      writer.flush();  // a killed recorder loses at most the last second
      last_flush = clock::now();
    }
  }
  writer.finish();
  out.close();
  if (!out) throw std::runtime_error(o.output + ": write failed");

  nlohmann::json summary = {{"file", o.output},
                            {"seconds", std::chrono::duration<double>(clock::now() - start).count()},
                            {"messages", writer.message_count()},
                            {"bytes", writer.bytes_written()}};
  nlohmann::json per_topic = nlohmann::json::object();
  for (const auto& s : sources) per_topic[std::string(s->topic->name)] = s->count;
  summary["topics"] = per_topic;
  std::cout << summary.dump() << "\n";
  return 0;
}

const vlp::tool::Registrar reg{
    "record", "record pipeline topics into an MCAP file (DDS; honours $CYCLONEDDS_URI)",
    [](CLI::App& app) -> vlp::tool::Runner {
      auto o = std::make_shared<RecordOptions>();
      app.add_option("-o,--output", o->output, "MCAP file to write")->required();
      app.add_option("--topics", o->topics,
                     "comma-separated topics (samples, status, rss, noise, fix, track, truth, heading or "
                     "vlp/v2/...); default: all")
          ->delimiter(',');
      app.add_option("--seconds", o->seconds, "stop after this many seconds (0: at Ctrl-C / SIGTERM)")
          ->check(CLI::NonNegativeNumber);
      app.add_option("--domain", o->domain, "DDS domain id; -1: the one of $CYCLONEDDS_URI")
          ->capture_default_str();
      return [o]() { return record(*o); };
    }};

}  // namespace
