// vlp-web's state and its JSON without DDS or HTTP (services/vlp-web/web_state.hpp):
// marks, rates, trails after a cursor, noise changes, bounds, and events that stay
// valid whatever bytes an id carries.
#include "web_state.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "vlp/map.hpp"

namespace {

using nlohmann::json;
using vlp::web::Cursor;
using vlp::web::WebState;

constexpr std::int64_t kS = 1'000'000'000;

// Each call is another RSS window's output unless a source time is given.
std::int64_t next_source_ns = 0;

vlp::web::TrackIn track(const std::string& id, double x, double y, std::int64_t source_ns = 0) {
  vlp::web::TrackIn t;
  t.source_time_ns = source_ns ? source_ns : ++next_source_ns;
  t.receiver_id = id;
  t.x_m = x;
  t.y_m = y;
  t.covariance = {4e-4, 1e-4, 0, 0, 1e-4, 1e-4, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  t.status = "ok";
  return t;
}

vlp::web::FixIn fix(const std::string& id, std::int64_t source_ns = 0) {
  return {id, 1.0, 2.0, 16.5, "ok", source_ns ? source_ns : ++next_source_ns};
}

const json* find_rx(const json& update, const std::string& id) {
  for (const auto& r : update["receivers"])
    if (r["id"] == id) return &r;
  return nullptr;
}

TEST(WebState, MarksRatesAndStaleness) {
  WebState st(vlp::paper_darkroom(), {});
  const std::int64_t t0 = 100 * kS;
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(st.on_fix(fix("rx1"), t0 + i * kS / 10));
    ASSERT_TRUE(st.on_track(track("rx1", 1.0 + 0.01 * i, 2.0), t0 + i * kS / 10));
  }
  Cursor c;
  json u = st.update(t0 + 95 * kS / 100, c);
  const json* r = find_rx(u, "rx1");
  ASSERT_NE(r, nullptr);
  EXPECT_EQ((*r)["mark"], "ok");
  EXPECT_EQ((*r)["fix_hz"], 10);
  EXPECT_EQ((*r)["track_hz"], 10);
  EXPECT_DOUBLE_EQ((*r)["fix"]["hdop"].get<double>(), 16.5);
  EXPECT_TRUE((*r)["connected"].is_null());  // no AcquireStatus yet
  // 1.1 s after the last fix: stale, and the rate has dropped.
  u = st.update(t0 + 2 * kS, c);
  r = find_rx(u, "rx1");
  EXPECT_EQ((*r)["mark"], "stale");
  EXPECT_LT((*r)["fix_hz"].get<int>(), 10);
  // The link down: disconnected, whatever the fixes.
  ASSERT_TRUE(st.on_status({"rx1", false, 10, 3}, t0 + 2 * kS));
  ASSERT_TRUE(st.on_fix(fix("rx1"), t0 + 2 * kS));
  u = st.update(t0 + 2 * kS, c);
  r = find_rx(u, "rx1");
  EXPECT_EQ((*r)["mark"], "disconnected");
  EXPECT_EQ((*r)["connected"], false);
  EXPECT_EQ((*r)["frames_lost"], 3);
}

TEST(WebState, TrailPointsArriveOnceAfterTheCursor) {
  WebState st(vlp::paper_darkroom(), {64, 5, 1.0});
  for (int i = 0; i < 3; ++i) st.on_track(track("rx1", i, 0), kS);
  Cursor c;
  json u = st.update(kS, c);
  EXPECT_EQ(find_rx(u, "rx1")->at("trail").size(), 3u);
  u = st.update(kS, c);
  EXPECT_EQ(find_rx(u, "rx1")->at("trail").size(), 0u);  // nothing new
  for (int i = 3; i < 12; ++i) st.on_track(track("rx1", i, 0), kS);
  u = st.update(kS, c);
  const json& trail = find_rx(u, "rx1")->at("trail");
  ASSERT_EQ(trail.size(), 5u);  // trail_points bounds what is kept
  EXPECT_DOUBLE_EQ(trail.back()[0].get<double>(), 11.0);
  Cursor fresh;  // a page that connects now gets the whole kept trail
  EXPECT_EQ(find_rx(st.update(kS, fresh), "rx1")->at("trail").size(), 5u);
}

TEST(WebState, NoiseIsSentWhenItChangesAndOnlyForMapLeds) {
  WebState st(vlp::paper_darkroom(), {});
  vlp::web::NoiseIn n;
  n.receiver_id = "rx1";
  n.led_id = "LED3";
  n.sigma = 3e-4;
  n.N = 9.5e-5;
  n.ok = true;
  n.curve = {{0.1, 3e-4}, {0.2, 2.1e-4}};
  ASSERT_TRUE(st.on_noise(n, kS));
  n.led_id = "LED9";
  EXPECT_FALSE(st.on_noise(n, kS));
  EXPECT_STREQ(st.refusal(), "unknown_led");
  Cursor c;
  json u = st.update(kS, c);
  ASSERT_TRUE(u["noise"].contains("rx1"));
  const json& led = u["noise"]["rx1"]["LED3"];
  EXPECT_DOUBLE_EQ(led["N"].get<double>(), 9.5e-5);
  ASSERT_EQ(led["curve"].size(), 2u);
  EXPECT_DOUBLE_EQ(led["curve"][1][1].get<double>(), 2.1e-4);
  EXPECT_FALSE(u["noise"]["rx1"].contains("LED9"));
  EXPECT_TRUE(st.update(kS, c)["noise"].empty());
}

TEST(WebState, ReceiversBeyondTheLimitAreRefused) {
  vlp::web::WebLimits l{2, 10, 1.0};
  l.probation_frames = 1;
  WebState st(vlp::paper_darkroom(), l);
  EXPECT_TRUE(st.on_fix(fix("a"), kS));
  EXPECT_TRUE(st.on_track(track("b", 0, 0), kS));  // both established by their first good output
  EXPECT_FALSE(st.on_fix(fix("c"), kS));
  EXPECT_STREQ(st.refusal(), "new_id_limited");  // the burst of 2 new ids is spent
  EXPECT_FALSE(st.on_fix(fix("c"), 2 * kS));
  EXPECT_STREQ(st.refusal(), "too_many_receivers");  // a token again, but no room
  EXPECT_FALSE(st.on_status({"d", true, 0, 0}, kS));
  EXPECT_FALSE(st.on_fix(fix(""), kS));
  EXPECT_STREQ(st.refusal(), "empty_id");
  EXPECT_TRUE(st.on_fix(fix("a"), kS));  // known ones still update
  EXPECT_EQ(st.receiver_count(), 2u);
}

// A frame's ok fix and ok track are one good frame: a peer publishing both under a fresh
// id gets established no faster than a receiver whose track is not ok yet.
TEST(WebState, AFramesFixAndTrackCountAsOneGoodFrame) {
  vlp::web::WebLimits l;
  l.max_receivers = 1;
  l.probation_frames = 2;
  WebState st(vlp::paper_darkroom(), l);
  ASSERT_TRUE(st.on_fix(fix("a", 7), kS));
  ASSERT_TRUE(st.on_track(track("a", 1, 1, 7), kS));  // the same window: still on probation
  EXPECT_TRUE(st.on_fix(fix("b"), 2 * kS));            // so a new id displaces it
  EXPECT_EQ(st.receiver_count(), 1u);
  ASSERT_TRUE(st.on_fix(fix("b", 8), 3 * kS));
  ASSERT_TRUE(st.on_track(track("b", 1, 1, 9), 3 * kS));  // two windows: established
  EXPECT_FALSE(st.on_fix(fix("c"), 4 * kS));
  EXPECT_STREQ(st.refusal(), "too_many_receivers");
}

// Fresh ids (issue 9): a churn of them never displaces a receiver that is sending good
// fixes, keeps the state at max_receivers, and a receiver joining during the churn gets
// in; silent receivers are forgotten, those the allow-list names always shown.
TEST(WebState, FreshIdChurnNeitherGrowsNorDisplacesNorLocksOut) {
  vlp::web::WebLimits l;
  l.max_receivers = 8;
  l.probation_frames = 5;
  WebState st(vlp::paper_darkroom(), l, vlp::svc::IdFilter({"rx-lab", "*"}));
  const std::int64_t t0 = 1000 * kS;
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(st.on_fix(fix("rx-old"), t0 + i * kS / 10));
  // 10 s of 1000 fresh ids/s; rx-old goes on at 10 Hz, rx-new joins at 5 s.
  bool new_in = false;
  std::int64_t new_in_at = 0;
  for (int ms = 0; ms < 10000; ++ms) {
    const std::int64_t now = t0 + kS + ms * kS / 1000;
    st.on_track(track("bogus" + std::to_string(ms), 1, 1), now);
    if (ms % 100 == 50) {
      EXPECT_TRUE(st.on_fix(fix("rx-old"), now + 1000)) << ms;
      if (ms >= 5000 && !new_in && st.on_fix(fix("rx-new"), now + 2000)) {
        new_in = true;
        new_in_at = ms;
      }
    }
    EXPECT_LE(st.receiver_count(), 8u);
  }
  EXPECT_TRUE(new_in) << "a receiver joining during the churn";
  EXPECT_LE(new_in_at, 5500) << "ms into the churn";
  EXPECT_TRUE(st.on_fix(fix("rx-lab"), t0 + 11 * kS));  // configured: beside max_receivers
  EXPECT_EQ(st.receiver_count(), 9u);
  // Silent past expiry_s (300 s): forgotten; and refused by the allow-list, not counted.
  EXPECT_EQ(st.expire(t0 + 400 * kS), 9u);
  EXPECT_EQ(st.receiver_count(), 0u);
  WebState only(vlp::paper_darkroom(), l, vlp::svc::IdFilter({"rx-lab"}));
  EXPECT_FALSE(only.on_fix(fix("rx-other"), kS));
  EXPECT_STREQ(only.refusal(), "not_allowed");
}

TEST(WebState, ExpiredReceiversLeaveTheUpdate) {
  vlp::web::WebLimits l;
  l.expiry_s = 5.0;
  WebState st(vlp::paper_darkroom(), l);
  ASSERT_TRUE(st.on_fix(fix("gone"), kS));
  ASSERT_TRUE(st.on_fix(fix("here"), kS));
  ASSERT_TRUE(st.on_track(track("here", 1, 1), 5 * kS));
  EXPECT_EQ(st.expire(5 * kS), 0u);
  EXPECT_EQ(st.expire(7 * kS), 1u);
  Cursor c;
  const json u = st.update(7 * kS, c);
  EXPECT_EQ(find_rx(u, "gone"), nullptr);
  EXPECT_NE(find_rx(u, "here"), nullptr);
}

TEST(WebState, EventsAreAsciiJsonWhateverTheIdsBytes) {
  WebState st(vlp::paper_darkroom(), {});
  const std::string nasty = "<img src=x onerror=alert(1)>\n\ndata: \"}\xff\xfe\xc3";
  ASSERT_TRUE(st.on_track(track(nasty, 1, 1), kS));
  Cursor c;
  const std::string ev = vlp::web::sse_event("state", st.update(kS, c));
  ASSERT_EQ(ev.rfind("event: state\ndata: ", 0), 0u);
  ASSERT_EQ(ev.substr(ev.size() - 2), "\n\n");
  const std::string data = ev.substr(19, ev.size() - 21);
  EXPECT_EQ(data.find('\n'), std::string::npos);  // one data line: the event cannot be split
  for (unsigned char ch : data) EXPECT_LT(ch, 0x80);
  const json back = json::parse(data);
  const std::string id = back["receivers"][0]["id"];
  EXPECT_EQ(id.rfind("<img src=x onerror=alert(1)>\n\ndata: \"}", 0), 0u);
  EXPECT_NE(id.find("\xef\xbf\xbd"), std::string::npos);  // U+FFFD for the invalid bytes
}

TEST(WebState, ErrorEllipseOfACovariance) {
  const auto e = vlp::web::error_ellipse(4.0, 0.0, 1.0);
  ASSERT_TRUE(e);
  EXPECT_DOUBLE_EQ(e->a_m, 2.0);
  EXPECT_DOUBLE_EQ(e->b_m, 1.0);
  EXPECT_DOUBLE_EQ(e->angle_rad, 0.0);
  const auto r = vlp::web::error_ellipse(1.0, 0.0, 4.0);
  ASSERT_TRUE(r);
  EXPECT_NEAR(r->angle_rad, M_PI / 2, 1e-12);
  // Correlated: major axis along the diagonal, eigenvalues 1 +- 0.5.
  const auto d = vlp::web::error_ellipse(1.0, 0.5, 1.0);
  ASSERT_TRUE(d);
  EXPECT_NEAR(d->a_m, std::sqrt(1.5), 1e-12);
  EXPECT_NEAR(d->b_m, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(d->angle_rad, M_PI / 4, 1e-12);
  EXPECT_FALSE(vlp::web::error_ellipse(1.0, 2.0, 1.0));  // not positive semi-definite
  EXPECT_FALSE(vlp::web::error_ellipse(NAN, 0.0, 1.0));
}

TEST(WebState, MapCarriesTheRoomAndLeds) {
  WebState st(vlp::paper_darkroom(), {});
  const json m = st.map_json();
  EXPECT_EQ(m["leds"].size(), 5u);
  EXPECT_DOUBLE_EQ(m["size_m"][0].get<double>(), 5.0);
  EXPECT_EQ(m["frame_id"], "map");
}

}  // namespace
