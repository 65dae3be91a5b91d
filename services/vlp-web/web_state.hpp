#pragma once
// vlp-web's view of the pipeline, without DDS or HTTP: the latest fix, track, noise and
// link status of every receiver, a bounded trail of track positions, and the JSON the
// page receives over server-sent events. Not thread-safe: vlp-web holds one mutex.
//
// Any peer can publish under ids it invents (issue 9): the receivers are a ReceiverTable
// (vlp/svc/receivers.hpp) as in the services, so fresh ids never displace a receiver
// that has sent probation_frames good frames (an ok fix or track of one RSS window counts
// once, so a peer publishing both is no faster), new ids get in at most
// new_per_s a second (and one that keeps sending during a flood of them still does),
// ids the allow-list names are always shown, and a receiver silent for expiry_s is
// forgotten.
#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "vlp/map.hpp"
#include "vlp/svc/receivers.hpp"

namespace vlp::web {

struct WebLimits {
  std::size_t max_receivers = 64;  // ids beyond are refused: bounds the state and the JSON
  std::size_t trail_points = 300;  // per receiver (30 s at 10 Hz)
  double stale_s = 1.0;            // no fix for longer: the receiver is marked stale
  double expiry_s = 300.0;         // no sample for longer: the receiver is forgotten
  std::uint64_t probation_frames = 50;  // good frames before fresh ids cannot displace it
  double new_per_s = 20.0;         // new ids admitted per second
};

struct FixIn {
  std::string receiver_id;
  double x_m = 0, y_m = 0, hdop = 0;
  std::string status;
  std::int64_t source_time_ns = 0;  // the RSS window's: a frame's fix and track share it
};

struct TrackIn {
  std::string receiver_id;
  double x_m = 0, y_m = 0, vx_mps = 0, vy_mps = 0;
  std::array<double, 16> covariance{};  // row-major 4x4 over [x, y, vx, vy]
  std::string status;
  std::int64_t source_time_ns = 0;
};

struct NoiseIn {
  std::string receiver_id, led_id;
  double sigma = 0, N = 0, rate_hz = 0, fit_tau_lo_s = 0, fit_tau_hi_s = 0;
  std::uint64_t sample_count = 0;
  std::vector<std::pair<double, double>> curve;  // (tau_s, overlapping Allan deviation)
  bool ok = false;
  std::string message;
};

struct StatusIn {
  std::string receiver_id;
  bool connected = false;
  std::uint64_t frames_ok = 0, lost_frames = 0;
};

// The 1-sigma error ellipse of a 2x2 covariance [[sxx, sxy], [sxy, syy]]: semi-axes
// a >= b and the angle of a from the x axis, in (-pi/2, pi/2]. nullopt unless the
// matrix is finite and positive semi-definite.
struct Ellipse {
  double a_m, b_m, angle_rad;
};
std::optional<Ellipse> error_ellipse(double sxx, double sxy, double syy);

// What a page has already received: trail points and noise changes up to these numbers.
struct Cursor {
  std::uint64_t trail_seq = 0;
  std::uint64_t noise_seq = 0;
};

class WebState {
 public:
  // allowed: the `receivers` allow-list (ids named exactly are always admitted).
  WebState(RoomMap map, WebLimits limits, vlp::svc::IdFilter allowed = {});

  // Each returns false when the sample was refused, and refusal() says why: an empty id,
  // one the allow-list does not name, a new id beyond the admission rate or when every
  // one of max_receivers is established, or (noise) an LED not in the map. now_ns: the
  // host clock (rates, staleness, expiry).
  bool on_fix(const FixIn& f, std::int64_t now_ns);
  bool on_track(const TrackIn& t, std::int64_t now_ns);
  bool on_noise(const NoiseIn& n, std::int64_t now_ns);
  bool on_status(const StatusIn& s, std::int64_t now_ns);
  // The reason of the last refusal, a drop reason: "empty_id", "not_allowed",
  // "new_id_limited", "too_many_receivers", "unknown_led".
  const char* refusal() const { return refusal_; }

  // Forgets the receivers silent for expiry_s; how many.
  std::size_t expire(std::int64_t now_ns);

  // The room: name, size, frame and LEDs.
  nlohmann::json map_json() const;
  // Every receiver's latest state with its marks and rates at now_ns, the trail points
  // and noise estimates newer than the cursor, which it advances. A default cursor
  // gives a page that just connected everything there is.
  nlohmann::json update(std::int64_t now_ns, Cursor& cursor) const;

  std::size_t receiver_count() const { return table_.size(); }

 private:
  struct Noise {
    NoiseIn value;
    std::uint64_t seq;
  };
  struct TrailPoint {
    std::uint64_t seq;
    double x, y;
  };
  struct Receiver {
    std::optional<FixIn> fix;
    std::optional<TrackIn> track;
    std::optional<StatusIn> status;
    std::int64_t last_fix_ns = 0;
    std::deque<std::int64_t> fix_arrivals, track_arrivals;  // the last second's
    std::deque<TrailPoint> trail;
    std::map<std::string, Noise> noise;  // by LED id
    std::uint64_t noise_seq = 0;         // newest of noise
  };

  using Table = vlp::svc::ReceiverTable<Receiver>;

  Table::Entry* receiver(const std::string& id, std::int64_t now_ns);
  static vlp::svc::ReceiverLimits table_limits(const WebLimits& l);

  RoomMap map_;
  WebLimits limits_;
  Table table_;
  std::uint64_t trail_seq_ = 0, noise_seq_ = 0;
  const char* refusal_ = "";
};

// One server-sent event, "event: NAME\ndata: JSON\n\n". The JSON is ASCII (every
// non-ASCII character escaped) with invalid UTF-8 replaced by U+FFFD, so no byte of an
// id can end the data line or the event.
std::string sse_event(std::string_view name, const nlohmann::json& data);

}  // namespace vlp::web
