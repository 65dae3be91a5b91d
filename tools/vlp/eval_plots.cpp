#include "eval_plots.hpp"

#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "plot.hpp"
#include "vlp/allan.hpp"
#include "vlp/denoise.hpp"
#include "vlp/eval.hpp"
#include "vlp/tracker.hpp"

namespace vlp::tool {
namespace {

using nlohmann::json;

// The study keeps statistics only; the CDFs need every error. These loops repeat
// run_static_study's and run_dynamic_study's simulation (same seeds, same calls in the
// same order) and keep the errors; check_same() makes sure they are the study's.
struct Errors {
  std::vector<double> e;
  std::size_t failures = 0;
  void add(const Fix& fix, const Eigen::Vector2d& truth) {
    if (!fix.has_position()) {
      ++failures;
      return;
    }
    e.push_back((fix.position_m.head<2>() - truth).norm());
  }
};

void check_same(const std::vector<double>& errors, std::size_t failures, const json& stats, const std::string& what) {
  const ErrorStats s = error_stats(errors, failures);
  const auto near = [](double a, const json& b) {
    return b.is_number() && std::abs(a - b.get<double>()) <= 1e-12 * std::max(1.0, std::abs(a));
  };
  if (s.count != stats.value("count", std::size_t{0}) || !near(s.mean_m, stats["mean_m"]) ||
      !near(s.p50_m, stats["p50_m"]) || !near(s.p90_m, stats["p90_m"]))
    throw std::runtime_error("--plots: the re-run of " + what +
                             " does not give the study's figures back (tools/vlp/eval_plots.cpp must follow "
                             "libvlp's eval.cpp)");
}

json scenario_json(const json& results, const std::string& name) {
  for (const auto& s : results["scenarios"])
    if (s["name"] == name) return s;
  throw std::runtime_error("--plots: no scenario " + name + " in the results");
}

void write_fig7(const std::string& dir, const json& results) {
  const json normal = scenario_json(results, "normal");
  json hdop = json::array(), before = json::array(), after = json::array();
  for (const auto& l : normal["fig7"]["locations"]) {
    hdop.push_back(l["hdop_after"]);
    before.push_back(l["mpe_before_m"]);
    after.push_back(l["mpe_after_m"]);
  }
  run_plot({{"kind", "fig7"},
            {"output", dir + "/fig7.svg"},
            {"title", "Fig. 7: HDOP and mean positioning error per location (normal case)"},
            {"hdop", hdop},
            {"mpe_before_m", before},
            {"mpe_after_m", after}});
}

void write_allan(const std::string& dir, const RoomMap& map, const PaperScenario& sc, std::uint64_t seed) {
  RssSimulator sim(map, sc.noise, seed);
  const NoiseMeasurementConfig cal;
  const Placement at = sim.place(map.size_m.head<2>() / 2.0);
  std::vector<std::vector<double>> series(map.leds.size(), std::vector<double>(cal.samples));
  for (std::size_t k = 0; k < cal.samples; ++k) {
    const Eigen::VectorXd rss = sim.measure(at, 1.0 / cal.rate_hz);
    for (std::size_t i = 0; i < map.leds.size(); ++i) series[i][k] = rss[static_cast<Eigen::Index>(i)];
  }
  json out = json::array();
  for (std::size_t i = 0; i < map.leds.size(); ++i) {
    const auto curve = overlapping_adev(series[i], cal.rate_hz, tau_multiples(cal.samples, TauSet::octave));
    const WhiteNoiseFit fit = fit_white_noise(curve, cal.rate_hz);
    json tau = json::array(), adev = json::array();
    for (const auto& p : curve)
      if (std::isfinite(p.oadev) && p.oadev > 0) {
        tau.push_back(p.tau_s);
        adev.push_back(p.oadev);
      }
    json s{{"label", map.leds[i].id}, {"tau_s", tau}, {"adev", adev}, {"fit", nullptr}};
    if (fit.ok) s["fit"] = {{"N", fit.N}, {"tau_lo_s", fit.fit_tau_lo_s}, {"tau_hi_s", fit.fit_tau_hi_s}};
    out.push_back(s);
  }
  char title[160];
  std::snprintf(title, sizeof title, "Allan deviation at the room centre, %zu RSS at %g Hz (Table I, seed %llu)",
                cal.samples, cal.rate_hz, static_cast<unsigned long long>(seed));
  run_plot({{"kind", "allan"}, {"output", dir + "/allan.svg"}, {"title", title}, {"series", out}});
}

void write_cdf(const std::string& dir, const RoomMap& map, const PaperScenario& sc, const json& study,
               std::uint64_t seed, int trials) {
  StaticStudyConfig cfg;
  cfg.noise = sc.noise;
  cfg.trials = trials;
  cfg.baselines = sc.name == "colored";
  RssSimulator sim(map, cfg.noise, seed);
  const PositionSolver solver(map, cfg.solver);
  const auto n = static_cast<std::size_t>(trials);
  Errors before, after, ma, wl;
  for (const auto& xy : grid25(map)) {
    const Eigen::VectorXd sigma_hat = measure_noise_allan(sim, sim.place(xy), cfg.calibration);
    std::vector<Eigen::VectorXd> seq(n);
    for (auto& rss : seq) rss = sim.measure(sim.place(xy), 1.0 / cfg.rate_hz);
    for (const auto& rss : seq) {
      before.add(solver.solve(rss), xy);
      after.add(solver.solve(rss, sigma_hat), xy);
    }
    if (!cfg.baselines) continue;
    std::vector<Eigen::VectorXd> fa(seq), fw(seq);
    std::vector<double> x(n);
    for (std::size_t i = 0; i < map.leds.size(); ++i) {
      const auto li = static_cast<Eigen::Index>(i);
      for (std::size_t t = 0; t < n; ++t) x[t] = seq[t][li];
      const auto xa = moving_average(x, cfg.moving_average_window);
      const auto xw = wavelet_denoise(x);
      for (std::size_t t = 0; t < n; ++t) fa[t][li] = xa[t], fw[t][li] = xw[t];
    }
    for (std::size_t t = 0; t < n; ++t) {
      ma.add(solver.solve(fa[t]), xy);
      wl.add(solver.solve(fw[t]), xy);
    }
  }
  const std::string what = "Table " + sc.table;
  check_same(before.e, before.failures, study["before"], what + " before de-noising");
  check_same(after.e, after.failures, study["after"], what + " after de-noising");
  json series = json::array({{{"label", "before (R = I)"}, {"errors_m", before.e}}});
  if (cfg.baselines) {
    check_same(ma.e, ma.failures, study["moving_average"], what + " moving average");
    check_same(wl.e, wl.failures, study["wavelet"], what + " wavelet");
    series.push_back({{"label", "moving average"}, {"errors_m", ma.e}});
    series.push_back({{"label", "wavelet"}, {"errors_m", wl.e}});
  }
  series.push_back({{"label", "after (R from Allan)"}, {"errors_m", after.e}});
  run_plot({{"kind", "cdf"},
            {"output", dir + "/cdf-table-" + sc.table + ".svg"},
            {"title", "Table " + sc.table + " (" + sc.name + "): error CDF over 25 locations x " +
                          std::to_string(trials) + " fixes"},
            {"series", series}});
}

void write_trajectory(const std::string& dir, const RoomMap& map, const json& dynamic, std::uint64_t seed) {
  DynamicStudyConfig cfg;
  cfg.noise = paper_dynamic_noise();
  const Trajectory path = Trajectory::paper_triangle();
  RoomMap m = map;
  m.receiver.height_m = cfg.receiver_height_m;
  RssSimulator sim(m, cfg.noise, seed);
  const Eigen::VectorXd sigma_hat = measure_noise_allan(sim, sim.place(m.size_m.head<2>() / 2.0), cfg.calibration);
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(sigma_hat.size());
  const Eigen::VectorXd equal =
      Eigen::VectorXd::Constant(sigma_hat.size(), std::sqrt(sigma_hat.array().square().mean()));
  const Eigen::VectorXd* sigmas[3] = {&ones, &equal, &sigma_hat};
  TrackerConfig tracker_config;
  tracker_config.ekf = cfg.ekf;
  tracker_config.noise.kind = NoiseModelKind::paper;
  std::vector<double> errors[3];
  std::size_t failures[3] = {0, 0, 0};
  json xs[3] = {json::array(), json::array(), json::array()}, ys[3] = {json::array(), json::array(), json::array()};
  json tx = json::array(), ty = json::array();
  const double dt = 1.0 / cfg.rate_hz;
  const auto steps = static_cast<int>(std::floor(path.duration_s() / dt)) + 1;
  for (int run = 0; run < cfg.runs; ++run) {
    std::vector<Tracker> trackers(3, Tracker(m, tracker_config));
    for (int k = 0; k < steps; ++k) {
      const double t = k * dt;
      const Eigen::Vector2d xy = path.at(t);
      const Eigen::VectorXd rss = sim.measure(sim.place(xy), dt);
      if (run == 0) tx.push_back(xy.x()), ty.push_back(xy.y());
      for (std::size_t f = 0; f < 3; ++f) {
        const TrackerOutput out = trackers[f].step(t, rss, *sigmas[f]);
        if (!out.have_track) {
          ++failures[f];
          continue;
        }
        errors[f].push_back((out.position_m - xy).norm());
        if (run == 0) xs[f].push_back(out.position_m.x()), ys[f].push_back(out.position_m.y());
      }
    }
  }
  check_same(errors[0], failures[0], dynamic["r_identity"], "the dynamic test, R = I");
  check_same(errors[2], failures[2], dynamic["r_allan"], "the dynamic test, R from Allan");
  run_plot({{"kind", "track"},
            {"output", dir + "/trajectory.svg"},
            {"title", "Dynamic test: the first of " + std::to_string(cfg.runs) + " laps at 1 m/s"},
            {"room", plot_room(m)},
            {"truth", {{"x_m", tx}, {"y_m", ty}}},
            {"series", json::array({{{"label", "EKF, R = I"}, {"x_m", xs[0]}, {"y_m", ys[0]}},
                                    {{"label", "EKF, R from Allan"}, {"x_m", xs[2]}, {"y_m", ys[2]}}})}});
}

}  // namespace

void write_paper_plots(const std::string& dir, const json& results, std::uint64_t seed, int trials) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw std::runtime_error("--plots " + dir + ": cannot create the directory (" + ec.message() + ")");
  const RoomMap map = paper_darkroom();
  const auto scenarios = paper_scenarios();
  write_fig7(dir, results);
  write_allan(dir, map, scenarios.front(), seed);
  // run_paper's seeds: one per scenario in order, then the dynamic test.
  std::uint64_t s = seed;
  for (const auto& sc : scenarios) write_cdf(dir, map, sc, scenario_json(results, sc.name), s++, trials);
  write_trajectory(dir, map, results["dynamic"], s);
}

}  // namespace vlp::tool
