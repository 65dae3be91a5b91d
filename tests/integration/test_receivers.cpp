// vlp::svc receivers.hpp: ids checked at the door, printable log text, the allow-list,
// the token bucket, the clock window, and the receiver table's admission (a fresh id
// never displaces an established receiver; probation entries go first), expiry and
// bounded size under id churn; the growth of the MCU's STATUS counters.
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "vlp/config_error.hpp"
#include "vlp/svc/counters.hpp"
#include "vlp/svc/receiver_config.hpp"
#include "vlp/svc/receivers.hpp"

namespace {

using namespace vlp::svc;

TEST(ReceiverIds, CharsetAndLength) {
  EXPECT_TRUE(valid_id("rx1"));
  EXPECT_TRUE(valid_id("rx-lab_1.a:b"));
  EXPECT_TRUE(valid_id(std::string(64, 'a')));
  EXPECT_FALSE(valid_id(std::string(65, 'a')));
  EXPECT_FALSE(valid_id(""));
  EXPECT_FALSE(valid_id("rx 1"));
  EXPECT_FALSE(valid_id("rx\x1b[31m"));
  EXPECT_FALSE(valid_id("r\xc3\xa9"));   // UTF-8, but not in the set
  EXPECT_FALSE(valid_id("r\xff"));       // not UTF-8 at all
  EXPECT_FALSE(valid_id("a/b"));
}

TEST(ReceiverIds, PrintableEscapesEverythingOutsideAscii) {
  EXPECT_EQ(printable("rx1"), "rx1");
  EXPECT_EQ(printable("a\x1b]0;x\x07"), "a\\x1b]0;x\\x07");
  EXPECT_EQ(printable("\xff\\"), "\\xff\\x5c");
  EXPECT_EQ(printable(std::string(100, 'a'), 10), std::string(10, 'a') + "...");
  for (const char c : printable("\x01\x7f\x80\x9b\n\r"))
    EXPECT_TRUE(c >= 0x20 && c < 0x7f) << static_cast<int>(c);
}

TEST(ReceiverIds, CheckedIdCountsWhatItRefuses) {
  DropCounter drops;
  EXPECT_EQ(checked_id("rx1", drops), std::optional<std::string>("rx1"));
  EXPECT_EQ(drops.total(), 0u);
  EXPECT_FALSE(checked_id("rx\x1b[31m", drops));
  EXPECT_FALSE(checked_id("", drops));
  EXPECT_EQ(drops.count("bad_id"), 2u);
  EXPECT_EQ(drops.total(), 2u);
}

TEST(IdFilter, ExactIdsAndPatterns) {
  const IdFilter none;
  EXPECT_TRUE(none.allows("anything"));
  EXPECT_FALSE(none.configured("anything"));
  const IdFilter f({"rx-lab-1", "rx-hall-*"});
  EXPECT_TRUE(f.allows("rx-lab-1"));
  EXPECT_TRUE(f.configured("rx-lab-1"));
  EXPECT_TRUE(f.allows("rx-hall-7"));
  EXPECT_FALSE(f.configured("rx-hall-7"));
  EXPECT_FALSE(f.allows("rx-lab-2"));
  EXPECT_FALSE(f.allows("bogus"));
}

TEST(ReceiverConfig, RejectsIdsOutsideTheCharset) {
  ReceiverConfig c;
  c.receivers = {"rx1", "rx-*"};
  EXPECT_NO_THROW(c.validate());
  c.receivers = {"rx 1"};
  EXPECT_THROW(c.validate(), vlp::ConfigError);
  c = {};
  c.time_window_s = -1;
  EXPECT_THROW(c.validate(), vlp::ConfigError);
  c = {};
  c.max_receivers = 0;
  EXPECT_THROW(c.validate(), vlp::ConfigError);
}

TEST(TokenBucket, LimitsTheRateWithABurst) {
  TokenBucket b(10.0, 10.0, 0.0);  // 10/s, 1 s banked
  int taken = 0;
  for (int i = 0; i < 100; ++i) taken += b.take(0.0);
  EXPECT_EQ(taken, 10);
  // Over 10 s at 1000 attempts per second: 10 per second more.
  for (int ms = 1; ms <= 10000; ++ms) taken += b.take(ms * 1e-3);
  EXPECT_NEAR(taken, 10 + 100, 1);
  TokenBucket s(100.0, 100.0, 0.0);
  EXPECT_TRUE(s.take(0.0, 60.0));
  s.set_rate(1000.0);  // a higher rate banks nothing extra
  EXPECT_FALSE(s.take(0.0, 60.0));
  EXPECT_TRUE(s.take(0.0, 40.0));
}

TEST(ClockWindow, AbsurdTimesAreOutsideWithoutOverflow) {
  const std::int64_t now = 1'800'000'000'000'000'000;
  EXPECT_TRUE(within_clock_window(now + 1'000'000'000, now, 10.0));
  EXPECT_FALSE(within_clock_window(now + 11'000'000'000, now, 10.0));
  EXPECT_FALSE(within_clock_window(std::numeric_limits<std::int64_t>::min(), now, 86400.0));
  EXPECT_FALSE(within_clock_window(std::numeric_limits<std::int64_t>::max(), now, 86400.0));
  EXPECT_TRUE(within_clock_window(std::numeric_limits<std::int64_t>::min(), now, 0.0));  // no window
  std::int64_t d = 0;
  EXPECT_FALSE(checked_sub(now, std::numeric_limits<std::int64_t>::min(), d));
  EXPECT_TRUE(checked_sub(now, now - 5, d));
  EXPECT_EQ(d, 5);
}

struct State {
  int frames = 0;
};

ReceiverLimits limits(std::size_t max, double expiry_s = 10.0, std::uint64_t probation = 5) {
  ReceiverLimits l;
  l.new_per_s = 1e9;  // admission rate: its own test
  l.max_receivers = max;
  l.expiry_s = expiry_s;
  l.probation_frames = probation;
  l.rate = 100.0;
  return l;
}

TEST(ReceiverTable, FreshIdsNeverDisplaceAnEstablishedReceiver) {
  std::vector<std::string> removed;
  ReceiverTable<State> t(limits(4), IdFilter{},
                         [&](const std::string& id, ReceiverTable<State>::Entry&, const char*) {
                           removed.push_back(id);
                         });
  auto* honest = t.admit("honest", 0.0);
  ASSERT_NE(honest, nullptr);
  for (int i = 0; i < 5; ++i) t.good(*honest);
  EXPECT_TRUE(t.established(*honest));
  // A churn of 100000 fresh ids: the table stays at its size, honest stays.
  for (int i = 0; i < 100000; ++i) t.admit("bogus" + std::to_string(i), 1.0 + i * 1e-5);
  EXPECT_EQ(t.size(), 4u);
  ASSERT_NE(t.find("honest"), nullptr);
  EXPECT_EQ(t.find("honest"), honest);  // the same entry: its state was never touched
  EXPECT_EQ(removed.size(), 100000u - 3u);
}

TEST(ReceiverTable, ProbationEntriesWithFewestGoodFramesGoFirst) {
  ReceiverTable<State> t(limits(2), IdFilter{});
  auto* a = t.admit("a", 0.0);
  auto* b = t.admit("b", 1.0);
  t.good(*b);
  t.good(*b);
  t.good(*a);  // a has 1 good frame, b 2; neither established
  ASSERT_NE(t.admit("c", 2.0), nullptr);
  EXPECT_EQ(t.find("a"), nullptr);
  EXPECT_NE(t.find("b"), nullptr);
  // All established: a new id is refused.
  ReceiverTable<State> full(limits(1, 10.0, 1), IdFilter{});
  full.good(*full.admit("x", 0.0));
  ReceiverTable<State>::Refusal why{};
  EXPECT_EQ(full.admit("y", 1.0, &why), nullptr);
  EXPECT_EQ(why, ReceiverTable<State>::Refusal::full);
}

// Outputs of one frame (a fix and a track of the same RSS window) are one good frame.
TEST(ReceiverTable, OutputsOfOneFrameCountOnce) {
  ReceiverTable<State> t(limits(2, 10.0, 2), IdFilter{});
  auto* a = t.admit("a", 0.0);
  EXPECT_FALSE(t.good(*a, 100));
  EXPECT_FALSE(t.good(*a, 100));  // the track of the fix's window
  EXPECT_EQ(a->good, 1u);
  EXPECT_FALSE(t.established(*a));
  EXPECT_TRUE(t.good(*a, 200));  // the next window establishes it
  EXPECT_TRUE(t.established(*a));
}

// A flood's ids are each sent once, with one good frame: a receiver that joined after
// them with as many good frames so far is not the one displaced (before its second frame
// came, vlp monitor under churn displaced rx-during twice this way). A peer that sends
// each fresh id twice, 10 ms apart, without good frames, displaces it no sooner.
TEST(ReceiverTable, AFloodsIdsGoBeforeAJoinerWithAsManyGoodFrames) {
  for (const bool twice : {false, true}) {
    ReceiverTable<State> t(limits(3), IdFilter{});
    const auto flood = [&](const std::string& id, double now) {
      auto* e = t.admit(id, now);
      if (!e) return false;
      if (twice) t.admit(id, now + 0.02);
      else t.good(*e);
      return true;
    };
    ASSERT_TRUE(flood("bogus1", 0.0));
    ASSERT_TRUE(flood("bogus2", 0.0));
    auto* joiner = t.admit("joiner", 2.5);
    t.good(*joiner);
    for (int i = 0; i < 3; ++i) {
      ASSERT_TRUE(flood("bogus" + std::to_string(3 + i), 2.51 + 0.1 * i)) << twice << " " << i;
      EXPECT_NE(t.find("joiner"), nullptr) << twice << " " << i;
      t.good(*t.admit("joiner", 2.6 + 0.1 * i));  // its next frame
    }
    EXPECT_EQ(t.find("bogus1"), nullptr) << twice;
    EXPECT_EQ(t.find("bogus2"), nullptr) << twice;
  }
  // A receiver at 1 Hz whose frames are not good yet, and a flood's ids sent once since
  // its last frame: of entries without good frames, the ids that never came back go first.
  ReceiverTable<State> t(limits(3), IdFilter{});
  t.admit("slow", 0.0);
  t.admit("slow", 1.0);
  for (int i = 0; i < 10; ++i) {
    ASSERT_NE(t.admit("bogus" + std::to_string(i), 1.1 + 0.05 * i), nullptr) << i;
    EXPECT_NE(t.find("slow"), nullptr) << i;
  }
}

TEST(ReceiverTable, ConfiguredIdsAreAlwaysAdmittedAndOthersFiltered) {
  ReceiverTable<State> t(limits(1, 10.0, 1), IdFilter({"rx-lab-1", "rx-*"}));
  auto* x = t.admit("rx-x", 0.0);
  t.good(*x);  // fills the one unconfigured slot, established
  ReceiverTable<State>::Refusal why{};
  EXPECT_NE(t.admit("rx-lab-1", 1.0, &why), nullptr);  // configured: beside max_receivers
  EXPECT_TRUE(t.find("rx-lab-1")->configured);
  EXPECT_EQ(t.admit("other", 1.0, &why), nullptr);
  EXPECT_EQ(why, ReceiverTable<State>::Refusal::not_allowed);
  EXPECT_EQ(t.admit("rx-y", 1.0, &why), nullptr);
  EXPECT_EQ(why, ReceiverTable<State>::Refusal::full);
}

TEST(ReceiverTable, NewIdsAreAdmittedAtALimitedRate) {
  ReceiverLimits l = limits(100);
  l.new_per_s = 10.0;
  ReceiverTable<State> t(l, IdFilter({"rx-lab-1", "*"}));
  std::size_t admitted = 0;
  ReceiverTable<State>::Refusal why{};
  for (int i = 0; i < 10000; ++i) admitted += t.admit("bogus" + std::to_string(i), i * 1e-3, &why) != nullptr;
  // 10 s of fresh ids at 1000/s: a burst of max_receivers, then 10 a second.
  EXPECT_NEAR(static_cast<double>(admitted), 100.0 + 10.0 * 10.0, 1.0);
  EXPECT_EQ(why, ReceiverTable<State>::Refusal::busy);
  EXPECT_NE(t.admit("rx-lab-1", 10.0), nullptr);  // configured: never limited
  EXPECT_NE(t.admit("late", 10.2), nullptr);      // a new id gets in as the rate allows
  EXPECT_LE(t.size(), 101u);
}

// A receiver joining during a flood of fresh ids: the flood takes every new-id token the
// moment it comes back, so only coming back gets the receiver in.
TEST(ReceiverTable, AReceiverThatKeepsKnockingGetsInDuringAFlood) {
  ReceiverLimits l = limits(64);
  l.new_per_s = 20.0;
  ReceiverTable<State> t(l, IdFilter{});
  // 1000 fresh ids/s from t = 0; the honest id at 10 frames/s from t = 5 s (the burst of
  // new-id tokens long spent), its frames between the flood's.
  int fresh = 0;
  double admitted_at = -1.0;
  for (int ms = 0; ms < 10000; ++ms) {
    const double now = ms * 1e-3;
    t.admit("bogus" + std::to_string(fresh++), now);
    if (ms < 5000 || ms % 100 != 50) continue;
    if (auto* e = t.admit("honest", now + 1e-4)) {
      if (admitted_at < 0) admitted_at = now;
      t.good(*e);  // and stays: it has more good frames than the flood's ids
    }
  }
  ASSERT_GE(admitted_at, 5.0) << "never admitted";
  // Its third knock (5.25 s), within ~0.5 s of joining.
  EXPECT_LE(admitted_at, 5.5);
  EXPECT_NE(t.find("honest"), nullptr);
  EXPECT_LE(t.size(), 64u);
  EXPECT_LE(t.knocking(), l.knock_slots);
}

TEST(ReceiverTable, KnockingWorksUpToTheFloodRateTheSlotsAllow) {
  // 64 slots: a 10 Hz receiver is remembered while fewer than 64 refused ids come between
  // two of its frames, i.e. a flood below 640 ids/s; at 600/s it gets in, at 1000/s not.
  for (const int per_s : {600, 1000}) {
    ReceiverLimits l = limits(64);
    l.new_per_s = 20.0;
    l.knock_slots = 64;
    ReceiverTable<State> t(l, IdFilter{});
    bool admitted = false;
    // The honest frames, 5.0503 s, 5.1503 s, ...: between two of the flood's, not where
    // the new-id bucket's token comes back (which the flood takes).
    double frame = 5.0503;
    for (int k = 0; k < 10 * per_s; ++k) {
      t.admit("bogus" + std::to_string(k), static_cast<double>(k) / per_s);
      for (; frame < static_cast<double>(k + 1) / per_s; frame += 0.1) admitted = admitted || t.admit("honest", frame);
      EXPECT_LE(t.knocking(), 64u);
    }
    EXPECT_EQ(admitted, per_s == 600) << per_s << " fresh ids/s";
  }
}

TEST(ReceiverTable, WithoutKnockingAJoinerDuringAFloodWaitsForLuck) {
  // The same flood with returning admissions off: the honest id's frames never find a
  // token, which the flood takes within the millisecond it comes back.
  ReceiverLimits l = limits(64);
  l.new_per_s = 20.0;
  l.returning_per_s = 0.0;
  ReceiverTable<State> t(l, IdFilter{});
  int fresh = 0;
  bool admitted = false;
  for (int ms = 0; ms < 10000; ++ms) {
    const double now = ms * 1e-3;
    t.admit("bogus" + std::to_string(fresh++), now);
    t.admit("bogus" + std::to_string(fresh++), now + 5e-4);
    if (ms >= 5000 && ms % 100 == 50) admitted = admitted || t.admit("honest", now + 1e-4) != nullptr;
  }
  EXPECT_FALSE(admitted);
}

TEST(ReceiverTable, RepeatingEachFreshIdIsStillLimited) {
  ReceiverLimits l = limits(16);
  l.new_per_s = 20.0;
  ReceiverTable<State> t(l, IdFilter{});
  // Each fresh id sent `knocks` (3) times in a row, 1000 frames/s for 10 s.
  std::size_t admitted = 0;
  for (int i = 0; i < 10000; ++i) {
    const std::string id = "bogus" + std::to_string(i / 3);
    admitted += !t.find(id) && t.admit(id, i * 1e-3);  // a new entry, not the one of the last frame
  }
  // A second of each budget banked (16 new, 5 returning), then 20 + 5 a second.
  EXPECT_LE(admitted, 16u + 5u + (20u + 5u) * 10u + 1u);
  EXPECT_GE(admitted, 16u + (20u + 5u) * 10u - 1u);
  EXPECT_LE(t.size(), 16u);
  EXPECT_LE(t.knocking(), l.knock_slots);
}

TEST(KnockList, CountsWithinTheWindowAndForgetsTheLeastRecent) {
  KnockList k(2, 1.0);
  EXPECT_EQ(k.knock("a", 0.0), 1u);
  EXPECT_EQ(k.knock("a", 0.5), 2u);
  EXPECT_EQ(k.knock("a", 1.5), 1u);  // past the window of its first knock: counted anew
  EXPECT_EQ(k.knock("b", 1.6), 1u);
  EXPECT_EQ(k.knock("a", 1.7), 2u);  // a is now the most recent
  EXPECT_EQ(k.knock("c", 1.8), 1u);  // evicts b
  EXPECT_EQ(k.size(), 2u);
  EXPECT_EQ(k.knock("b", 1.9), 1u);  // b was forgotten; evicts a
  EXPECT_EQ(k.knock("a", 2.0), 1u);
  k.forget("a");
  EXPECT_EQ(k.size(), 1u);
  EXPECT_EQ(k.knock("a", 2.1), 1u);
}

TEST(ReceiverTable, SilentEntriesExpire) {
  std::vector<std::string> removed;
  ReceiverTable<State> t(limits(8, 10.0), IdFilter{},
                         [&](const std::string& id, ReceiverTable<State>::Entry&, const char* why) {
                           removed.push_back(id + ":" + why);
                         });
  t.admit("old", 0.0);
  t.admit("live", 0.0);
  t.admit("live", 8.0);  // seen again
  EXPECT_EQ(t.expire(5.0), 0u);
  EXPECT_EQ(t.expire(10.5), 1u);
  EXPECT_EQ(t.find("old"), nullptr);
  EXPECT_NE(t.find("live"), nullptr);
  ASSERT_EQ(removed.size(), 1u);
  EXPECT_EQ(removed[0], "old:expired");
  EXPECT_EQ(t.expire(18.5), 1u);
  EXPECT_EQ(t.size(), 0u);
}

}  // namespace

namespace {

// MCU STATUS counters (issue 9 point 6): a counter that went down was reset, not wrapped.
TEST(CounterGrowth, WrapsForwardAndTreatsGoingDownAsAReset) {
  using vlp::svc::counter_growth;
  EXPECT_EQ(counter_growth(10, 15).growth, 5u);
  EXPECT_FALSE(counter_growth(10, 15).reset);
  const auto wrap = counter_growth(0xFFFF'FFF0u, 0x10u);
  EXPECT_EQ(wrap.growth, 0x20u);
  EXPECT_FALSE(wrap.reset);
  const auto reset = counter_growth(1000, 3);
  EXPECT_TRUE(reset.reset);
  EXPECT_EQ(reset.growth, 3u);  // not 2^32 - 997
  EXPECT_EQ(counter_growth(7, 7).growth, 0u);
}

}  // namespace
