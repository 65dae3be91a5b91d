#include "vlp/svc/qos.hpp"

#include <new>
#include <stdexcept>

// The reasons for each choice are in docs/topics.md; keep the two in step.
namespace vlp::svc {

Qos::Qos() : q_(dds_create_qos()) {
  if (!q_) throw std::bad_alloc();
}

Qos::~Qos() {
  if (q_) dds_delete_qos(q_);
}

Qos& Qos::operator=(Qos&& other) noexcept {
  if (this != &other) {
    if (q_) dds_delete_qos(q_);
    q_ = other.q_;
    other.q_ = nullptr;
  }
  return *this;
}

namespace {

// Resource limits on every reader and writer: instances (receivers; receiver x LED for
// noise) and samples held, so that a peer publishing under fresh ids or faster than we
// take cannot grow a cache without bound. Our own services keep far fewer receivers
// (max_receivers, receivers.hpp), so the limits only bite on such a peer.
Qos make(bool reliable, bool transient_local, int32_t depth, int32_t max_instances,
         int32_t max_samples, dds_duration_t max_blocking = DDS_MSECS(100)) {
  Qos q;
  if (reliable)
    dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, max_blocking);
  else
    dds_qset_reliability(q.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_durability(q.get(), transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL
                                               : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, depth);
  dds_qset_resource_limits(q.get(), max_samples, max_instances, depth);
  return q;
}

}  // namespace

// Instances: 1024 receivers per topic (noise: 1024 x 16 LEDs).
constexpr int32_t kInstances = 1024;

// 64 blocks per receiver: 1 s of 512-sample blocks at 33 kHz, 0.64 s of vlp-mcu-sim's
// 330; vlp-demod loses the oldest when it falls further behind (counted as seq_gap). At
// most 4096 blocks (64 MB of the largest, 8192 samples) held in all.
Qos samples_qos() { return make(false, false, 64, kInstances, 4096); }
Qos status_qos() { return make(true, true, 1, kInstances, kInstances); }
// 3 s of frames at 10 Hz per receiver.
Qos rss_qos() { return make(true, false, 32, kInstances, 8192); }
Qos noise_qos() { return make(true, true, 1, 16 * kInstances, 16 * kInstances); }
Qos fix_qos() { return make(true, false, 16, kInstances, 4096); }
Qos track_qos() { return make(true, false, 16, kInstances, 4096); }
Qos truth_qos() { return make(false, false, 16, kInstances, 4096); }
// The latest heading is all a reader needs: a lost intermediate one loses nothing.
Qos heading_qos() { return make(true, false, 1, kInstances, kInstances); }

Qos ros2_default_qos() { return make(true, false, 10, kInstances, 4096); }

Qos topic_qos(TopicKind kind) {
  switch (kind) {
    case TopicKind::samples: return samples_qos();
    case TopicKind::status: return status_qos();
    case TopicKind::rss: return rss_qos();
    case TopicKind::noise: return noise_qos();
    case TopicKind::fix: return fix_qos();
    case TopicKind::track: return track_qos();
    case TopicKind::truth: return truth_qos();
    case TopicKind::heading: return heading_qos();
  }
  throw std::logic_error("topic_qos: unknown TopicKind");
}

Qos reader_qos(TopicKind kind) {
  Qos q = topic_qos(kind);
  dds_reliability_kind_t rel{};
  dds_duration_t blocking = 0;
  if (dds_qget_reliability(q.get(), &rel, &blocking) && rel == DDS_RELIABILITY_RELIABLE) {
    int32_t depth = 1;
    dds_history_kind_t hist{};
    dds_qget_history(q.get(), &hist, &depth);
    dds_qset_resource_limits(q.get(), DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED, depth);
  }
  return q;
}

std::string_view to_string(TopicKind k) {
  switch (k) {
    case TopicKind::samples: return "samples";
    case TopicKind::status: return "status";
    case TopicKind::rss: return "rss";
    case TopicKind::noise: return "noise";
    case TopicKind::fix: return "fix";
    case TopicKind::track: return "track";
    case TopicKind::truth: return "truth";
    case TopicKind::heading: return "heading";
  }
  return "unknown";
}

}  // namespace vlp::svc
