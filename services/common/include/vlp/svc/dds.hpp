#pragma once
// Small RAII wrappers over the Cyclone DDS C API. Each owns one dds_entity_t and deletes
// it (and, as DDS does, everything created under it) on destruction. Failures throw
// DdsError naming the call; a writer that times out on a slow reliable reader is not an
// error but a `false` from write(), for the caller to count.
#include <dds/dds.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <set>
#include <stdexcept>
#include <string>
#include <tuple>
#include <unordered_set>
#include <utility>
#include <vector>

#include "vlp/svc/qos.hpp"
#include "vlp/svc/status.hpp"
#include "vlp/svc/topics.hpp"

namespace vlp::svc {

class DdsError : public std::runtime_error {
 public:
  DdsError(const std::string& what, dds_return_t rc);
  dds_return_t code() const noexcept { return rc_; }

 private:
  dds_return_t rc_;
};

// Throws DdsError when rc (or an entity handle) is negative; returns it otherwise.
dds_return_t check(dds_return_t rc, const char* what);

// Counts a sample read or written for the service's systemd status line (status.hpp).
template <class T>
void count_for_status(const T& sample, bool written) {
  std::string_view receiver;
  if constexpr (requires { sample.receiver_id; }) receiver = get_string(sample.receiver_id);
  StatusBoard::process().count(to_string(TopicInfo<T>::kind), written, receiver);
}

class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t handle) : handle_(handle) {}
  ~Entity();
  Entity(Entity&& other) noexcept : handle_(other.handle_) { other.handle_ = 0; }
  Entity& operator=(Entity&& other) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;

  dds_entity_t get() const noexcept { return handle_; }
  explicit operator bool() const noexcept { return handle_ > 0; }

 private:
  dds_entity_t handle_ = 0;
};

class Participant : public Entity {
 public:
  // DDS_DOMAIN_DEFAULT takes the domain of the configuration ($CYCLONEDDS_URI).
  explicit Participant(dds_domainid_t domain = DDS_DOMAIN_DEFAULT);
};

// Topic of one of the IDL types; name, descriptor and QoS come from topics.hpp/qos.hpp.
template <class T>
class Topic : public Entity {
 public:
  explicit Topic(const Participant& p)
      : Entity(check(dds_create_topic(p.get(), &TopicInfo<T>::descriptor(), TopicInfo<T>::name,
                                      topic_qos(TopicInfo<T>::kind).get(), nullptr),
                     "dds_create_topic")) {}
};

template <class T>
class Writer {
 public:
  explicit Writer(const Participant& p) : Writer(p, topic_qos(TopicInfo<T>::kind)) {}
  Writer(const Participant& p, const Qos& qos)
      : topic_(p),
        writer_(check(dds_create_writer(p.get(), topic_.get(), qos.get(), nullptr),
                      "dds_create_writer")) {}
  dds_entity_t get() const noexcept { return writer_.get(); }

  // False when a reliable reader kept the writer blocked past max_blocking_time, or the
  // writer is at its resource limits (qos.cpp).
  bool write(const T& sample) {
    const dds_return_t rc = dds_write(writer_.get(), &sample);
    if (rc == DDS_RETCODE_TIMEOUT || rc == DDS_RETCODE_OUT_OF_RESOURCES) return false;
    check(rc, "dds_write");
    count_for_status(sample, true);
    return true;
  }

  // Ends the writer's instance of this sample's key (a receiver that is gone), so that
  // neither this writer nor its readers keep it. False if there was none.
  bool unregister(const T& key_sample) {
    return dds_unregister_instance(writer_.get(), &key_sample) == DDS_RETCODE_OK;
  }

  // Number of readers currently matched.
  std::uint32_t matched() const {
    dds_publication_matched_status_t st{};
    check(dds_get_publication_matched_status(writer_.get(), &st),
          "dds_get_publication_matched_status");
    return st.current_count;
  }

 private:
  Topic<T> topic_;
  Entity writer_;
};

// Instances (receivers) a Reader<T> takes samples of before it renews itself, and how
// long the renewed reader is kept beside the new one (Reader::renew).
constexpr std::size_t kReaderInstanceBudget = 4096;
constexpr std::chrono::milliseconds kRenewalOverlap{250};

template <class T>
class Reader {
 public:
  explicit Reader(const Participant& p) : Reader(p, reader_qos(TopicInfo<T>::kind)) {}
  Reader(const Participant& p, const Qos& qos)
      : participant_(p.get()),
        qos_(copy(qos)),
        topic_(p),
        reader_(check(dds_create_reader(p.get(), topic_.get(), qos.get(), nullptr),
                      "dds_create_reader")) {}
  dds_entity_t get() const noexcept { return reader_.get(); }

  // A peer publishing under ever new ids, never unregistering them, keeps every one an
  // instance of this reader for as long as it lives (DDS frees an instance only when no
  // writer has it registered). Past kReaderInstanceBudget distinct instances taken, the
  // reader is due for renewal: a new reader entity, which starts without them. Readers of
  // the pipeline's own receivers see far fewer.
  bool renewal_due() const { return seen_.size() > kReaderInstanceBudget; }
  // Replaces the reader entity (its conditions go with the old one; make new ones). The
  // old one is kept, and taken from by take_each, for kRenewalOverlap or a budget of
  // samples: until the remote writers have matched the new one, their samples reach only
  // the old one, and deleting it at once lost them (a receiver of ours lost a frame every
  // few renewals under a flood of fresh ids). A sample that reaches both, or reaches the
  // new one again after the old one passed it on, is passed on once: the writes of the
  // last kRenewalOverlap are remembered (writer, instance, source timestamp) from the
  // first renewal on.
  void renew() {
    seen_.clear();
    retiring_ = std::move(reader_);
    retiring_taken_ = 0;
    reader_ = Entity(check(dds_create_reader(participant_, topic_.get(), qos_.get(), nullptr),
                           "dds_create_reader"));
    renewed_at_ = std::chrono::steady_clock::now();
    ++renewals_;
  }
  std::uint64_t renewals() const { return renewals_; }

  // Takes everything available (loaned, returned before this returns, also when f
  // throws) and calls f(const T&, const dds_sample_info_t&) for each valid sample.
  // Returns the number of valid samples.
  template <class F>
  std::size_t take_each(F&& f) {
    std::size_t valid = 0;
    if (retiring_) {
      const std::size_t n = take_from(retiring_.get(), f, false);
      retiring_taken_ += n;
      valid += n;
    }
    valid += take_from(reader_.get(), f, true);
    if (renewals_ == 0) return valid;
    const auto now = std::chrono::steady_clock::now();
    while (!recent_order_.empty() && now - recent_order_.front().first > kRenewalOverlap) {
      recent_.erase(recent_order_.front().second);
      recent_order_.pop_front();
    }
    // Also once the old reader has taken a budget's worth again: under a flood of fresh
    // ids it then holds at most twice the budget's instances, not the flood's 250 ms.
    if (retiring_ && (now - renewed_at_ > kRenewalOverlap || retiring_taken_ > kReaderInstanceBudget))
      retiring_ = Entity();
    return valid;
  }

  std::uint32_t matched() const {
    dds_subscription_matched_status_t st{};
    check(dds_get_subscription_matched_status(reader_.get(), &st),
          "dds_get_subscription_matched_status");
    return st.current_count;
  }

 private:
  struct Loan {
    dds_entity_t reader;
    void** buf;
    dds_return_t n;
    ~Loan() { dds_return_loan(reader, buf, n); }
  };
  // current: the instances count towards the budget of this reader.
  template <class F>
  std::size_t take_from(dds_entity_t reader, F& f, bool current) {
    constexpr std::uint32_t batch = 32;
    std::size_t valid = 0;
    for (;;) {
      void* buf[batch] = {};
      dds_sample_info_t info[batch];
      const dds_return_t n = check(dds_take(reader, buf, info, batch, batch), "dds_take");
      if (n == 0) break;
      const Loan loan{reader, buf, n};
      for (dds_return_t i = 0; i < n; ++i) {
        if (current && seen_.size() <= kReaderInstanceBudget) seen_.insert(info[i].instance_handle);
        if (!info[i].valid_data) continue;
        if (renewals_ > 0) {
          const WriteKey key{info[i].publication_handle, info[i].instance_handle, info[i].source_timestamp};
          if (!recent_.insert(key).second) continue;
          recent_order_.emplace_back(std::chrono::steady_clock::now(), key);
        }
        ++valid;
        count_for_status(*static_cast<const T*>(buf[i]), false);
        f(*static_cast<const T*>(buf[i]), info[i]);
      }
      if (n < static_cast<dds_return_t>(batch)) break;
    }
    return valid;
  }
  static Qos copy(const Qos& q) {
    Qos c;
    check(dds_copy_qos(c.get(), q.get()), "dds_copy_qos");
    return c;
  }
  dds_entity_t participant_;
  Qos qos_;
  Topic<T> topic_;
  Entity reader_;
  std::unordered_set<dds_instance_handle_t> seen_;  // distinct instances taken since renewal
  std::uint64_t renewals_ = 0;
  // The reader before the last renewal while it overlaps the new one, and the writes
  // passed on within the last kRenewalOverlap (after a first renewal).
  using WriteKey = std::tuple<dds_instance_handle_t, dds_instance_handle_t, dds_time_t>;
  Entity retiring_;
  std::size_t retiring_taken_ = 0;  // samples taken from it since the renewal
  std::chrono::steady_clock::time_point renewed_at_{};
  std::set<WriteKey> recent_;
  std::deque<std::pair<std::chrono::steady_clock::time_point, WriteKey>> recent_order_;
};

// Triggers while the reader holds samples in any state: take them all in the handler.
class ReadCondition : public Entity {
 public:
  explicit ReadCondition(dds_entity_t reader, std::uint32_t mask = DDS_ANY_STATE);
};

class GuardCondition : public Entity {
 public:
  explicit GuardCondition(const Participant& p);
  void trigger();  // thread-safe, not async-signal-safe
  bool take();     // returns and clears the triggered state
};

class WaitSet : public Entity {
 public:
  explicit WaitSet(const Participant& p);
  void attach(dds_entity_t entity, dds_attach_t tag);
  void detach(dds_entity_t entity);
  // Blocks until something attached triggers or the timeout passes; returns the tags
  // of what triggered (empty on timeout). A negative timeout waits forever.
  std::vector<dds_attach_t> wait(std::chrono::nanoseconds timeout);
};

}  // namespace vlp::svc
