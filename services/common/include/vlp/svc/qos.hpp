#pragma once
// Every QoS of the pipeline, built in one place (qos.cpp) and documented with its
// reasons in docs/topics.md. Topic, reader and writer of a kind use the same QoS, so
// any two services of this project match.
#include <dds/dds.h>

#include "vlp/svc/topics.hpp"

namespace vlp::svc {

// Owns a dds_qos_t.
class Qos {
 public:
  Qos();
  ~Qos();
  Qos(Qos&& other) noexcept : q_(other.q_) { other.q_ = nullptr; }
  Qos& operator=(Qos&& other) noexcept;
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  const dds_qos_t* get() const noexcept { return q_; }
  dds_qos_t* get() noexcept { return q_; }

 private:
  dds_qos_t* q_;
};

Qos samples_qos();  // best-effort, volatile, keep-last 64
Qos status_qos();   // reliable, transient-local, keep-last 1
Qos rss_qos();      // reliable, volatile, keep-last 32, writer blocks at most 100 ms
Qos noise_qos();    // reliable, transient-local, keep-last 1
Qos fix_qos();      // reliable, volatile, keep-last 16
Qos track_qos();    // reliable, volatile, keep-last 16
Qos heading_qos();  // reliable, volatile, keep-last 1
Qos truth_qos();    // best-effort, volatile, keep-last 16

Qos topic_qos(TopicKind kind);

// What Reader<T> uses: topic_qos(kind), but a reliable reader holds no instance or sample
// limit. Cyclone DDS retries a reliable sample a full reader rejects (every 1 ms, on the
// thread that delivers every writer's data to the process), so one peer that fills a
// reader's instances stalls every topic of the process: the limit would be a lock-out.
// Reader<T> bounds its instances itself instead (kReaderInstanceBudget, dds.hpp).
Qos reader_qos(TopicKind kind);

// ROS 2's default QoS profile (rmw_qos_profile_default): reliable, volatile,
// keep-last 10. The topics vlp-ros2 publishes for ROS 2 nodes use it.
Qos ros2_default_qos();

}  // namespace vlp::svc
