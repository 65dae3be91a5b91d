#include "vlp/field.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <optional>

#include "vlp/allan.hpp"
#include "vlp/alsq.hpp"
#include "vlp/noise_model.hpp"

namespace vlp {

namespace {

// Errors of one estimator over one run, kept raw so that the runs can be pooled.
struct Tally {
  std::vector<double> errors;
  std::size_t rows = 0, outside = 0, ok_count = 0, ok_far = 0, with_cov = 0, inside = 0;

  void add(bool positioned, const Eigen::Vector2d& p, const Eigen::Matrix2d& cov, bool ok,
           const Eigen::Vector2d& truth, const RoomMap& map, double ok_error_m) {
    if (!truth.allFinite()) return;  // a row without ground truth is not scored
    ++rows;
    if (!positioned || !p.allFinite()) return;
    const double e = (p - truth).norm();
    errors.push_back(e);
    if (p.x() < 0.0 || p.y() < 0.0 || p.x() > map.size_m.x() || p.y() > map.size_m.y()) ++outside;
    ok_count += ok;
    if (ok && e > ok_error_m) ++ok_far;
    const double nees = horizontal_nees(cov, p - truth);
    if (!std::isnan(nees)) {
      ++with_cov;
      inside += nees <= chi_square_quantile(0.05, 2);
    }
  }
  void merge(const Tally& o) {
    errors.insert(errors.end(), o.errors.begin(), o.errors.end());
    rows += o.rows;
    outside += o.outside;
    ok_count += o.ok_count;
    ok_far += o.ok_far;
    with_cov += o.with_cov;
    inside += o.inside;
  }
  FieldErrors stats() const {
    FieldErrors s;
    s.rows = rows;
    s.positioned = errors.size();
    s.outside_room = outside;
    s.ok = ok_count;
    s.ok_far = ok_far;
    if (!errors.empty()) {
      std::vector<double> v = errors;
      std::sort(v.begin(), v.end());
      double sum = 0.0, sq = 0.0;
      for (const double e : v) {
        sum += e;
        sq += e * e;
      }
      const double n = static_cast<double>(v.size());
      s.mean_m = sum / n;
      s.rms_m = std::sqrt(sq / n);
      s.p90_m = v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(0.9 * n)) - 1)];
      s.max_m = v.back();
    }
    if (with_cov > 0) s.inside_95 = static_cast<double>(inside) / static_cast<double>(with_cov);
    return s;
  }
};

struct RunTallies {
  Tally reference, equal, allan, model, track;
};

// The rows of the run's first static stretch: the truth within static_tolerance_m of its
// start (none where the first row has no truth; it ends at a row without).
std::size_t static_row_count(const FieldRun& run, const FieldConfig& c) {
  std::size_t n = 0;
  while (n < run.truth_m.size() && (run.truth_m[n] - run.truth_m.front()).norm() < c.static_tolerance_m) ++n;
  return n;
}

// sigma(tau0) of the overlapping Allan deviation over the run's first static stretch
// (Eq. 4 at n = 1; Eq. 7's N when the rows are 1 s apart).
Eigen::VectorXd static_allan_sigma(const FieldRun& run, std::size_t n_leds, const FieldConfig& c,
                                   std::size_t& static_rows) {
  Eigen::VectorXd sigma = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(n_leds), std::nan(""));
  static_rows = static_row_count(run, c);
  for (std::size_t i = 0; i < n_leds; ++i) {
    std::vector<double> y;
    for (std::size_t r = 0; r < static_rows; ++r) {
      const double v = run.rss[r][static_cast<Eigen::Index>(i)];
      if (std::isfinite(v) && v > 0.0) y.push_back(v);
    }
    const double s = allan_sigma_tau0(y);
    if (usable_sigma(s)) sigma[static_cast<Eigen::Index>(i)] = s;
  }
  return sigma;
}

// The run's gyro turns per row less the rate bias over the first static_rows rows (the
// receiver still: any turn there is bias). Empty when the run has no gyro.
std::vector<double> unbiased_turns(const FieldRun& run, std::size_t static_rows) {
  const std::vector<double>& g = run.gyro_turn_rad;
  if (g.size() != run.t_s.size()) return {};
  double bias_rate = 0.0;
  if (static_rows >= 2) {
    double turned = 0.0;
    for (std::size_t r = 1; r < static_rows; ++r) turned += g[r];
    const double span = run.t_s[static_rows - 1] - run.t_s.front();
    if (span > 0.0 && std::isfinite(turned)) bias_rate = turned / span;
  }
  std::vector<double> out(g.size(), 0.0);
  for (std::size_t r = 1; r < g.size(); ++r) out[r] = g[r] - bias_rate * (run.t_s[r] - run.t_s[r - 1]);
  return out;
}

// The run's rows carry the carrier's tilt and their heading in the map is known.
bool accel_usable(const FieldRun& run, const FieldConfig& c) {
  return c.use_gyro && c.use_accel && run.accel_slopes.size() == run.t_s.size() &&
         run.gyro_turn_rad.size() == run.t_s.size() && std::isfinite(run.initial_heading_rad);
}

// A vector of the carrier's frame in the map's at heading h.
Eigen::Vector2d to_map(double h, const Eigen::Vector2d& v) { return Eigen::Rotation2Dd(h).toRotationMatrix() * v; }

}  // namespace

FieldStudy run_field_study(const RoomMap& nominal, const std::vector<FieldRun>& runs, const FieldConfig& config) {
  FieldStudy study;
  RunTallies pooled;
  const std::size_t n_leds = nominal.leds.size();
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const FieldRun& run = runs[k];
    FieldRunResult res;
    res.name = run.name;
    res.description = run.description;

    // Calibration on every other run (leave this one out). With a gyro, each run is one
    // carrier whose heading is the gyro's integral; with the accelerometer and a known
    // start heading too, all runs are the one cart, its measured tilt plus the receiver's
    // mounting on it (fitted: the carrier tilt).
    std::vector<SurveyRow> survey;
    for (std::size_t j = 0; j < runs.size(); ++j) {
      if (j == k) continue;
      if (!config.calibrate_on.empty() &&
          std::find(config.calibrate_on.begin(), config.calibrate_on.end(), runs[j].name) == config.calibrate_on.end())
        continue;
      res.calibrated_on += (res.calibrated_on.empty() ? "" : ", ") + runs[j].name;
      const std::vector<double> turns_j =
          config.use_gyro ? unbiased_turns(runs[j], static_row_count(runs[j], config)) : std::vector<double>{};
      const bool accel_j = accel_usable(runs[j], config);
      double heading = accel_j ? runs[j].initial_heading_rad : 0.0;
      for (std::size_t r = 0; r < runs[j].rss.size(); ++r) {
        SurveyRow s;
        s.position_m << runs[j].truth_m[r], nominal.receiver.height_m;
        s.rss = runs[j].rss[r];
        s.recording = static_cast<int>(j);
        s.normal = nominal.receiver.normal;
        if (accel_j) {
          heading += turns_j[r];
          s.carrier = 0;
          s.heading_rad = heading;
          s.carrier_slopes = runs[j].accel_slopes[r];
          const Eigen::Vector2d w = to_map(heading, s.carrier_slopes);
          s.normal = slope_normal(w.x(), w.y());
        } else if (config.survey_carrier_tilt && !turns_j.empty()) {
          heading += turns_j[r];
          s.carrier = static_cast<int>(j);
          s.heading_rad = heading;
        }
        if (runs[j].truth_m[r].allFinite()) survey.push_back(std::move(s));
      }
    }
    if (survey.empty()) {
      res.calibration.map = nominal;
      res.calibration.message = "no other run to calibrate on";
    } else {
      res.calibration = calibrate(nominal, survey, config.calibration);
    }
    const RoomMap& map = res.calibration.map;
    res.allan_sigma = static_allan_sigma(run, n_leds, config, res.static_rows);
    const std::vector<double> turns = config.use_gyro ? unbiased_turns(run, res.static_rows) : std::vector<double>{};
    res.gyro = !turns.empty();
    const auto mount = res.calibration.carrier_tilt.find(0);
    res.accel = accel_usable(run, config) && mount != res.calibration.carrier_tilt.end();
    double heading = run.initial_heading_rad;

    AlsqConfig alsq = config.tracker.alsq;
    const TrackerConfig as_tracker = tracker_config_for(map, config.tracker);
    alsq.estimate_tilt = as_tracker.ekf.estimate_tilt;  // as the tracker
    if (alsq.estimate_tilt) alsq.tilt_prior_sigma = as_tracker.ekf.tilt_sigma;
    const PositionSolver solver(map, alsq);
    // R with the model error: its shared components as the fix's unknowns.
    const PositionSolver model_solver(map, model_error_alsq(alsq, map));
    NoiseModelConfig noise = config.tracker.noise;
    noise.kind = NoiseModelKind::model_error;
    ModelErrorEstimator model_error(map_model_error(map, noise), noise);
    Tracker tracker(map, config.tracker);
    for (std::size_t i = 0; i < n_leds; ++i) tracker.set_noise_sigma(i, res.allan_sigma[static_cast<Eigen::Index>(i)]);

    RunTallies t;
    const auto add_fix = [&](Tally& tally, const Fix& f, const Eigen::Vector2d& truth) {
      tally.add(f.has_position(), f.position_m.head<2>(), f.covariance.topLeftCorner<2, 2>(), f.ok(), truth, map,
                config.ok_error_m);
    };
    for (std::size_t r = 0; r < run.rss.size(); ++r) {
      const Eigen::VectorXd& rss = run.rss[r];
      const Eigen::Vector2d& truth = run.truth_m[r];
      res.rows_without_truth += !truth.allFinite();
      const Eigen::Vector2d ref = r < run.reference_m.size() ? run.reference_m[r] : Eigen::Vector2d::Constant(std::nan(""));
      t.reference.add(ref.allFinite(), ref, Eigen::Matrix2d::Constant(std::nan("")), false, truth, map, config.ok_error_m);
      if (res.accel) heading += turns[r];
      // With the accelerometer the tilt of this row is known: the fixes take it as given.
      std::optional<PositionSolver> known, known_model;
      Eigen::Vector2d tilt = Eigen::Vector2d::Constant(std::nan(""));
      if (res.accel) {
        tilt = to_map(heading, run.accel_slopes[r] + mount->second);
        RoomMap row_map = map;
        row_map.receiver.normal = slope_normal(tilt.x(), tilt.y());
        AlsqConfig row_alsq = alsq;
        row_alsq.estimate_tilt = false;
        known.emplace(row_map, row_alsq);
        // The model error's tilt, about the accelerometer's.
        known_model.emplace(row_map, model_error_alsq(row_alsq, row_map));
      }
      const PositionSolver& fixer = known ? *known : solver;
      const PositionSolver& model_fixer = known_model ? *known_model : model_solver;
      add_fix(t.equal, fixer.solve(rss), truth);
      add_fix(t.allan, fixer.solve(rss, res.allan_sigma), truth);
      const Fix mf = model_fixer.solve(rss, observation_sigma(rss, model_error.sigma_or_estimate(res.allan_sigma),
                                                        model_error.model_error()));
      model_error.add(mf, rss, res.allan_sigma);
      add_fix(t.model, mf, truth);

      if (!turns.empty()) tracker.turn(turns[r]);
      if (res.accel) tracker.observe_tilt(tilt, config.accel_tilt_sigma);
      TrackerOutput out = tracker.step(run.t_s[r] - run.t_s.front(), rss);
      t.track.add(out.have_track, out.position_m, out.covariance.topLeftCorner<2, 2>(),
                  out.step.status == TrackStatus::ok, truth, map, config.ok_error_m);
      if (r < run.flagged.size())
        for (std::size_t i = 0; i < n_leds; ++i) {
          const double v = rss[static_cast<Eigen::Index>(i)];
          if (!(std::isfinite(v) && v > 0.0)) continue;
          const bool rejected = std::find(out.rejected.begin(), out.rejected.end(), i) != out.rejected.end();
          if (run.flagged[r].size() > i && run.flagged[r][i]) {
            ++res.blockage.flagged;
            res.blockage.detected += rejected;
          } else {
            ++res.blockage.unflagged;
            res.blockage.false_alarms += rejected;
          }
        }
      res.outputs.push_back(std::move(out));
    }
    res.reference = t.reference.stats();
    res.equal = t.equal.stats();
    res.allan = t.allan.stats();
    res.model = t.model.stats();
    res.track = t.track.stats();
    pooled.reference.merge(t.reference);
    pooled.equal.merge(t.equal);
    pooled.allan.merge(t.allan);
    pooled.model.merge(t.model);
    pooled.track.merge(t.track);
    study.blockage.flagged += res.blockage.flagged;
    study.blockage.detected += res.blockage.detected;
    study.blockage.unflagged += res.blockage.unflagged;
    study.blockage.false_alarms += res.blockage.false_alarms;
    study.runs.push_back(std::move(res));
  }
  study.reference = pooled.reference.stats();
  study.equal = pooled.equal.stats();
  study.allan = pooled.allan.stats();
  study.model = pooled.model.stats();
  study.track = pooled.track.stats();
  return study;
}

}  // namespace vlp
