#include "vlp/eval.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "vlp/allan.hpp"
#include "vlp/crlb.hpp"
#include "vlp/denoise.hpp"
#include "vlp/tracker.hpp"

namespace vlp {

ErrorStats error_stats(std::vector<double> errors_m, std::size_t failures) {
  ErrorStats s;
  s.count = errors_m.size();
  s.failures = failures;
  if (errors_m.empty()) return s;
  std::sort(errors_m.begin(), errors_m.end());
  double sum = 0.0, sum2 = 0.0;
  for (double e : errors_m) {
    sum += e;
    sum2 += e * e;
  }
  const double n = static_cast<double>(errors_m.size());
  s.mean_m = sum / n;
  s.rms_m = std::sqrt(sum2 / n);
  // Nearest-rank percentiles of the empirical CDF.
  auto pct = [&](double q) {
    const auto k = static_cast<std::size_t>(std::ceil(q * n));
    return errors_m[std::min(errors_m.size() - 1, k == 0 ? 0 : k - 1)];
  };
  s.p50_m = pct(0.5);
  s.p90_m = pct(0.9);
  return s;
}

Eigen::VectorXd measure_noise_allan(RssSimulator& sim, const Placement& placement,
                                    const NoiseMeasurementConfig& config) {
  const std::size_t n_leds = sim.map().leds.size();
  std::vector<std::vector<double>> series(n_leds, std::vector<double>(config.samples));
  for (std::size_t k = 0; k < config.samples; ++k) {
    const Eigen::VectorXd rss = sim.measure(placement, 1.0 / config.rate_hz);
    for (std::size_t i = 0; i < n_leds; ++i) series[i][k] = rss[static_cast<Eigen::Index>(i)];
  }
  Eigen::VectorXd sigma(static_cast<Eigen::Index>(n_leds));
  const auto m_list = tau_multiples(config.samples, TauSet::octave);
  for (std::size_t i = 0; i < n_leds; ++i) {
    // Table I: the Allan deviation, matched against white and Gauss-Markov patterns; a
    // single fix sees both, so R takes their sum.
    const auto curve = overlapping_adev(series[i], config.rate_hz, m_list);
    const auto fit = fit_white_and_markov(curve, config.rate_hz);
    sigma[static_cast<Eigen::Index>(i)] = fit.ok ? std::sqrt(fit.sample_variance()) : std::nan("");
  }
  return sigma;
}

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Solves every vector of a sequence, appending horizontal errors to `errors`. Every
// position counts, ambiguous ones too: leaving out the fixes that say they may be off
// would flatter the error statistics.
struct Tally {
  std::vector<double> errors;
  std::vector<double> hdops;
  std::size_t failures = 0;
  void add(const Fix& fix, const Eigen::Vector2d& truth) {
    if (!fix.has_position()) {
      ++failures;
      return;
    }
    errors.push_back((fix.position_m.head<2>() - truth).norm());
    hdops.push_back(fix.hdop);
  }
};

void append(std::vector<double>& to, const std::vector<double>& from) {
  to.insert(to.end(), from.begin(), from.end());
}

}  // namespace

StaticStudy run_static_study(const RoomMap& map, const std::vector<Eigen::Vector2d>& locations,
                             const StaticStudyConfig& config, std::uint64_t seed) {
  RssSimulator sim(map, config.noise, seed);
  const PositionSolver solver(map, config.solver);
  const std::size_t n_leds = map.leds.size();
  const RssNoiseModel white = config.noise.white_model(n_leds);
  const auto trials = static_cast<std::size_t>(config.trials);

  StaticStudy study;
  Tally before_all, after_all, ma_all, wl_all;
  double crlb_sum = 0.0;
  for (const auto& xy : locations) {
    const Eigen::VectorXd sigma_hat = measure_noise_allan(sim, sim.place(xy), config.calibration);

    std::vector<Eigen::VectorXd> seq(trials);
    for (auto& rss : seq) rss = sim.measure(sim.place(xy), 1.0 / config.rate_hz);

    Tally before, after;
    for (const auto& rss : seq) {
      before.add(solver.solve(rss), xy);             // Eq. 15: R = C_R I
      after.add(solver.solve(rss, sigma_hat), xy);   // Eq. 22: R from Allan
    }
    if (config.baselines) {
      // Table VII: filter each LED's RSS sequence, then solve with R = C_R I.
      std::vector<Eigen::VectorXd> ma(seq), wl(seq);
      std::vector<double> x(trials);
      for (std::size_t i = 0; i < n_leds; ++i) {
        const auto li = static_cast<Eigen::Index>(i);
        for (std::size_t t = 0; t < trials; ++t) x[t] = seq[t][li];
        const auto xa = moving_average(x, config.moving_average_window);
        const auto xw = wavelet_denoise(x);
        for (std::size_t t = 0; t < trials; ++t) {
          ma[t][li] = xa[t];
          wl[t][li] = xw[t];
        }
      }
      for (std::size_t t = 0; t < trials; ++t) {
        ma_all.add(solver.solve(ma[t]), xy);
        wl_all.add(solver.solve(wl[t]), xy);
      }
    }

    LocationStats loc;
    loc.truth_m = xy;
    loc.before = error_stats(before.errors, before.failures);
    loc.after = error_stats(after.errors, after.failures);
    loc.hdop_before = median(before.hdops);
    loc.hdop_after = median(after.hdops);
    const Eigen::Vector3d p{xy.x(), xy.y(), map.receiver.height_m};
    loc.crlb_rmse_m = crlb(map, white, p).rmse_m;
    crlb_sum += loc.crlb_rmse_m * loc.crlb_rmse_m;
    const double ratio = loc.after.rms_m / loc.crlb_rmse_m;
    study.crlb_ratio_rms += ratio * ratio;
    study.crlb_ratio_max = std::max(study.crlb_ratio_max, ratio);
    study.locations.push_back(loc);

    append(before_all.errors, before.errors);
    append(after_all.errors, after.errors);
    before_all.failures += before.failures;
    after_all.failures += after.failures;
  }
  study.before = error_stats(before_all.errors, before_all.failures);
  study.after = error_stats(after_all.errors, after_all.failures);
  if (config.baselines) {
    study.moving_average = error_stats(ma_all.errors, ma_all.failures);
    study.wavelet = error_stats(wl_all.errors, wl_all.failures);
  }
  if (!locations.empty()) {
    study.crlb_rmse_m = std::sqrt(crlb_sum / static_cast<double>(locations.size()));
    study.crlb_ratio_rms = std::sqrt(study.crlb_ratio_rms / static_cast<double>(locations.size()));
  }
  return study;
}

TrackerConfig paper_tracker_config() {
  TrackerConfig c;
  c.noise.kind = NoiseModelKind::paper;
  return c;
}

DynamicStudy run_dynamic_study(const RoomMap& map, const Trajectory& path,
                               const DynamicStudyConfig& config, std::uint64_t seed) {
  RoomMap m = map;
  m.receiver.height_m = config.receiver_height_m;
  RssSimulator sim(m, config.noise, seed);
  const PositionSolver solver(m);
  // The paper measures each LED's noise statically before the run (Section V.B.a).
  const Eigen::Vector2d centre = m.size_m.head<2>() / 2.0;
  const Eigen::VectorXd sigma_hat = measure_noise_allan(sim, sim.place(centre), config.calibration);
  const Eigen::VectorXd identity;  // empty sigma: R = C_R I with C_R = 1
  // Equal weights at the measured overall level separate the effect of R's scale from
  // that of weighting each LED by its own noise.
  const Eigen::VectorXd equal =
      Eigen::VectorXd::Constant(sigma_hat.size(), std::sqrt(sigma_hat.array().square().mean()));

  // Each filter is the tracker vlp-track runs (tracker.hpp: the EKF of Table II started
  // from the ALSQ fix, Table II step 1, and re-initialised from it when lost), with the
  // paper's R: I, equal weights, or Allan's per-LED sigma, given as each frame's sigma.
  constexpr int kFilters = 3;
  Tally tallies[kFilters];
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(sigma_hat.size());  // R = I, literally
  const Eigen::VectorXd* sigmas[kFilters] = {&ones, &equal, &sigma_hat};
  TrackerConfig tracker_config = paper_tracker_config();
  tracker_config.ekf = config.ekf;
  const double dt = 1.0 / config.rate_hz;
  const auto steps = static_cast<int>(std::floor(path.duration_s() / dt)) + 1;
  for (int run = 0; run < config.runs; ++run) {
    std::vector<Tracker> trackers(kFilters, Tracker(m, tracker_config));
    for (int k = 0; k < steps; ++k) {
      const double t = k * dt;
      const Eigen::Vector2d xy = path.at(t);
      const Placement p = sim.place(xy);
      const Eigen::VectorXd rss = sim.measure(p, dt);
      for (int f = 0; f < kFilters; ++f) {
        const TrackerOutput out = trackers[static_cast<std::size_t>(f)].step(t, rss, *sigmas[f]);
        if (!out.have_track) {
          ++tallies[f].failures;
          continue;
        }
        tallies[f].errors.push_back((out.position_m - xy).norm());
      }
    }
  }
  return {error_stats(tallies[0].errors, tallies[0].failures),
          error_stats(tallies[1].errors, tallies[1].failures),
          error_stats(tallies[2].errors, tallies[2].failures)};
}

namespace {

// Per-LED white noise of the paper's room, standing in for the field Allan results the
// paper's simulation used (Section V.A): unequal between lamps, plus shot noise that
// grows with the received power, so that a noise-weighted R has something to weigh.
RssNoiseConfig paper_base_noise() {
  RssNoiseConfig n;
  n.led_sigma = {0.3e-3, 1.2e-3, 0.6e-3, 2.0e-3, 0.4e-3};
  n.shot_coefficient = 2.0e-6;
  return n;
}

ErrorStats published(double mean, double rms, double p50, double p90) {
  ErrorStats s;
  s.mean_m = mean;
  s.rms_m = rms;
  s.p50_m = p50;
  s.p90_m = p90;
  return s;
}

}  // namespace

std::vector<PaperScenario> paper_scenarios() {
  std::vector<PaperScenario> out;
  {
    PaperScenario s{"normal", "IV", paper_base_noise(), published(0.051, 0.067, 0.038, 0.104),
                    published(0.038, 0.049, 0.030, 0.085), {}, {}};
    out.push_back(s);
  }
  {
    PaperScenario s{"height", "V", paper_base_noise(), published(0.116, 0.159, 0.084, 0.210),
                    published(0.094, 0.116, 0.074, 0.167), {}, {}};
    s.noise.height_error_sigma_m = 0.01;
    out.push_back(s);
  }
  {
    PaperScenario s{"tilt", "VI", paper_base_noise(), published(0.125, 0.163, 0.094, 0.249),
                    published(0.090, 0.107, 0.082, 0.118), {}, {}};
    s.noise.tilt_sigma_rad = 1.0 * M_PI / 180.0;
    out.push_back(s);
  }
  {
    PaperScenario s{"colored", "VII", paper_base_noise(), published(0.070, 0.114, 0.040, 0.198),
                    published(0.049, 0.079, 0.038, 0.076), {}, {}};
    // Each lamp's slow intensity fluctuation, as strong as its white noise.
    s.noise.led_colored_sigma = s.noise.led_sigma;
    s.noise.colored_tau_s = 2.0;
    s.paper_moving_average = published(0.062, 0.093, 0.045, 0.329);
    s.paper_wavelet = published(0.058, 0.090, 0.035, 0.153);
    out.push_back(s);
  }
  return out;
}

RssNoiseConfig paper_dynamic_noise() { return paper_base_noise(); }

RandomRoom random_room(int n_leds, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  RandomRoom out;
  RoomMap& map = out.map;
  map.name = "random-" + std::to_string(n_leds) + "-" + std::to_string(seed);
  // About 4 to 7 m^2 of floor per LED (2 to 2.6 m spacing), office lighting; the paper's
  // own room, at 5 m^2 per LED, is in this range.
  const double area = n_leds * uniform(4.0, 7.0);
  const double aspect = uniform(0.6, 1.6);
  const double w = std::sqrt(area * aspect), l = area / w;
  const double ceiling = uniform(2.6, 3.2);
  map.size_m = {w, l, ceiling};
  map.receiver = {uniform(0.8, 1.3), uniform(1.0, 1.5)};
  const int cols = std::max(1, static_cast<int>(std::lround(std::sqrt(n_leds * w / l))));
  const int rows = (n_leds + cols - 1) / cols;
  for (int k = 0; k < n_leds; ++k) {
    const int r = k / cols, c = k % cols;
    const double cx = (c + 0.5 + uniform(-0.2, 0.2)) * w / cols;
    const double cy = (r + 0.5 + uniform(-0.2, 0.2)) * l / rows;
    Led led;
    led.id = "L" + std::to_string(k + 1);
    led.position_m = {cx, cy, ceiling - uniform(0.0, 0.1)};
    led.frequency_hz = 1000.0 + 350.0 * k;
    led.lambertian_order = uniform(0.8, 2.0);
    led.gain = uniform(0.5, 2.0);
    map.leds.push_back(led);
    out.noise.led_sigma.push_back(uniform(0.1e-3, 0.5e-3));
  }
  out.noise.shot_coefficient = uniform(0.0, 2.0e-6);
  return out;
}

std::vector<Eigen::Vector2d> evaluation_points(const RoomMap& map, int per_side) {
  std::vector<Eigen::Vector2d> pts;
  const double margin = 0.05;
  for (int i = 0; i < per_side; ++i)
    for (int j = 0; j < per_side; ++j) {
      const double fx = per_side == 1 ? 0.5 : static_cast<double>(i) / (per_side - 1);
      const double fy = per_side == 1 ? 0.5 : static_cast<double>(j) / (per_side - 1);
      pts.emplace_back(margin + fx * (map.size_m.x() - 2 * margin),
                       margin + fy * (map.size_m.y() - 2 * margin));
    }
  return pts;
}

}  // namespace vlp
