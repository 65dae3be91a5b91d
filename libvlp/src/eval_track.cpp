#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "vlp/config_error.hpp"
#include "vlp/eval.hpp"

namespace vlp {

std::string_view to_string(TrackPath p) {
  switch (p) {
    case TrackPath::triangle: return "triangle";
    case TrackPath::smooth_walk: return "smooth_walk";
    case TrackPath::stop_and_go: return "stop_and_go";
  }
  return "unknown";
}

namespace {

const Trajectory& paper_triangle() {
  static const Trajectory triangle = Trajectory::paper_triangle();
  return triangle;
}

}  // namespace

double track_path_lap_s(TrackPath p) { return p == TrackPath::triangle ? paper_triangle().duration_s() : 20.0; }

Eigen::Vector2d track_path_position(TrackPath p, double t_s) {
  const double t = std::fmod(t_s, track_path_lap_s(p));
  switch (p) {
    case TrackPath::triangle: return paper_triangle().at(t);
    case TrackPath::smooth_walk: {
      const double w = 2.0 * std::numbers::pi / 20.0;
      return {2.5 + 1.8 * std::sin(w * t), 2.5 + 1.5 * std::sin(2.0 * w * t)};
    }
    case TrackPath::stop_and_go: {
      const Eigen::Vector2d c[] = {{1.0, 1.0}, {4.0, 1.0}, {4.0, 4.0}, {1.0, 4.0}, {1.0, 1.0}};
      double s = t;
      for (int k = 0; k < 4; ++k) {
        if (s <= 2.0) return c[k];
        s -= 2.0;
        if (s <= 3.0) return c[k] + (c[k + 1] - c[k]) * (s / 3.0);
        s -= 3.0;
      }
      return c[4];
    }
  }
  return Eigen::Vector2d::Constant(std::nan(""));
}

void TrackStudyConfig::validate() const {
  const auto fail = [](const char* key, const std::string& why) { throw ConfigError("TrackStudyConfig", 0, key, why); };
  if (!(std::isfinite(rate_hz) && rate_hz >= 0.1 && rate_hz <= 1000.0)) fail("rate_hz", "must be in [0.1, 1000]");
  if (laps < 1) fail("laps", "must be at least 1");
  if (seeds < 1) fail("seeds", "must be at least 1");
  if (!(std::isfinite(gap_from_s) && gap_from_s >= 0.0)) fail("gap_from_s", "must be finite and >= 0");
  if (!(std::isfinite(gap_s) && gap_s >= 0.0)) fail("gap_s", "must be finite and >= 0");
  noise.validate();
  tracker.validate();
}

namespace {

// The error d inside the 95 % ellipse of its covariance P.
bool inside_95(const Eigen::Matrix2d& P, const Eigen::Vector2d& d) {
  return horizontal_nees(P, d) <= chi_square_quantile(0.05, 2);  // false for NaN
}

}  // namespace

TrackStudy run_track_study(const RoomMap& map, const TrackStudyConfig& config, std::uint64_t seed) {
  config.validate();
  TrackStudy out;
  double track_sum = 0.0, fix_sum = 0.0, paired_track = 0.0, paired_fix = 0.0;
  std::size_t inside = 0, fix_inside = 0, paired = 0;
  const double dt = 1.0 / config.rate_hz;
  const double duration_s = config.laps * track_path_lap_s(config.path);
  const Eigen::Vector2d centre = map.size_m.head<2>() / 2.0;
  for (int run = 0; run < config.seeds; ++run) {
    RssSimulator sim(map, config.noise, seed + static_cast<std::uint64_t>(run));
    Tracker tracker(map, config.tracker);
    if (config.allan_r) {
      // As the live system: each LED's noise from a static recording first (Section V.B.a).
      const Eigen::VectorXd sigma = measure_noise_allan(sim, sim.place(centre), config.calibration);
      for (std::size_t i = 0; i < map.leds.size(); ++i) tracker.set_noise_sigma(i, sigma[static_cast<Eigen::Index>(i)]);
    }
    for (int k = 0; k * dt <= duration_s; ++k) {
      const double t = k * dt;
      const Eigen::Vector2d truth = track_path_position(config.path, t);
      const Eigen::VectorXd rss = sim.measure(sim.place(truth), dt);
      if (t >= config.gap_from_s && t < config.gap_from_s + config.gap_s) continue;  // lost, never seen
      const TrackerOutput o = tracker.step(t, rss);
      ++out.frames;
      if (o.step.status == TrackStatus::reset) ++out.resets;
      double fix_e = std::numeric_limits<double>::quiet_NaN();  // of an ok fix
      if (o.fix.ok()) {
        const Eigen::Vector2d d = o.fix.position_m.head<2>() - truth;
        fix_e = d.norm();
        fix_sum += fix_e;
        ++out.fixes_ok;
        fix_inside += inside_95(o.fix.covariance.topLeftCorner<2, 2>(), d);
      }
      if (!o.have_track) continue;
      const Eigen::Vector2d d = o.position_m - truth;
      const double e = d.norm();
      track_sum += e;
      ++out.tracked;
      if (o.fix.ok()) {
        paired_track += e;
        paired_fix += fix_e;
        ++paired;
      }
      if (o.step.status == TrackStatus::ok) {
        out.worst_ok_m = std::max(out.worst_ok_m, e);
        out.ok_far += e > 0.5;
      }
      if ((o.position_m.array() < 0.0).any() || (o.position_m.array() > map.size_m.head<2>().array()).any())
        ++out.outside;
      inside += inside_95(o.covariance.topLeftCorner<2, 2>(), d);
    }
  }
  if (out.tracked > 0) {
    out.track_mean_m = track_sum / static_cast<double>(out.tracked);
    out.inside_95 = static_cast<double>(inside) / static_cast<double>(out.tracked);
  }
  if (out.fixes_ok > 0) {
    out.fix_mean_m = fix_sum / static_cast<double>(out.fixes_ok);
    // With C_R I the fixes' covariance is in units of C_R = 1: no scale to test.
    if (config.allan_r) out.fix_inside_95 = static_cast<double>(fix_inside) / static_cast<double>(out.fixes_ok);
  }
  if (paired > 0) out.ratio = paired_track / paired_fix;
  return out;
}

}  // namespace vlp
