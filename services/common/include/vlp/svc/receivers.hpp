#pragma once
// What a service accepts from the receivers of a keyed stream, before any of their data
// reaches its state: ids checked at the door, an optional allow-list, a bounded table of
// per-receiver state with admission, expiry and a rate limit per receiver, and a window
// around the host clock. Any peer on the DDS domain can publish well-formed data under
// ids it invents and at any rate; none of that may grow memory, lock out a receiver that
// is producing good data or cost the other receivers their frames (docs/topics.md,
// "Receiver ids and admission").
//
// Admission: a new id enters on probation. It is established after probation_frames good
// frames (the service says what good is: in sequence, in order, demodulated). When the
// table is full a new id displaces the probation entry with the fewest good frames (of
// those, one never seen again after its first sample, then the longest silent, first);
// it never displaces an established receiver, and is refused when
// every entry is established. Ids named exactly in the allow-list are configured: always
// admitted (they are bounded by the list) and never displaced. Entries silent for
// expiry_s are removed. New ids are admitted at most new_per_s a second (a burst of
// max_receivers): a stream of fresh ids then costs a service a lookup per sample, not a
// receiver's set-up and its first outputs. Every removal goes through the table's on_remove callback, so a
// service can free what it holds elsewhere (DDS instances, state files).
//
// Returning ids: during a flood of fresh ids the new_per_s budget goes to whichever id
// asks first after a token comes back, nearly always the flood. An id refused as busy is
// remembered (KnockList, a bounded LRU); one that comes back knocks times within
// knock_window_s keeps sending, like a receiver and unlike a fresh id of the flood, and
// is admitted from a budget of its own (returning_per_s) that ids seen once never touch.
// A peer repeating each fresh id is still held to new_per_s + returning_per_s.
//
// Pure logic: times are seconds on a monotonic clock passed in by the caller.
#include <fnmatch.h>

#include "vlp/svc/drops.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <list>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

namespace vlp::svc {

// Receiver and LED ids: 1..64 characters of [A-Za-z0-9_.:-].
constexpr std::size_t kMaxIdLength = 64;

constexpr bool id_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '.' || c == ':' || c == '-';
}

constexpr bool valid_id(std::string_view id) {
  if (id.empty() || id.size() > kMaxIdLength) return false;
  for (const char c : id)
    if (!id_char(c)) return false;
  return true;
}

// A string that came from the network, fit for a log line or a terminal: at most max_len
// bytes of it, every byte outside printable ASCII as \xNN (control characters, escape
// sequences and invalid UTF-8 included), and "..." when it was cut.
inline std::string printable(std::string_view s, std::size_t max_len = 80) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < s.size() && i < max_len; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  if (s.size() > max_len) out += "...";
  return out;
}

// A receiver id at a service's door: the id, or nothing once the drop is counted as
// bad_id (tests look for that reason and the quoted, printable id).
inline std::optional<std::string> checked_id(std::string_view id, DropCounter& drops) {
  if (valid_id(id)) return std::string(id);
  drops.drop("bad_id", "receiver_id '" + printable(id) + "'");
  return std::nullopt;
}

// The `receivers` setting: exact ids and shell-style patterns (fnmatch: *, ?, [...]).
// Empty: every receiver.
class IdFilter {
 public:
  IdFilter() = default;
  explicit IdFilter(const std::vector<std::string>& entries) {
    for (const auto& e : entries) {
      if (e.find_first_of("*?[") == std::string::npos)
        exact_.push_back(e);
      else
        patterns_.push_back(e);
    }
    std::sort(exact_.begin(), exact_.end());
  }
  bool empty() const { return exact_.empty() && patterns_.empty(); }
  // Named exactly: a configured receiver.
  bool configured(std::string_view id) const {
    return std::binary_search(exact_.begin(), exact_.end(), id);
  }
  bool allows(std::string_view id) const {
    if (empty() || configured(id)) return true;
    const std::string s(id);
    for (const auto& p : patterns_)
      if (::fnmatch(p.c_str(), s.c_str(), 0) == 0) return true;
    return false;
  }
  const std::vector<std::string>& exact() const { return exact_; }
  std::string describe() const {
    if (empty()) return "all";
    std::string s;
    for (const auto* v : {&exact_, &patterns_})
      for (const auto& e : *v) s += (s.empty() ? "" : ", ") + e;
    return s;
  }

 private:
  std::vector<std::string> exact_;
  std::vector<std::string> patterns_;
};

// rate tokens per second, at most capacity banked; a new bucket is full.
class TokenBucket {
 public:
  TokenBucket() = default;
  TokenBucket(double rate, double capacity, double now_s)
      : rate_(rate), capacity_(capacity), tokens_(capacity), last_s_(now_s) {}
  // Takes n tokens if there are that many; false (and nothing taken) otherwise.
  bool take(double now_s, double n = 1.0) {
    if (now_s > last_s_) {
      tokens_ = std::min(capacity_, tokens_ + (now_s - last_s_) * rate_);
      last_s_ = now_s;
    }
    if (tokens_ < n) return false;
    tokens_ -= n;
    return true;
  }
  // A new rate (capacity the same seconds of it) keeping what is banked, capped.
  void set_rate(double rate) {
    if (rate_ > 0.0) capacity_ *= rate / rate_;
    rate_ = rate;
    tokens_ = std::min(tokens_, capacity_);
  }
  double rate() const { return rate_; }

 private:
  double rate_ = 0.0, capacity_ = 0.0, tokens_ = 0.0, last_s_ = 0.0;
};

// Frame time t_ns is within window_s of the host clock now_ns (window_s 0: any time).
// No arithmetic that can overflow: a time near INT64_MIN is simply outside.
constexpr bool within_clock_window(std::int64_t t_ns, std::int64_t now_ns, double window_s) {
  if (window_s <= 0.0) return true;
  const double d = static_cast<double>(t_ns) - static_cast<double>(now_ns);
  return d <= window_s * 1e9 && d >= -window_s * 1e9;
}

// a - b, or nothing when it does not fit in int64.
constexpr bool checked_sub(std::int64_t a, std::int64_t b, std::int64_t& out) {
  return !__builtin_sub_overflow(a, b, &out);
}

struct ReceiverLimits {
  std::size_t max_receivers = 64;   // entries besides the configured ones
  double expiry_s = 300.0;          // silence after which an entry is removed
  std::uint64_t probation_frames = 50;  // good frames before a receiver is established
  // Of probation entries with as many good frames, one not seen again this long after its
  // first sample (a flood's ids are each sent once) is displaced before one that came
  // back (frames of one receiver come further apart).
  double came_back_s = 0.01;
  double rate = 0.0;                // default token rate of a new entry's bucket (per s)
  double burst_s = 1.0;             // bucket capacity: this many seconds at its rate
  double new_per_s = 20.0;          // admissions of unconfigured ids per second
  // Returning ids (see above): remembered at most (an id is remembered while fewer than
  // this many other refused ids come between two of its frames: 81920 fresh ids/s against
  // a receiver at 10 Hz; about 2 MB), knocks that admit, within how long, and their own
  // admissions per second (a burst of one second's).
  std::size_t knock_slots = 8192;
  std::uint32_t knocks = 3;
  double knock_window_s = 2.0;
  double returning_per_s = 5.0;
};

// Ids refused as busy and how often each came back: a least-recently-knocked list of at
// most slots ids, O(log slots) a knock. An id knocking at least once per `slots` other
// refused ids stays remembered, however many ids a flood sends overall.
class KnockList {
 public:
  KnockList(std::size_t slots, double window_s) : slots_(slots), window_s_(window_s) {}

  // Counts a knock of id at now_s; the knocks within window_s of its first one, this one
  // included (a knock after the window starts the count again).
  std::uint32_t knock(std::string_view id, double now_s) {
    if (slots_ == 0) return 1;
    if (const auto it = index_.find(id); it != index_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second);  // most recent first; iterators stay valid
      Knock& k = *it->second;
      if (now_s - k.first_s > window_s_) {
        k.first_s = now_s;
        k.n = 0;
      }
      if (k.n < std::numeric_limits<std::uint32_t>::max()) ++k.n;
      return k.n;
    }
    if (lru_.size() >= slots_) {
      index_.erase(lru_.back().id);
      lru_.pop_back();
    }
    lru_.push_front(Knock{std::string(id), now_s, 1});
    index_.emplace(lru_.front().id, lru_.begin());  // the key views the node's own string
    return 1;
  }
  void forget(std::string_view id) {
    if (const auto it = index_.find(id); it != index_.end()) {
      const auto node = it->second;
      index_.erase(it);
      lru_.erase(node);
    }
  }
  std::size_t size() const { return lru_.size(); }

 private:
  struct Knock {
    std::string id;
    double first_s;
    std::uint32_t n;
  };
  std::size_t slots_;
  double window_s_;
  std::list<Knock> lru_;
  std::map<std::string_view, std::list<Knock>::iterator> index_;
};

template <class State>
class ReceiverTable {
 public:
  enum class Refusal { none, not_allowed, full, busy };
  struct Entry {
    State state{};
    TokenBucket bucket;
    double first_seen_s = 0.0;
    double last_seen_s = 0.0;
    std::uint64_t good = 0;
    std::int64_t last_good_frame = std::numeric_limits<std::int64_t>::min();  // good(e, frame)
    bool configured = false;
    bool established(std::uint64_t probation) const { return configured || good >= probation; }
  };
  using OnRemove = std::function<void(const std::string& id, Entry& e, const char* why)>;

  ReceiverTable(ReceiverLimits limits, IdFilter filter, OnRemove on_remove = {})
      : limits_(limits),
        filter_(std::move(filter)),
        on_remove_(std::move(on_remove)),
        admissions_(limits.new_per_s, static_cast<double>(limits.max_receivers), -1e300),
        knocks_(limits.knock_slots, limits.knock_window_s),
        returning_(limits.returning_per_s, limits.returning_per_s, -1e300) {}

  // The entry of id (created if it may be), touched at now_s; null with the reason if not.
  // id must be valid_id (checked by the caller, which counts what it drops).
  Entry* admit(std::string_view id, double now_s, Refusal* why = nullptr) {
    if (why) *why = Refusal::none;
    if (auto it = entries_.find(id); it != entries_.end()) {
      it->second.last_seen_s = now_s;
      return &it->second;
    }
    if (!filter_.allows(id)) {
      if (why) *why = Refusal::not_allowed;
      return nullptr;
    }
    const bool configured = filter_.configured(id);
    if (!configured && !admissions_.take(now_s) &&
        !(knocks_.knock(id, now_s) >= limits_.knocks && returning_.take(now_s))) {
      if (why) *why = Refusal::busy;
      return nullptr;
    }
    if (!configured && unconfigured_ >= limits_.max_receivers && !evict_one()) {
      if (why) *why = Refusal::full;
      return nullptr;
    }
    if (!configured) knocks_.forget(id);
    Entry e;
    e.configured = configured;
    e.first_seen_s = e.last_seen_s = now_s;
    e.bucket = TokenBucket(limits_.rate, limits_.rate * limits_.burst_s, now_s);
    if (!configured) ++unconfigured_;
    return &entries_.emplace(std::string(id), std::move(e)).first->second;
  }

  // admit(), with a refusal counted in drops (too_many_receivers, new_id_limited; an id
  // the allow-list does not name is not counted: it is not ours).
  Entry* admit(std::string_view id, double now_s, DropCounter& drops) {
    Refusal refusal{};
    Entry* e = admit(id, now_s, &refusal);
    if (refusal == Refusal::full)
      drops.drop("too_many_receivers", std::string(id) + " ignored (max_receivers " +
                                           std::to_string(limits_.max_receivers) + ", all established)");
    if (refusal == Refusal::busy) drops.drop("new_id_limited", std::string(id) + ": too many new ids");
    return e;
  }

  // One good frame of this entry (counts towards being established); true when this one
  // established it.
  bool good(Entry& e) {
    if (e.good < std::numeric_limits<std::uint64_t>::max()) ++e.good;
    return !e.configured && e.good == limits_.probation_frames;
  }
  // The same for an output of a frame (its RSS window's source time, say): another output
  // of the frame counted last does not count again, so a peer publishing a fix and a track
  // of each window is established no faster than one publishing either.
  bool good(Entry& e, std::int64_t frame) {
    if (frame == e.last_good_frame) return false;
    e.last_good_frame = frame;
    return good(e);
  }
  bool established(const Entry& e) const { return e.established(limits_.probation_frames); }

  // Removes the entries silent for longer than expiry_s; returns how many.
  std::size_t expire(double now_s) {
    std::size_t n = 0;
    for (auto it = entries_.begin(); it != entries_.end();) {
      if (now_s - it->second.last_seen_s > limits_.expiry_s) {
        it = remove(it, "expired");
        ++n;
      } else {
        ++it;
      }
    }
    return n;
  }

  Entry* find(std::string_view id) {
    const auto it = entries_.find(id);
    return it == entries_.end() ? nullptr : &it->second;
  }
  std::size_t size() const { return entries_.size(); }
  std::size_t knocking() const { return knocks_.size(); }
  const IdFilter& filter() const { return filter_; }
  const ReceiverLimits& limits() const { return limits_; }
  template <class F>
  void for_each(F&& f) {
    for (auto& [id, e] : entries_) f(id, e);
  }
  template <class F>
  void for_each(F&& f) const {
    for (const auto& [id, e] : entries_) f(id, e);
  }

 private:
  using Map = std::map<std::string, Entry, std::less<>>;

  typename Map::iterator remove(typename Map::iterator it, const char* why) {
    if (on_remove_) on_remove_(it->first, it->second, why);
    if (!it->second.configured) --unconfigured_;
    return entries_.erase(it);
  }

  // Displaces the probation entry with the fewest good frames; of those, one that never
  // came back (came_back_s), then the longest silent, first. Good frames come first: a
  // peer that sends each fresh id twice must not outweigh a receiver's first good frame.
  bool evict_one() {
    auto victim = entries_.end();
    const auto key = [&](const Entry& e) {
      return std::tuple(e.good, e.last_seen_s - e.first_seen_s >= limits_.came_back_s, e.last_seen_s);
    };
    for (auto it = entries_.begin(); it != entries_.end(); ++it) {
      const Entry& e = it->second;
      if (established(e)) continue;
      if (victim == entries_.end() || key(e) < key(victim->second)) victim = it;
    }
    if (victim == entries_.end()) return false;
    remove(victim, "displaced by a new id");
    return true;
  }

  ReceiverLimits limits_;
  IdFilter filter_;
  OnRemove on_remove_;
  Map entries_;
  std::size_t unconfigured_ = 0;
  TokenBucket admissions_;
  KnockList knocks_;
  TokenBucket returning_;
};

}  // namespace vlp::svc
