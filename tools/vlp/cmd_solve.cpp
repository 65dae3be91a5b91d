// vlp solve: one ALSQ (or LM) fix per RSS CSV row, one JSON line per row.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <numbers>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "command.hpp"
#include "estimator_options.hpp"
#include "io.hpp"
#include "vlp/alsq.hpp"
#include "vlp/noise_model.hpp"

namespace vlp::tool {
namespace {

struct SolveOptions {
  std::string map_path, noise_path, solver = "alsq", csv_path;
  EstimatorOptions estimator;
  bool json = false, three_d = false;
};

nlohmann::json ids(const RoomMap& map, const std::vector<std::size_t>& idx) {
  auto a = nlohmann::json::array();
  for (auto i : idx) a.push_back(map.leds[i].id);
  return a;
}

int run_solve(const SolveOptions& o) {
  RoomMap map = load_map(o.map_path);
  AlsqConfig cfg;
  cfg.solver = o.solver == "lm" ? SolverKind::lm : SolverKind::alsq;
  cfg.solve_height = o.three_d;
  cfg.estimate_tilt = o.estimator.apply_tilt(map);
  cfg.tilt_prior_sigma = o.estimator.tilt_sigma;
  if (cfg.estimate_tilt && o.three_d) throw std::runtime_error("--tilt estimate and --3d cannot be combined");
  const PositionSolver solver(map, cfg);
  const PositionSolver model_solver(map, model_error_alsq(cfg, map));  // the model error's shared part
  const NoiseModelConfig noise = o.estimator.noise();
  ModelErrorEstimator model_error(map_model_error(map, noise), noise);
  const Eigen::VectorXd file_sigma = noise_vector(o.noise_path, map);
  const RssTable table = read_rss_csv(o.csv_path, map);
  for (const auto& w : table.warnings) std::cerr << "vlp solve: warning: " << w << "\n";
  const auto truth_x = table.extra_index("true_x_m"), truth_y = table.extra_index("true_y_m");

  if (!o.json) std::printf("%12s %9s %9s %8s %5s  %s\n", "t", "x_m", "y_m", "hdop", "iter", "status");
  for (const auto& row : table.rows) {
    const Eigen::VectorXd rss = Eigen::Map<const Eigen::VectorXd>(row.rss.data(), row.rss.size());
    const Eigen::VectorXd sigma = with_row_sigma(file_sigma, row.sigma);
    // R (noise_model.hpp): Eq. 22 as printed, or with the model error, estimated online.
    const bool paper = noise.kind == NoiseModelKind::paper || !model_error.has_scale(sigma);
    const Fix fix = paper ? solver.solve(rss, sigma)
                          : model_solver.solve(rss, observation_sigma(rss, model_error.sigma_or_estimate(sigma),
                                                                      model_error.model_error()));
    if (noise.kind == NoiseModelKind::model_error && noise.online) model_error.add(fix, rss, sigma);
    if (o.json) {
      nlohmann::json j{{"t", row.t},
                       {"x_m", fix.position_m.x()},
                       {"y_m", fix.position_m.y()},
                       {"hdop", fix.hdop},
                       {"iterations", fix.iterations},
                       {"status", std::string(to_string(fix.status))},
                       {"leds_used", ids(map, fix.used)},
                       {"leds_dropped", ids(map, fix.dropped)},
                       {"rejected", ids(map, fix.dropped)},
                       {"suspects", ids(map, fix.suspects)},
                       {"cov_m2", {fix.covariance(0, 0), fix.covariance(0, 1), fix.covariance(1, 1)}}};
      if (o.three_d) j["z_m"] = fix.position_m.z();
      if (cfg.estimate_tilt || fix.tilt.allFinite())  // or estimated under the map's model_tilt_error
        j["tilt_deg"] = {std::atan(fix.tilt.x()) * 180.0 / std::numbers::pi,
                         std::atan(fix.tilt.y()) * 180.0 / std::numbers::pi};
      if (!fix.message.empty()) j["message"] = fix.message;
      if (truth_x && truth_y && fix.has_position())
        j["error_m"] = std::hypot(fix.position_m.x() - row.extra[*truth_x],
                                  fix.position_m.y() - row.extra[*truth_y]);
      std::cout << j.dump() << "\n";  // nlohmann writes NaN as null
    } else {
      std::printf("%12.4f %9.4f %9.4f %8.3f %5d  %s%s%s\n", row.t, fix.position_m.x(),
                  fix.position_m.y(), fix.hdop, fix.iterations, std::string(to_string(fix.status)).c_str(),
                  fix.message.empty() ? "" : ": ", fix.message.c_str());
    }
  }
  return 0;
}

const Registrar reg{"solve", "Static fixes (ALSQ, Eqs. 13-22) of each row of an RSS CSV", [](CLI::App& app) {
  auto o = std::make_shared<SolveOptions>();
  app.add_option("--map", o->map_path, "Room map TOML")->required();
  app.add_option("--noise", o->noise_path,
                 "NOISE.json: {\"LED id\": sigma}, white sigma from Allan variance; without it R is the model "
                 "error alone (or, with --noise-model paper, C_R I)");
  o->estimator.add_to(app);
  app.add_option("--solver", o->solver, "alsq (the paper's) or lm (Levenberg-Marquardt)")
      ->check(CLI::IsMember({"alsq", "lm"}));
  app.add_flag("--3d", o->three_d, "Estimate the height too (needs 4 or more LEDs)");
  app.add_flag("--json", o->json, "One JSON object per row");
  app.add_option("rss_csv", o->csv_path, "RSS CSV: t,<led id>,... (empty cell: not seen), or - for stdin")
      ->required();
  return [o] { return run_solve(*o); };
}};

}  // namespace
}  // namespace vlp::tool
