// vlp-ros2: the pipeline's tracks for ROS 2 nodes, without ROS. Per receiver it
// publishes the EKF state of every good TrackState as
//   rt/<namespace>/<receiver>/pose  geometry_msgs::msg::dds_::PoseWithCovarianceStamped_
//   rt/<namespace>/<receiver>/odom  nav_msgs::msg::dds_::Odometry_
// (idl/ros2/, the types and names rmw_cyclonedds uses) with ROS 2's default QoS,
// stamped with the track's source time (the end of the RSS window it was computed
// from), in the map's [room] frame_id. The 6x6 covariances take x, y (and vx, vy) from
// the track, z from the latest fix's z variance when it has one (3-D solving) or
// z_sigma_m, and give the never observed roll, pitch, yaw (and vz and the angular
// rates) unobserved_variance. docs/ros2.md has the reasons and the ROS side.
//
// Receiver ids become ROS name tokens (ros2_bridge.hpp); an id whose token another
// receiver already has is refused (counted, logged), never merged into its topics.
#include <spdlog/spdlog.h>

#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "geometry_msgs/msg/PoseWithCovarianceStamped_.h"
#include "nav_msgs/msg/Odometry_.h"
#include "ros2_bridge.hpp"
#include "vlp/config_error.hpp"
#include "vlp/map.hpp"
#include "vlp/svc/receiver_config.hpp"
#include "vlp/svc/receivers.hpp"
#include "vlp/svc/service.hpp"

namespace {

using vlp::ConfigError;
using vlp::svc::check;
using vlp::svc::Entity;

struct Ros2Config {
  std::string map_path;
  std::vector<std::string> receivers;  // allow-list: exact ids, fnmatch patterns; empty: every receiver
  std::string ros_namespace = "vlp";   // topics rt/<namespace>/<receiver>/{pose,odom}
  int ros_domain = -1;                 // publish on this DDS domain (ROS_DOMAIN_ID); -1: --domain's
  std::string child_frame_prefix;      // Odometry child_frame_id = prefix + receiver name
  double z_sigma_m = 0.01;             // receiver height uncertainty when z is not solved
  double unobserved_variance = 1e6;    // variance of what is never observed
  double max_blocking_ms = 10.0;       // longest a slow ROS reader may hold a write
  // Admission and expiry as in every service (receivers.hpp): a peer that publishes
  // tracks under fresh ids fills only probation slots and is forgotten, never locks out
  // a receiver that has been publishing good tracks.
  std::size_t max_receivers = 64;
  double receiver_expiry_s = 300.0;     // silence after which a receiver's topics are deleted
  std::uint64_t probation_frames = 50;  // ok tracks before a receiver is established
  double new_receivers_per_s = 20.0;    // admissions of new ids per second

  void validate() const {
    const char* s = "Ros2Config";
    if (map_path.empty()) throw ConfigError(s, 0, "map", "is required");
    if (!vlp::ros2::valid_namespace(ros_namespace))
      throw ConfigError(s, 0, "ros_namespace",
                        "must be ROS name tokens ([A-Za-z0-9_], not starting with a digit, no '__') "
                        "separated by '/', got '" + ros_namespace + "'");
    if (ros_domain < -1 || ros_domain > 232) throw ConfigError(s, 0, "ros_domain", "must be -1 or 0..232");
    if (!child_frame_prefix.empty() && !vlp::ros2::valid_namespace(child_frame_prefix + "x"))
      throw ConfigError(s, 0, "child_frame_prefix", "must be ROS name characters, got '" + child_frame_prefix + "'");
    if (!(std::isfinite(z_sigma_m) && z_sigma_m > 0.0)) throw ConfigError(s, 0, "z_sigma_m", "must be finite and > 0");
    if (!(std::isfinite(unobserved_variance) && unobserved_variance > 0.0))
      throw ConfigError(s, 0, "unobserved_variance", "must be finite and > 0");
    if (!(std::isfinite(max_blocking_ms) && max_blocking_ms >= 0.0))
      throw ConfigError(s, 0, "max_blocking_ms", "must be finite and >= 0");
    if (max_receivers == 0 || max_receivers > 1024) throw ConfigError(s, 0, "max_receivers", "must be 1..1024");
    if (!(std::isfinite(receiver_expiry_s) && receiver_expiry_s > 0.0))
      throw ConfigError(s, 0, "receiver_expiry_s", "must be finite and > 0");
    if (!(std::isfinite(new_receivers_per_s) && new_receivers_per_s > 0.0))
      throw ConfigError(s, 0, "new_receivers_per_s", "must be finite and > 0");
  }

  vlp::svc::ReceiverLimits limits() const {
    vlp::svc::ReceiverLimits l;
    l.max_receivers = max_receivers;
    l.expiry_s = receiver_expiry_s;
    l.probation_frames = probation_frames;
    l.new_per_s = new_receivers_per_s;
    return l;
  }
};

class Ros2Bridge {
 public:
  Ros2Bridge(vlp::svc::Service& svc, const Ros2Config& cfg, const vlp::RoomMap& map)
      : svc_(svc),
        cfg_(cfg),
        frame_id_(map.frame_id),
        height_m_(map.receiver.height_m),
        table_(cfg.limits(), vlp::svc::IdFilter(cfg.receivers), [this](const std::string& id, Entry& e, const char* why) {
          if (!e.state) return;
          by_name_.erase(e.state->ros_name);
          spdlog::info("receiver {}: {}, its topics deleted", id, why);
        }) {
    if (cfg.ros_domain >= 0 && cfg.ros_domain != svc.common().domain)
      own_participant_ = std::make_unique<vlp::svc::Participant>(static_cast<dds_domainid_t>(cfg.ros_domain));
    qos_ = vlp::svc::ros2_default_qos();
    dds_qset_reliability(qos_.get(), DDS_RELIABILITY_RELIABLE,
                         static_cast<dds_duration_t>(std::llround(cfg.max_blocking_ms * 1e6)));
    spdlog::info("map {}: frame_id '{}'; topics rt/{}{}<receiver>/{{pose,odom}}{}; receivers: {}", cfg.map_path,
                 frame_id_, cfg.ros_namespace, cfg.ros_namespace.empty() ? "" : "/",
                 cfg.ros_domain >= 0 ? fmt::format(" on domain {}", cfg.ros_domain) : std::string(),
                 table_.filter().describe());
  }

  void expire() { table_.expire(vlp::svc::monotonic_s()); }

  void on_fix(const vlp_Fix& f) {
    Entry* e = receiver(std::string(vlp::svc::get_string(f.receiver_id)));
    if (!e) return;
    Receiver* r = e->state.get();
    // A solved height (3-D mode) has a variance; in 2-D the fix's z is the map's
    // nominal height with variance 0, which is not a measurement.
    if (std::isfinite(f.z_m) && std::isfinite(f.covariance[8]) && f.covariance[8] > 0.0) {
      r->z_m = f.z_m;
      r->z_variance_m2 = f.covariance[8];
    }
  }

  void on_track(const vlp_TrackState& t) {
    const std::string id(vlp::svc::get_string(t.receiver_id));
    if (vlp::svc::get_string(t.status) != "ok") return;  // a prediction only: no measurement
    Entry* e = receiver(id);
    if (!e) return;
    Receiver* r = e->state.get();
    auto& drops = svc_.drops();
    if (!(std::isfinite(t.x_m) && std::isfinite(t.y_m) && std::isfinite(t.vx_mps) && std::isfinite(t.vy_mps)) ||
        !vlp::ros2::usable_track_covariance(t.covariance))
      return drops.drop("bad_track", fmt::format("{}: non-finite state or unusable covariance", id));
    const auto stamp = vlp::ros2::ros_time(t.source_time_ns);
    if (!stamp) return drops.drop("bad_stamp", fmt::format("{}: {} ns does not fit a ROS time", id, t.source_time_ns));

    const auto pose_cov = vlp::ros2::pose_covariance(t.covariance, r->z_variance_m2, cfg_.unobserved_variance);
    geometry_msgs_msg_dds__PoseWithCovariance_ pwc{};
    pwc.pose.position.x = t.x_m;
    pwc.pose.position.y = t.y_m;
    pwc.pose.position.z = r->z_m;
    pwc.pose.orientation.w = 1.0;  // unknown: identity, with unobserved_variance above
    std::copy(pose_cov.begin(), pose_cov.end(), pwc.covariance);
    std_msgs_msg_dds__Header_ header{};
    header.stamp.sec = stamp->sec;
    header.stamp.nanosec = stamp->nanosec;
    header.frame_id = frame_id_.data();

    geometry_msgs_msg_dds__PoseWithCovarianceStamped_ pose{};
    pose.header = header;
    pose.pose = pwc;
    write(r->pose, &pose, id, "pose_write_timeout");

    nav_msgs_msg_dds__Odometry_ odom{};
    odom.header = header;
    odom.child_frame_id = r->child_frame_id.data();
    odom.pose = pwc;
    odom.twist.twist.linear.x = t.vx_mps;
    odom.twist.twist.linear.y = t.vy_mps;
    const auto twist_cov = vlp::ros2::twist_covariance(t.covariance, cfg_.unobserved_variance);
    std::copy(twist_cov.begin(), twist_cov.end(), odom.twist.covariance);
    write(r->odom, &odom, id, "odom_write_timeout");
    table_.good(*e);
  }

 private:
  struct Publication {
    Entity topic;
    Entity writer;
  };
  struct Receiver {
    std::string ros_name;
    std::string child_frame_id;
    Publication pose, odom;
    double z_m = 0.0;
    double z_variance_m2 = 0.0;
  };

  const vlp::svc::Participant& ros_participant() {
    return own_participant_ ? *own_participant_ : svc_.participant();
  }

  Publication publication(const dds_topic_descriptor_t& desc, const std::string& name) {
    const dds_entity_t p = ros_participant().get();
    Publication pub;
    pub.topic = Entity(check(dds_create_topic(p, &desc, name.c_str(), qos_.get(), nullptr), "dds_create_topic"));
    pub.writer = Entity(check(dds_create_writer(p, pub.topic.get(), qos_.get(), nullptr), "dds_create_writer"));
    return pub;
  }

  void write(const Publication& pub, const void* sample, const std::string& id, const char* timeout_reason) {
    const dds_return_t rc = dds_write(pub.writer.get(), sample);
    if (rc == DDS_RETCODE_TIMEOUT)
      return svc_.drops().drop(timeout_reason, fmt::format("{}: a reliable ROS reader is too slow", id));
    check(rc, "dds_write");
  }

  using Table = vlp::svc::ReceiverTable<std::unique_ptr<Receiver>>;
  using Entry = Table::Entry;

  // The receiver's entry with its publications, created on admission; nullptr when it is
  // not wanted or refused (counted).
  Entry* receiver(const std::string& id) {
    auto& drops = svc_.drops();
    if (!vlp::svc::checked_id(id, drops)) return nullptr;
    if (!table_.filter().allows(id)) return nullptr;
    if (Entry* e = table_.find(id)) {
      e->last_seen_s = vlp::svc::monotonic_s();
      return e;
    }
    // Checked on every sample, not remembered: a name another receiver holds is free
    // again once that receiver expires.
    const auto name = vlp::ros2::ros_name(id);
    std::string why;
    if (!name) why = "has no ROS name (no letter or digit)";
    else if (const auto other = by_name_.find(*name); other != by_name_.end())
      why = fmt::format("maps to ROS name '{}' of receiver '{}'", *name, other->second);
    if (!why.empty()) {
      // Each refused id once in the log (the drop log is rate-limited per reason).
      if (refused_.size() < 4 * cfg_.max_receivers && refused_.insert(id).second)
        spdlog::warn("receiver '{}' {}: not published", id, why);
      drops.drop("refused_receiver", fmt::format("receiver '{}' {}: not published", id, why));
      return nullptr;
    }
    Entry* e = table_.admit(id, vlp::svc::monotonic_s(), drops);  // counts too_many_receivers, new_id_limited
    if (!e) return nullptr;
    auto r = std::make_unique<Receiver>();
    r->ros_name = *name;
    r->child_frame_id = cfg_.child_frame_prefix + *name;
    r->z_m = height_m_;
    r->z_variance_m2 = cfg_.z_sigma_m * cfg_.z_sigma_m;
    const std::string base = "rt/" + cfg_.ros_namespace + (cfg_.ros_namespace.empty() ? "" : "/") + *name;
    r->pose = publication(geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc, base + "/pose");
    r->odom = publication(nav_msgs_msg_dds__Odometry__desc, base + "/odom");
    spdlog::info("receiver {}: publishing {}/pose and {}/odom (child frame {})", id, base, base, r->child_frame_id);
    by_name_[*name] = id;
    e->state = std::move(r);
    return e;
  }

  vlp::svc::Service& svc_;
  const Ros2Config& cfg_;
  std::string frame_id_;
  double height_m_;
  std::unique_ptr<vlp::svc::Participant> own_participant_;
  vlp::svc::Qos qos_;
  Table table_;
  std::map<std::string, std::string> by_name_;  // ROS name -> receiver id (of the table's entries)
  std::set<std::string> refused_;  // ids whose refusal was logged (bounded)
};

}  // namespace

int main(int argc, char** argv) {
  return vlp::svc::run_main(argc, argv, [](int ac, char** av) {
    vlp::svc::Service svc("vlp-ros2", "Publishes tracks as ROS 2 pose and odometry topics (no ROS needed)");
    Ros2Config cfg;
    auto& o = svc.options();
    o.add("map", cfg.map_path, "room map TOML ([room] frame_id, receiver height)");
    o.add("receivers", cfg.receivers,
          "publish only these receivers: exact ids or fnmatch patterns (repeatable; default all)", "--receiver");
    o.add("ros_namespace", cfg.ros_namespace, "ROS namespace of the topics: /<ns>/<receiver>/pose");
    o.add("ros_domain", cfg.ros_domain, "DDS domain of the ROS 2 side (ROS_DOMAIN_ID); -1: --domain's");
    o.add("child_frame_prefix", cfg.child_frame_prefix, "Odometry child_frame_id = this + receiver name");
    o.add("z_sigma_m", cfg.z_sigma_m, "receiver height sigma when z is not solved, m");
    o.add("unobserved_variance", cfg.unobserved_variance, "covariance diagonal of unobserved terms");
    o.add("max_blocking_ms", cfg.max_blocking_ms, "longest a slow ROS reader may block a write");
    o.add("max_receivers", cfg.max_receivers, "receivers published at most (besides those named in receivers)");
    o.add("receiver_expiry_s", cfg.receiver_expiry_s, "a receiver silent this long loses its topics, s");
    o.add("probation_frames", cfg.probation_frames, "ok tracks before a new receiver is established");
    o.add("new_receivers_per_s", cfg.new_receivers_per_s, "new receiver ids admitted per second at most");
    svc.parse(ac, av);
    svc.validate(cfg);
    const vlp::RoomMap map = vlp::parse_map(vlp::svc::read_config_file(cfg.map_path), cfg.map_path);
    Ros2Bridge bridge(svc, cfg, map);
    svc.on_tick([&] { bridge.expire(); });
    svc.subscribe<vlp_Fix>([&](const vlp_Fix& f, const dds_sample_info_t&) { bridge.on_fix(f); });
    svc.subscribe<vlp_TrackState>([&](const vlp_TrackState& t, const dds_sample_info_t&) { bridge.on_track(t); });
    return svc.run();
  });
}
