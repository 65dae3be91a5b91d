// vlp-ros2 against hostile and odd input, over DDS (domain 147): receiver ids that are
// not ROS names are mapped, one whose name another receiver has is refused (never
// merged into its topic), one with no name at all refused; tracks with non-finite
// values, an unusable covariance, a stamp beyond 2038 or a status other than ok
// produce no message; each refusal is counted under its reason. Tracks under fresh ids
// (any peer can publish them) neither lock a later receiver out nor keep their topics:
// admission and expiry as in every service. The ROS side is read with a plain reader of
// idl/ros2's PoseWithCovarianceStamped.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "geometry_msgs/msg/PoseWithCovarianceStamped_.h"
#include "process.hpp"
#include "vlp/svc/dds.hpp"
#include "vlp/svc/service.hpp"

namespace {

using namespace std::chrono_literals;
using vlp::svc::check;
using vlp::svc::Entity;
constexpr int kDomain = 147;

vlp_TrackState track(const std::string& id, std::int64_t t_ns, double x) {
  vlp_TrackState s{};
  vlp::svc::set_string(s.receiver_id, id);
  s.time_ns = s.source_time_ns = t_ns;
  s.x_m = x;
  s.y_m = 2.0;
  s.vx_mps = 0.1;
  s.vy_mps = -0.1;
  for (int i = 0; i < 4; ++i) s.covariance[5 * i] = 0.01 * (i + 1);
  vlp::svc::set_string(s.status, "ok");
  return s;
}

class PoseReader {
 public:
  PoseReader(const vlp::svc::Participant& p, const std::string& topic) {
    dds_qos_t* q = dds_create_qos();  // ROS 2's default profile
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 10);
    topic_ = Entity(check(dds_create_topic(p.get(), &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc,
                                           topic.c_str(), q, nullptr),
                          "dds_create_topic"));
    reader_ = Entity(check(dds_create_reader(p.get(), topic_.get(), q, nullptr), "dds_create_reader"));
    dds_delete_qos(q);
  }
  // x of every pose received so far.
  std::vector<double> take() {
    void* buf[10] = {};
    dds_sample_info_t info[10];
    for (;;) {
      const dds_return_t n = check(dds_take(reader_.get(), buf, info, 10, 10), "dds_take");
      for (dds_return_t i = 0; i < n; ++i)
        if (info[i].valid_data)
          xs_.push_back(static_cast<const geometry_msgs_msg_dds__PoseWithCovarianceStamped_*>(buf[i])
                            ->pose.pose.position.x);
      if (n > 0) dds_return_loan(reader_.get(), buf, n);
      if (n < 10) return xs_;
    }
  }
  bool matched() const {
    dds_subscription_matched_status_t st{};
    check(dds_get_subscription_matched_status(reader_.get(), &st), "dds_get_subscription_matched_status");
    return st.current_count > 0;
  }

 private:
  Entity topic_, reader_;
  std::vector<double> xs_;
};

template <class F>
bool eventually(F ok, std::chrono::milliseconds timeout = 10s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!ok()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(20ms);
  }
  return true;
}

TEST(Ros2Service, MapsRefusesAndDropsWhatRosCannotTake) {
  const std::string log = (std::filesystem::temp_directory_path() / "test_ros2_service.log").string();
  vlp::testing::Process ros2({std::string(VLP_BIN_DIR) + "/vlp-ros2", "--domain", std::to_string(kDomain), "--map",
                              std::string(VLP_SOURCE_DIR) + "/deploy/maps/paper-darkroom.toml"},
                             {}, log);
  vlp::svc::Participant p(kDomain);
  vlp::svc::Writer<vlp_TrackState> writer(p, vlp::svc::track_qos());
  ASSERT_TRUE(eventually([&] { return writer.matched() > 0; })) << ros2.log();
  const std::int64_t t0 = vlp::svc::realtime_ns();

  // First "lab-2" (ROS name lab_2) and a bad "rx9" track: vlp-ros2 creates their
  // writers, which the ROS side's readers match before anything else is sent (the
  // topics are volatile, as ROS 2's default: what a writer sends before it matches a
  // reader is not that reader's).
  const auto nan = std::numeric_limits<double>::quiet_NaN();
  ASSERT_TRUE(writer.write(track("lab-2", t0, 1.0)));
  ASSERT_TRUE(writer.write(track("rx9", t0, nan)));
  PoseReader lab2(p, "rt/vlp/lab_2/pose");
  PoseReader rx9(p, "rt/vlp/rx9/pose");
  ASSERT_TRUE(eventually([&] { return lab2.matched() && rx9.matched(); })) << ros2.log();
  std::this_thread::sleep_for(200ms);  // the writers' side of the match (discovery runs both ways)

  std::int64_t t = t0;
  for (int k = 1; k <= 3; ++k) {
    t += 100'000'000;
    ASSERT_TRUE(writer.write(track("lab-2", t, 1.0)));  // published
    ASSERT_TRUE(writer.write(track("lab.2", t, 2.0)));  // same ROS name: refused
    ASSERT_TRUE(writer.write(track("---", t, 3.0)));    // no ROS name: refused
    ASSERT_TRUE(writer.write(track("rx9", t, nan)));    // bad_track
    auto asym = track("rx9", t + 1, 4.0);
    asym.covariance[1] = 0.5;                           // P_xy != P_yx: bad_track
    ASSERT_TRUE(writer.write(asym));
    auto late = track("rx9", std::int64_t{3'000'000'000} * 1'000'000'000, 5.0);  // year 2065: bad_stamp
    ASSERT_TRUE(writer.write(late));
    auto predicted = track("rx9", t + 2, 6.0);
    vlp::svc::set_string(predicted.status, "no_measurements");  // a prediction: not published
    ASSERT_TRUE(writer.write(predicted));
  }
  t += 100'000'000;
  ASSERT_TRUE(writer.write(track("rx9", t, 7.0)));  // the one good rx9 track
  ASSERT_TRUE(eventually([&] { return rx9.take().size() >= 1 && lab2.take().size() >= 3; })) << ros2.log();
  std::this_thread::sleep_for(300ms);  // anything wrongly published arrives by now

  for (const double x : lab2.take()) EXPECT_EQ(x, 1.0) << "lab.2 leaked into lab-2's topic";
  EXPECT_EQ(rx9.take(), std::vector<double>{7.0});

  ros2.signal(SIGTERM);
  const auto status = ros2.wait(10s);
  ASSERT_TRUE(status) << ros2.log();
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << ros2.log();
  const std::string out = ros2.log();
  EXPECT_NE(out.find("receiver 'lab.2' maps to ROS name 'lab_2' of receiver 'lab-2'"), std::string::npos) << out;
  EXPECT_NE(out.find("receiver '---' has no ROS name"), std::string::npos) << out;
  EXPECT_NE(out.find("dropped (refused_receiver): 6 in total"), std::string::npos) << out;
  EXPECT_NE(out.find("dropped (bad_track): 7 in total"), std::string::npos) << out;
  EXPECT_NE(out.find("dropped (bad_stamp): 3 in total"), std::string::npos) << out;
}

TEST(Ros2Service, FreshIdsDoNotLockOutAndSilentReceiversLoseTheirTopics) {
  const std::string log = (std::filesystem::temp_directory_path() / "test_ros2_service_ids.log").string();
  vlp::testing::Process ros2({std::string(VLP_BIN_DIR) + "/vlp-ros2", "--domain", std::to_string(kDomain), "--map",
                              std::string(VLP_SOURCE_DIR) + "/deploy/maps/paper-darkroom.toml", "--max-receivers", "4",
                              "--receiver-expiry-s", "1.5", "--probation-frames", "5"},
                             {}, log);
  vlp::svc::Participant p(kDomain);
  vlp::svc::Writer<vlp_TrackState> writer(p, vlp::svc::track_qos());
  ASSERT_TRUE(eventually([&] { return writer.matched() > 0; })) << ros2.log();
  std::int64_t t = vlp::svc::realtime_ns();

  // A peer publishes one ok track under each of 12 fresh ids, more than max_receivers:
  // first-come slots used to be theirs for good.
  for (int k = 0; k < 12; ++k) {
    t += 1'000'000;
    ASSERT_TRUE(writer.write(track("bogus-" + std::to_string(k), t, 1.0)));
    std::this_thread::sleep_for(20ms);
  }
  // A receiver of ours then publishes at 10 Hz: it displaces a probation entry and its
  // poses reach ROS.
  PoseReader late(p, "rt/vlp/rx_late/pose");
  std::size_t poses = 0;
  for (int k = 0; k < 50 && poses < 10; ++k) {
    t += 100'000'000;
    ASSERT_TRUE(writer.write(track("rx-late", t, 2.0)));
    std::this_thread::sleep_for(100ms);
    poses = late.take().size();
  }
  EXPECT_GE(poses, 10u) << "poses of a receiver that joined after the fresh ids\n" << ros2.log();
  ASSERT_TRUE(late.matched());

  // Silent for longer than receiver_expiry_s: its ROS writers are deleted.
  EXPECT_TRUE(eventually([&] { return !late.matched(); }, 6s)) << "rx-late's topic kept after its expiry\n"
                                                               << ros2.log();
  ros2.signal(SIGTERM);
  const auto status = ros2.wait(10s);
  ASSERT_TRUE(status) << ros2.log();
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << ros2.log();
  const std::string out = ros2.log();
  EXPECT_NE(out.find("receiver rx-late: expired, its topics deleted"), std::string::npos) << out;
  EXPECT_NE(out.find("displaced by a new id, its topics deleted"), std::string::npos) << out;
}

}  // namespace
