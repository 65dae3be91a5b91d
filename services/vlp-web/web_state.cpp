#include "web_state.hpp"

#include <algorithm>
#include <cmath>

namespace vlp::web {

using nlohmann::json;

namespace {

constexpr std::int64_t kSecondNs = 1'000'000'000;

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

void add_arrival(std::deque<std::int64_t>& q, std::int64_t now_ns) {
  q.push_back(now_ns);
  while (!q.empty() && q.front() <= now_ns - kSecondNs) q.pop_front();
}

// Arrivals in the second before now_ns: the live rate in Hz.
std::size_t last_second(const std::deque<std::int64_t>& q, std::int64_t now_ns) {
  return static_cast<std::size_t>(
      std::count_if(q.begin(), q.end(), [&](std::int64_t t) { return t > now_ns - kSecondNs && t <= now_ns; }));
}

}  // namespace

std::optional<Ellipse> error_ellipse(double sxx, double sxy, double syy) {
  if (!(std::isfinite(sxx) && std::isfinite(sxy) && std::isfinite(syy))) return std::nullopt;
  const double mean = 0.5 * (sxx + syy);
  const double half_diff = 0.5 * (sxx - syy);
  const double r = std::hypot(half_diff, sxy);
  const double l1 = mean + r, l2 = mean - r;
  // Rounding may leave a singular matrix's small eigenvalue slightly negative.
  const double tol = 1e-12 * std::max(1.0, std::abs(l1));
  if (l2 < -tol) return std::nullopt;
  double angle = 0.5 * std::atan2(2.0 * sxy, sxx - syy);
  if (angle <= -M_PI / 2) angle += M_PI;
  return Ellipse{std::sqrt(l1), std::sqrt(std::max(0.0, l2)), angle};
}

WebState::WebState(RoomMap map, WebLimits limits, vlp::svc::IdFilter allowed)
    : map_(std::move(map)), limits_(limits), table_(table_limits(limits), std::move(allowed)) {}

vlp::svc::ReceiverLimits WebState::table_limits(const WebLimits& l) {
  vlp::svc::ReceiverLimits t;
  t.max_receivers = l.max_receivers;
  t.expiry_s = l.expiry_s;
  t.probation_frames = l.probation_frames;
  t.new_per_s = l.new_per_s;
  return t;
}

WebState::Table::Entry* WebState::receiver(const std::string& id, std::int64_t now_ns) {
  if (id.empty()) {
    refusal_ = "empty_id";
    return nullptr;
  }
  Table::Refusal why{};
  Table::Entry* e = table_.admit(id, static_cast<double>(now_ns) * 1e-9, &why);
  if (!e) {
    refusal_ = why == Table::Refusal::not_allowed ? "not_allowed"
               : why == Table::Refusal::busy      ? "new_id_limited"
                                                  : "too_many_receivers";
  }
  return e;
}

std::size_t WebState::expire(std::int64_t now_ns) { return table_.expire(static_cast<double>(now_ns) * 1e-9); }

bool WebState::on_fix(const FixIn& f, std::int64_t now_ns) {
  Table::Entry* e = receiver(f.receiver_id, now_ns);
  if (!e) return false;
  Receiver* r = &e->state;
  r->fix = f;
  r->last_fix_ns = now_ns;
  add_arrival(r->fix_arrivals, now_ns);
  if (f.status == "ok" || f.status == "outliers_dropped") table_.good(*e, f.source_time_ns);
  return true;
}

bool WebState::on_track(const TrackIn& t, std::int64_t now_ns) {
  Table::Entry* e = receiver(t.receiver_id, now_ns);
  if (!e) return false;
  Receiver* r = &e->state;
  r->track = t;
  add_arrival(r->track_arrivals, now_ns);
  if (std::isfinite(t.x_m) && std::isfinite(t.y_m)) {
    r->trail.push_back({++trail_seq_, t.x_m, t.y_m});
    while (r->trail.size() > limits_.trail_points) r->trail.pop_front();
  }
  if (t.status == "ok") table_.good(*e, t.source_time_ns);
  return true;
}

bool WebState::on_noise(const NoiseIn& n, std::int64_t now_ns) {
  if (!map_.find(n.led_id)) {
    refusal_ = "unknown_led";
    return false;
  }
  Table::Entry* e = receiver(n.receiver_id, now_ns);
  if (!e) return false;
  Receiver* r = &e->state;
  r->noise_seq = ++noise_seq_;
  r->noise[n.led_id] = Noise{n, r->noise_seq};
  return true;
}

bool WebState::on_status(const StatusIn& s, std::int64_t now_ns) {
  Table::Entry* e = receiver(s.receiver_id, now_ns);
  if (!e) return false;
  e->state.status = s;
  return true;
}

json WebState::map_json() const {
  json leds = json::array();
  for (const auto& led : map_.leds)
    leds.push_back({{"id", led.id},
                    {"x_m", led.position_m.x()},
                    {"y_m", led.position_m.y()},
                    {"z_m", led.position_m.z()}});
  return {{"name", map_.name},
          {"frame_id", map_.frame_id},
          {"size_m", {map_.size_m.x(), map_.size_m.y(), map_.size_m.z()}},
          {"receiver_height_m", map_.receiver.height_m},
          {"leds", leds}};
}

json WebState::update(std::int64_t now_ns, Cursor& cursor) const {
  json out_receivers = json::array();
  json noise = json::object();
  table_.for_each([&](const std::string& id, const Table::Entry& entry) {
    const Receiver& r = entry.state;
    json rx = {{"id", id}};
    const bool disconnected = r.status && !r.status->connected;
    const double age_s = r.fix ? static_cast<double>(now_ns - r.last_fix_ns) * 1e-9 : NAN;
    const bool stale = !r.fix || age_s > limits_.stale_s;
    rx["mark"] = disconnected ? "disconnected" : stale ? "stale" : "ok";
    rx["connected"] = r.status ? json(r.status->connected) : json(nullptr);
    rx["fix_age_s"] = num(age_s);
    rx["fix_hz"] = last_second(r.fix_arrivals, now_ns);
    rx["track_hz"] = last_second(r.track_arrivals, now_ns);
    rx["frames_lost"] = r.status ? json(r.status->lost_frames) : json(nullptr);
    rx["fix"] = r.fix ? json{{"x_m", num(r.fix->x_m)},
                             {"y_m", num(r.fix->y_m)},
                             {"hdop", num(r.fix->hdop)},
                             {"status", r.fix->status}}
                      : json(nullptr);
    if (r.track) {
      const auto& P = r.track->covariance;
      json ellipse = nullptr;
      if (const auto e = error_ellipse(P[0], P[1], P[5]))
        ellipse = {{"a_m", e->a_m}, {"b_m", e->b_m}, {"angle_rad", e->angle_rad}};
      rx["track"] = {{"x_m", num(r.track->x_m)},   {"y_m", num(r.track->y_m)},
                     {"vx_mps", num(r.track->vx_mps)}, {"vy_mps", num(r.track->vy_mps)},
                     {"ellipse", ellipse},          {"status", r.track->status}};
    } else {
      rx["track"] = nullptr;
    }
    json trail = json::array();
    for (const TrailPoint& p : r.trail)
      if (p.seq > cursor.trail_seq) trail.push_back({p.x, p.y});
    rx["trail"] = trail;
    out_receivers.push_back(std::move(rx));

    if (r.noise_seq > cursor.noise_seq) {
      json leds = json::object();
      for (const auto& [led, n] : r.noise) {
        json curve = json::array();
        for (const auto& [tau, adev] : n.value.curve) curve.push_back({num(tau), num(adev)});
        leds[led] = {{"sigma", num(n.value.sigma)},
                     {"N", num(n.value.N)},
                     {"rate_hz", num(n.value.rate_hz)},
                     {"sample_count", n.value.sample_count},
                     {"fit_tau_s", {num(n.value.fit_tau_lo_s), num(n.value.fit_tau_hi_s)}},
                     {"curve", curve},
                     {"ok", n.value.ok},
                     {"message", n.value.message}};
      }
      noise[id] = std::move(leds);
    }
  });
  cursor.trail_seq = trail_seq_;
  cursor.noise_seq = noise_seq_;
  return {{"time_ns", now_ns}, {"stale_s", limits_.stale_s}, {"receivers", out_receivers}, {"noise", noise}};
}

std::string sse_event(std::string_view name, const json& data) {
  std::string out = "event: ";
  out += name;
  out += "\ndata: ";
  out += data.dump(-1, ' ', true, json::error_handler_t::replace);
  out += "\n\n";
  return out;
}

}  // namespace vlp::web
