#include "recorded_topics.hpp"

#include <stdexcept>

#include "sample_json.hpp"
#include "vlp/svc/topics.hpp"

namespace vlp::tool {

namespace {

template <class T>
RecordedTopic entry(std::string_view short_name) {
  return {svc::TopicInfo<T>::kind, short_name, svc::TopicInfo<T>::name,
          &svc::TopicInfo<T>::descriptor(),
          [](const void* s, bool full) { return to_json(*static_cast<const T*>(s), full); }};
}

}  // namespace

const std::vector<RecordedTopic>& recorded_topics() {
  static const std::vector<RecordedTopic> all = {
      entry<vlp_SampleBlock>("samples"), entry<vlp_AcquireStatus>("status"),
      entry<vlp_RssFrame>("rss"),        entry<vlp_NoiseEstimate>("noise"),
      entry<vlp_Fix>("fix"),             entry<vlp_TrackState>("track"),
      entry<vlp_Truth>("truth"),         entry<vlp_Heading>("heading")};
  return all;
}

const RecordedTopic* find_recorded_topic(std::string_view name) {
  for (const auto& t : recorded_topics())
    if (t.name == name || t.short_name == name) return &t;
  return nullptr;
}

std::vector<const RecordedTopic*> select_topics(const std::vector<std::string>& names) {
  std::vector<const RecordedTopic*> out;
  const auto add = [&](const RecordedTopic* t) {
    for (const auto* o : out)
      if (o == t) return;
    out.push_back(t);
  };
  for (const auto& item : names) {
    std::string_view rest = item;
    while (!rest.empty()) {
      const auto comma = rest.find(',');
      const std::string_view name = rest.substr(0, comma);
      rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 1);
      if (name.empty()) continue;
      const RecordedTopic* t = find_recorded_topic(name);
      if (!t) {
        std::string known;
        for (const auto& k : recorded_topics()) known += (known.empty() ? "" : ", ") + std::string(k.short_name);
        throw std::invalid_argument("unknown topic '" + std::string(name) + "' (known: " + known +
                                    ", or their full names vlp/v2/...)");
      }
      add(t);
    }
  }
  if (out.empty())
    for (const auto& t : recorded_topics()) out.push_back(&t);
  return out;
}

}  // namespace vlp::tool
