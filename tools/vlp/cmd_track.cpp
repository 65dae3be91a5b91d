// vlp track: the tracker (ALSQ fixes and the EKF of Table II, tracker.hpp) over the rows
// of an RSS CSV in time order.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <numbers>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "estimator_options.hpp"
#include "io.hpp"
#include "vlp/tracker.hpp"

namespace vlp::tool {
namespace {

struct TrackOptions {
  std::string map_path, noise_path, csv_path;
  double accel_noise_mps2 = walking_ekf().accel_noise_mps2;
  double max_ok_sigma_m = EkfConfig{}.max_ok_sigma_m;
  std::string gain = "fixed";  // or estimate (EkfConfig::estimate_gain)
  EstimatorOptions estimator;
  bool json = false;
};

nlohmann::json ids(const RoomMap& map, const std::vector<std::size_t>& idx) {
  auto a = nlohmann::json::array();
  for (auto i : idx) a.push_back(map.leds[i].id);
  return a;
}

double degrees(double slope) { return std::atan(slope) * 180.0 / std::numbers::pi; }

int run_track(const TrackOptions& o) {
  RoomMap map = load_map(o.map_path);
  TrackerConfig cfg;
  cfg.ekf.accel_noise_mps2 = o.accel_noise_mps2;
  cfg.ekf.max_ok_sigma_m = o.max_ok_sigma_m;
  cfg.ekf.estimate_tilt = o.estimator.apply_tilt(map);
  cfg.ekf.tilt_sigma = o.estimator.tilt_sigma;
  cfg.ekf.estimate_gain = o.gain == "estimate";
  cfg.noise = o.estimator.noise();
  Tracker tracker(map, cfg);
  const Eigen::VectorXd sigma = noise_vector(o.noise_path, map);
  for (Eigen::Index i = 0; i < sigma.size(); ++i) tracker.set_noise_sigma(static_cast<std::size_t>(i), sigma[i]);
  RssTable table = read_rss_csv(o.csv_path, map);
  for (const auto& w : table.warnings) std::cerr << "vlp track: warning: " << w << "\n";
  // Rows out of time order are tracked in order, and rows sharing a time step by 0 s:
  // either way the file is not what a receiver logs, so say where it starts.
  std::size_t back = 0, same = 0;
  int first_back = 0, first_same = 0;
  for (std::size_t k = 1; k < table.rows.size(); ++k)
    if (table.rows[k].t < table.rows[k - 1].t && back++ == 0) first_back = table.rows[k].line;
  std::stable_sort(table.rows.begin(), table.rows.end(),
                   [](const auto& a, const auto& b) { return a.t < b.t; });
  for (std::size_t k = 1; k < table.rows.size(); ++k)
    if (table.rows[k].t == table.rows[k - 1].t && same++ == 0) first_same = table.rows[k].line;
  if (back > 0)
    std::cerr << "vlp track: warning: " << o.csv_path << ":" << first_back << ": " << back
              << " rows with a time before the previous row's (the first here): tracked in time order\n";
  if (same > 0)
    std::cerr << "vlp track: warning: " << o.csv_path << ":" << first_same << ": " << same
              << " rows with the time of the row before (the first here): each is one more update at that time\n";
  const auto truth_x = table.extra_index("true_x_m"), truth_y = table.extra_index("true_y_m");
  // A heading column turns the estimated tilt with the carrier (Tracker::turn).
  const auto heading = table.extra_index("heading_deg");
  double last_heading = std::numeric_limits<double>::quiet_NaN();

  if (!o.json)
    std::printf("%12s %9s %9s %8s %8s %7s  %s\n", "t", "x_m", "y_m", "vx_mps", "vy_mps", "sd_m", "status");
  for (const auto& row : table.rows) {
    const Eigen::VectorXd rss = Eigen::Map<const Eigen::VectorXd>(row.rss.data(), row.rss.size());
    if (heading && std::isfinite(row.extra[*heading])) {
      const double h = row.extra[*heading] * std::numbers::pi / 180.0;
      if (std::isfinite(last_heading)) tracker.turn(std::remainder(h - last_heading, 2.0 * std::numbers::pi));
      last_heading = h;
    }
    // The row's sigma_<LED id> (NaN where none): the tracker puts them over --noise's.
    const Eigen::VectorXd row_sigma = Eigen::Map<const Eigen::VectorXd>(row.sigma.data(), row.sigma.size());
    const TrackerOutput out = tracker.step(row.t, rss, row_sigma);
    const std::string status(to_string(out.step.status));
    if (o.json) {
      nlohmann::json j{{"t", row.t},
                       {"x_m", out.position_m.x()},
                       {"y_m", out.position_m.y()},
                       {"vx_mps", out.velocity_mps.x()},
                       {"vy_mps", out.velocity_mps.y()},
                       {"sd_m", out.position_sigma_m},
                       {"cov_m2", {out.covariance(0, 0), out.covariance(0, 1), out.covariance(1, 1)}},
                       {"status", status},
                       {"leds_used", out.step.leds_used},
                       {"leds_gated", out.step.leds_gated},
                       {"rejected", ids(map, out.rejected)},
                       {"fix", {{"x_m", out.fix.position_m.x()},
                                {"y_m", out.fix.position_m.y()},
                                {"status", std::string(to_string(out.fix.status))}}}};
      if (tracker.config().ekf.estimate_tilt && out.have_track)  // or the map's model_tilt_error
        j["tilt_deg"] = {degrees(out.tilt.x()), degrees(out.tilt.y())};
      if (cfg.ekf.estimate_gain && out.have_track) j["gain"] = out.gain;
      if (!out.step.message.empty()) j["message"] = out.step.message;
      if (truth_x && truth_y && out.have_track)
        j["error_m"] = std::hypot(out.position_m.x() - row.extra[*truth_x], out.position_m.y() - row.extra[*truth_y]);
      std::cout << j.dump() << "\n";  // nlohmann writes NaN as null
    } else {
      std::printf("%12.4f %9.4f %9.4f %8.3f %8.3f %7.3f  %s\n", row.t, out.position_m.x(), out.position_m.y(),
                  out.velocity_mps.x(), out.velocity_mps.y(), out.position_sigma_m, status.c_str());
    }
  }
  return 0;
}

const Registrar reg{"track", "Track (ALSQ fixes and the EKF of Table II) over the rows of an RSS CSV",
                    [](CLI::App& app) {
  auto o = std::make_shared<TrackOptions>();
  app.add_option("--map", o->map_path, "Room map TOML")->required();
  app.add_option("--noise", o->noise_path,
                 "NOISE.json: {\"LED id\": sigma}, white sigma from Allan variance; without it R is the "
                 "model error alone (or, with --noise-model paper, C_R scaled by the variance factor)");
  app.add_option("--accel-noise", o->accel_noise_mps2, "Process noise: white acceleration, m/s^2/sqrt(Hz)");
  app.add_option("--max-ok-sigma-m", o->max_ok_sigma_m,
                 "A track is ok only while its position sigma is at most this, m (else degraded)");
  app.add_option("--gain", o->gain,
                 "fixed (the map's constants) or estimate: a gain common to all LEDs, slowly varying, with the track")
      ->check(CLI::IsMember({"fixed", "estimate"}));
  o->estimator.add_to(app);
  app.add_flag("--json", o->json, "One JSON object per row");
  app.add_option("rss_csv", o->csv_path, "RSS CSV: t,<led id>,..., or - for stdin")->required();
  return [o] { return run_track(*o); };
}};

}  // namespace
}  // namespace vlp::tool
