#pragma once
// The pipeline's topics: for each IDL type its topic name (versioned, see idl/vlp.idl)
// and QoS kind. docs/topics.md is the human-readable form of this table.
#include <dds/dds.h>

#include <string_view>

#include "vlp.h"

namespace vlp::svc {

enum class TopicKind { samples, status, rss, noise, fix, track, truth, heading };

std::string_view to_string(TopicKind k);

template <class T>
struct TopicInfo;

#define VLP_SVC_TOPIC(Type, Kind, Name)                                              \
  template <>                                                                        \
  struct TopicInfo<Type> {                                                           \
    static constexpr TopicKind kind = TopicKind::Kind;                               \
    static constexpr const char* name = Name;                                        \
    static const dds_topic_descriptor_t& descriptor() { return Type##_desc; }        \
  };
VLP_SVC_TOPIC(vlp_SampleBlock, samples, vlp_TOPIC_SAMPLES)
VLP_SVC_TOPIC(vlp_AcquireStatus, status, vlp_TOPIC_STATUS)
VLP_SVC_TOPIC(vlp_RssFrame, rss, vlp_TOPIC_RSS)
VLP_SVC_TOPIC(vlp_NoiseEstimate, noise, vlp_TOPIC_NOISE)
VLP_SVC_TOPIC(vlp_Fix, fix, vlp_TOPIC_FIX)
VLP_SVC_TOPIC(vlp_TrackState, track, vlp_TOPIC_TRACK)
VLP_SVC_TOPIC(vlp_Truth, truth, vlp_TOPIC_TRUTH)
VLP_SVC_TOPIC(vlp_Heading, heading, vlp_TOPIC_HEADING)
#undef VLP_SVC_TOPIC

// Bounded IDL strings are char arrays: copy truncating (always NUL-terminated), read
// up to the first NUL.
template <std::size_t N>
void set_string(char (&dst)[N], std::string_view src) {
  const std::size_t n = src.size() < N - 1 ? src.size() : N - 1;
  src.copy(dst, n);
  dst[n] = '\0';
}

template <std::size_t N>
std::string_view get_string(const char (&src)[N]) {
  std::size_t n = 0;
  while (n < N && src[n] != '\0') ++n;
  return {src, n};
}

}  // namespace vlp::svc
