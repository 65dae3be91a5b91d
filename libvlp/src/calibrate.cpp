#include "vlp/calibrate.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <string>
#include <tuple>
#include <utility>

#include "vlp/config_error.hpp"
#include "vlp/lambertian.hpp"
#include "vlp/noise_model.hpp"

namespace vlp {

void CalibrationConfig::validate() const {
  const auto fail = [](const char* key, const char* message) {
    throw ConfigError("CalibrationConfig", 0, key, message);
  };
  if (!fit_gain && !fit_order && !fit_position && !fit_axis) fail("fit", "fits no constant of the LEDs");
  // Under downward LEDs a level receiver sees each at phi = theta: cos^m(theta) cos^k(phi)
  // depends on m + k alone, so the two orders trade off exactly.
  if (fit_receiver_order && fit_order) fail("fit", "receiver and order trade off exactly (m + k): fit one of them");
  if (!(receiver_order_range.x() > 0.0 && receiver_order_range.y() > receiver_order_range.x()) ||
      !std::isfinite(receiver_order_range.y()))
    fail("receiver_order_range", "must be finite with 0 < min < max");
  if (folds < 2) fail("folds", "must be >= 2");
  if (!(robust_k > 1.0) || !std::isfinite(robust_k)) fail("robust_k", "must be finite and > 1");
  if (max_iterations < 1) fail("max_iterations", "must be >= 1");
  if (!(survey_tilt_sigma >= 0.0) || !std::isfinite(survey_tilt_sigma)) fail("survey_tilt_sigma", "must be finite and >= 0");
  if (!(carrier_tilt_sigma > 0.0) || !std::isfinite(carrier_tilt_sigma)) fail("carrier_tilt_sigma", "must be finite and > 0");
  if (tilt_passes < 1) fail("tilt_passes", "must be >= 1");
}

namespace {

// One LED's unknowns, in a fixed order; a config flag switches each group on.
struct Layout {
  int gain = -1, order = -1, pos = -1, axis = -1, n = 0;
  explicit Layout(const CalibrationConfig& c) {
    if (c.fit_gain) gain = n++;
    if (c.fit_order) order = n++;
    if (c.fit_position) pos = n, n += 2;
    if (c.fit_axis) axis = n, n += 2;
  }
};

Led apply(const Led& base, const Layout& L, const Eigen::VectorXd& theta) {
  Led led = base;
  if (L.gain >= 0) led.gain = std::exp(theta[L.gain]);
  if (L.order >= 0) led.lambertian_order = theta[L.order];
  if (L.pos >= 0) led.position_m.head<2>() = theta.segment<2>(L.pos);
  if (L.axis >= 0) led.axis = Eigen::Vector3d(theta[L.axis], theta[L.axis + 1], -1.0).normalized();
  return led;
}

Eigen::VectorXd initial(const Led& led, const Layout& L) {
  Eigen::VectorXd theta(L.n);
  if (L.gain >= 0) theta[L.gain] = std::log(led.gain);
  if (L.order >= 0) theta[L.order] = led.lambertian_order;
  if (L.pos >= 0) theta.segment<2>(L.pos) = led.position_m.head<2>();
  if (L.axis >= 0) theta.segment<2>(L.axis) << -led.axis.x() / led.axis.z(), -led.axis.y() / led.axis.z();
  return theta;
}

struct Reading {
  Eigen::Vector3d r, n;
  double log_rss;
};

// ln P_k - ln h(theta); NaN where the model gives no light (receiver not below the LED).
Eigen::VectorXd residuals(const Led& base, const Layout& L, const Eigen::VectorXd& theta, double M,
                          const std::vector<Reading>& obs) {
  const Led led = apply(base, L, theta);
  Eigen::VectorXd out(static_cast<Eigen::Index>(obs.size()));
  for (std::size_t k = 0; k < obs.size(); ++k) {
    const double h = rss(led, M, obs[k].r, obs[k].n);
    out[static_cast<Eigen::Index>(k)] = h > 0.0 ? obs[k].log_rss - std::log(h) : std::nan("");
  }
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Robust standard deviation of residuals about 0: 1.4826 times the median |r|.
double robust_sigma(const Eigen::VectorXd& r) {
  std::vector<double> a;
  a.reserve(static_cast<std::size_t>(r.size()));
  for (const double x : r)
    if (std::isfinite(x)) a.push_back(std::abs(x));
  return 1.4826 * median(std::move(a));
}

struct FitResult {
  Eigen::VectorXd theta;
  Eigen::MatrixXd cov;
  Eigen::VectorXd weight;  // Tukey weights at the solution
  double sigma = 0.0;      // robust residual scale
  int iterations = 0;
  bool ok = false;
};

// Iteratively reweighted Levenberg-Marquardt. Weights from Tukey's biweight of r / (k s),
// s re-estimated from the residuals at every outer step (a floor of 1e-4 keeps a perfect
// survey from collapsing the scale).
FitResult robust_fit(const Led& base, const Layout& L, double M, const std::vector<Reading>& obs,
                     Eigen::VectorXd theta, const CalibrationConfig& c) {
  FitResult out;
  const auto n = static_cast<Eigen::Index>(obs.size());
  Eigen::VectorXd w = Eigen::VectorXd::Ones(n);
  double mu = 1e-3;
  const auto cost = [&](const Eigen::VectorXd& th, const Eigen::VectorXd& wt) {
    const Eigen::VectorXd r = residuals(base, L, th, M, obs);
    double s = 0.0;
    for (Eigen::Index k = 0; k < n; ++k) s += std::isfinite(r[k]) ? wt[k] * r[k] * r[k] : wt[k] * 1e6;
    return s;
  };
  const auto jacobian = [&](const Eigen::VectorXd& th) {
    Eigen::MatrixXd J(n, L.n);
    for (int j = 0; j < L.n; ++j) {
      const double h = 1e-6 * std::max(1.0, std::abs(th[j]));
      Eigen::VectorXd a = th, b = th;
      a[j] += h;
      b[j] -= h;
      // d r / d theta = -d ln h / d theta
      J.col(j) = (residuals(base, L, a, M, obs) - residuals(base, L, b, M, obs)) / (2.0 * h);
    }
    return J;
  };
  double sigma = 0.0;
  for (int it = 0; it < c.max_iterations; ++it) {
    out.iterations = it + 1;
    const Eigen::VectorXd r = residuals(base, L, theta, M, obs);
    if (!r.allFinite()) return out;
    sigma = std::max(robust_sigma(r), 1e-4);
    for (Eigen::Index k = 0; k < n; ++k) {
      const double u = r[k] / (c.robust_k * sigma);
      w[k] = std::abs(u) < 1.0 ? (1.0 - u * u) * (1.0 - u * u) : 0.0;
    }
    const Eigen::MatrixXd J = jacobian(theta);
    if (!J.allFinite()) return out;
    const Eigen::MatrixXd N = J.transpose() * w.asDiagonal() * J;
    const Eigen::VectorXd g = -J.transpose() * (w.asDiagonal() * r);
    const double c0 = cost(theta, w);
    Eigen::VectorXd step;
    bool improved = false;
    for (int tries = 0; tries < 30; ++tries) {
      Eigen::MatrixXd A = N;
      A.diagonal() += mu * N.diagonal().cwiseMax(1e-12);
      step = A.ldlt().solve(g);
      if (step.allFinite() && cost(theta + step, w) < c0) {
        improved = true;
        break;
      }
      mu *= 10.0;
    }
    if (!improved) break;
    theta += step;
    mu = std::max(mu / 10.0, 1e-9);
    if (step.norm() < 1e-10 * (1.0 + theta.norm())) break;
  }
  const Eigen::VectorXd r = residuals(base, L, theta, M, obs);
  if (!r.allFinite()) return out;
  const Eigen::MatrixXd J = jacobian(theta);
  const Eigen::MatrixXd N = J.transpose() * w.asDiagonal() * J;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(N);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || !(ldlt.rcond() > 1e-14)) return out;
  double wsum = 0.0, wr2 = 0.0;
  for (Eigen::Index k = 0; k < n; ++k) {
    wsum += w[k];
    wr2 += w[k] * r[k] * r[k];
  }
  const double dof = std::max(1.0, wsum - static_cast<double>(L.n));
  out.cov = (wr2 / dof) * ldlt.solve(Eigen::MatrixXd::Identity(L.n, L.n));
  out.theta = theta;
  out.weight = w;
  out.sigma = sigma;
  out.ok = true;
  return out;
}

}  // namespace

namespace {

// Everything one pass of the per-LED fits gives.
struct LedPass {
  std::vector<FitResult> fits;  // per map LED (ok false: not fitted)
  std::vector<Led> leds;        // per map LED: fitted, or the map's
};

// Readings of LED i in the rows `use`, each with the row's current receiver normal.
std::vector<Reading> readings(const std::vector<SurveyRow>& survey, const std::vector<std::size_t>& use,
                              const std::vector<Eigen::Vector3d>& normals, std::size_t i,
                              std::vector<std::size_t>* row_of = nullptr) {
  std::vector<Reading> obs;
  for (const std::size_t r : use) {
    const double P = survey[r].rss[static_cast<Eigen::Index>(i)];
    if (!(std::isfinite(P) && P > 0.0)) continue;
    obs.push_back({survey[r].position_m, normals[r], std::log(P)});
    if (row_of) row_of->push_back(r);
  }
  return obs;
}

LedPass fit_leds(const RoomMap& map, const Layout& L, const std::vector<SurveyRow>& survey,
                 const std::vector<std::size_t>& use, const std::vector<Eigen::Vector3d>& normals,
                 const LedPass* start, const CalibrationConfig& c) {
  LedPass pass;
  const double M = map.receiver.lambertian_order;
  for (std::size_t i = 0; i < map.leds.size(); ++i) {
    const Led& base = map.leds[i];
    const std::vector<Reading> obs = readings(survey, use, normals, i);
    FitResult fit;
    if (obs.size() >= c.min_rows + static_cast<std::size_t>(L.n)) {
      const Eigen::VectorXd theta0 =
          start && start->fits[i].ok ? start->fits[i].theta : initial(base, L);
      fit = robust_fit(base, L, M, obs, theta0, c);
    }
    pass.leds.push_back(fit.ok ? apply(base, L, fit.theta) : base);
    pass.fits.push_back(std::move(fit));
  }
  return pass;
}

// The tilt of a group of rows given the LEDs: the slopes t of the receiver normal at
// heading 0 under a zero-mean prior of sigma_t, row r's normal having the slopes
// (carrier_slopes_r + t) turned by its heading (a tilt fixed to the carrier; one row with
// heading 0: that row's own tilt). Each LED's log residual is weighted by its robust
// scale and Tukey weight (a blocked reading cannot tilt the rows).
Eigen::Vector2d fit_tilt(const std::vector<Led>& leds, const std::vector<double>& scale, double M,
                         const std::vector<SurveyRow>& survey, const std::vector<std::size_t>& rows,
                         const std::vector<double>& heading, double sigma_t, double robust_k) {
  const std::size_t n = leds.size();
  std::vector<Eigen::Matrix2d> turn(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) turn[k] = Eigen::Rotation2Dd(heading[k]).toRotationMatrix();
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
  const auto residuals_at = [&](const Eigen::Vector2d& tt, Eigen::VectorXd& r) {
    r.resize(static_cast<Eigen::Index>(rows.size() * n));
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const SurveyRow& row = survey[rows[k]];
      const Eigen::Vector2d w = turn[k] * (row.carrier_slopes + tt);
      const Eigen::Vector3d nrm = slope_normal(w.x(), w.y());
      for (std::size_t i = 0; i < n; ++i) {
        const double P = row.rss[static_cast<Eigen::Index>(i)];
        const double h = rss(leds[i], M, row.position_m, nrm);
        r[static_cast<Eigen::Index>(k * n + i)] =
            std::isfinite(P) && P > 0.0 && h > 0.0 && scale[i] > 0.0 ? (std::log(P) - std::log(h)) / scale[i] : 0.0;
      }
    }
  };
  Eigen::VectorXd r;
  for (int it = 0; it < 20; ++it) {
    residuals_at(t, r);
    Eigen::VectorXd w(r.size());
    for (Eigen::Index i = 0; i < r.size(); ++i) {
      const double u = r[i] / robust_k;
      w[i] = std::abs(u) < 1.0 ? (1.0 - u * u) * (1.0 - u * u) : 0.0;
    }
    Eigen::Matrix<double, Eigen::Dynamic, 2> J(r.size(), 2);
    for (int j = 0; j < 2; ++j) {
      Eigen::Vector2d a = t, b = t;
      a[j] += 1e-6;
      b[j] -= 1e-6;
      Eigen::VectorXd ra, rb;
      residuals_at(a, ra);
      residuals_at(b, rb);
      J.col(j) = (ra - rb) / 2e-6;
    }
    const double wp = 1.0 / (sigma_t * sigma_t);
    const Eigen::Matrix2d N = J.transpose() * w.asDiagonal() * J + wp * Eigen::Matrix2d::Identity();
    const Eigen::Vector2d g = -J.transpose() * (w.asDiagonal() * r) - wp * t;
    const Eigen::Vector2d step = N.ldlt().solve(g);
    if (!step.allFinite()) break;
    t += step;
    if (step.norm() < 1e-9) break;
  }
  return t;
}

// The normals of the rows `use` given the LEDs: one tilt per carrier (its rows'
// headings turning it), a tilt of its own for a row on none (none when sigma_t is 0:
// its normal stays as given).
void fit_normals(const std::vector<Led>& leds, const std::vector<double>& scale, double M,
                 const std::vector<SurveyRow>& survey, const std::vector<std::size_t>& use, double sigma_t,
                 double carrier_sigma_t, double robust_k, std::vector<Eigen::Vector3d>& normals,
                 std::map<int, Eigen::Vector2d>* carrier_tilt = nullptr) {
  std::map<int, std::vector<std::size_t>> groups;
  for (const std::size_t r : use) {
    if (survey[r].carrier >= 0 && std::isfinite(survey[r].heading_rad)) {
      groups[survey[r].carrier].push_back(r);
    } else if (sigma_t > 0.0) {
      const Eigen::Vector2d t = fit_tilt(leds, scale, M, survey, {r}, {0.0}, sigma_t, robust_k);
      normals[r] = slope_normal(t.x(), t.y());
    }
  }
  for (const auto& [carrier, rows] : groups) {
    std::vector<double> heading;
    for (const std::size_t r : rows) heading.push_back(survey[r].heading_rad);
    const Eigen::Vector2d t = fit_tilt(leds, scale, M, survey, rows, heading, carrier_sigma_t, robust_k);
    if (carrier_tilt) (*carrier_tilt)[carrier] = t;
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const Eigen::Vector2d w = Eigen::Rotation2Dd(heading[k]).toRotationMatrix() * (survey[rows[k]].carrier_slopes + t);
      normals[rows[k]] = slope_normal(w.x(), w.y());
    }
  }
}

// Whether any of the rows `use` has a tilt to fit: each row's (survey_tilt_sigma > 0) or
// its carrier's.
bool fits_tilt(const CalibrationConfig& c, const std::vector<SurveyRow>& survey, const std::vector<std::size_t>& use) {
  return c.survey_tilt_sigma > 0.0 || std::any_of(use.begin(), use.end(), [&](std::size_t r) {
           return survey[r].carrier >= 0 && std::isfinite(survey[r].heading_rad);
         });
}

// The LEDs from the rows `use`, alternating with each row's (or carrier's) tilt when
// there is one to fit (block coordinate descent on the joint robust cost: each half-step
// lowers it); the carriers' tilts in carrier_tilt when given.
LedPass calibrate_rows(const RoomMap& map, const Layout& L, const std::vector<SurveyRow>& survey,
                       const std::vector<std::size_t>& use, std::vector<Eigen::Vector3d>& normals,
                       const CalibrationConfig& c, std::map<int, Eigen::Vector2d>* carrier_tilt = nullptr) {
  LedPass pass = fit_leds(map, L, survey, use, normals, nullptr, c);
  if (!fits_tilt(c, survey, use)) return pass;
  const double M = map.receiver.lambertian_order;
  for (int outer = 0; outer < c.tilt_passes; ++outer) {
    std::vector<double> scale(map.leds.size(), 0.0);
    for (std::size_t i = 0; i < map.leds.size(); ++i)
      if (pass.fits[i].ok) scale[i] = pass.fits[i].sigma;
    fit_normals(pass.leds, scale, M, survey, use, c.survey_tilt_sigma, c.carrier_tilt_sigma, c.robust_k, normals,
                carrier_tilt);
    pass = fit_leds(map, L, survey, use, normals, &pass, c);
  }
  return pass;
}

// The LEDs' joint robust cost at the receiver order of map_k, with every LED's constants
// (and the rows' tilts) refitted at that order: Tukey's rho of each reading's log residual
// over a scale per LED held fixed (scale, from one fit), so that the costs at different
// orders compare. Infinite when an LED that has a scale cannot be fitted.
double profile_cost(const RoomMap& map_k, const Layout& L, const std::vector<SurveyRow>& survey,
                    const std::vector<std::size_t>& use, std::vector<Eigen::Vector3d> normals,
                    const std::vector<double>& scale, const CalibrationConfig& c) {
  const LedPass pass = calibrate_rows(map_k, L, survey, use, normals, c);
  const double M = map_k.receiver.lambertian_order;
  const double rho_max = c.robust_k * c.robust_k / 6.0;
  double cost = 0.0;
  for (std::size_t i = 0; i < map_k.leds.size(); ++i) {
    if (!(scale[i] > 0.0)) continue;
    if (!pass.fits[i].ok) return std::numeric_limits<double>::infinity();
    for (const Reading& o : readings(survey, use, normals, i)) {
      const double h = rss(pass.leds[i], M, o.r, o.n);
      const double u = h > 0.0 ? (o.log_rss - std::log(h)) / (c.robust_k * scale[i]) : 1.0;
      const double v = 1.0 - std::min(1.0, u * u);
      cost += rho_max * (1.0 - v * v * v);
    }
  }
  return cost;
}

// The receiver order minimising profile_cost over c.receiver_order_range: a grid of
// 0.2 steps, then golden-section search between the best one's neighbours. The standard
// error from the cost's curvature there (rho is u^2 / 2 for a reading that fits, so the
// cost is half a chi-square in the order). NaN order: no order gives finite costs.
std::pair<double, double> fit_receiver_order(const RoomMap& map, const Layout& L, const std::vector<SurveyRow>& survey,
                                             const std::vector<std::size_t>& use,
                                             const std::vector<Eigen::Vector3d>& normals,
                                             const CalibrationConfig& c) {
  std::vector<Eigen::Vector3d> nominal_normals = normals;
  const LedPass nominal = calibrate_rows(map, L, survey, use, nominal_normals, c);
  std::vector<double> scale(map.leds.size(), 0.0);
  for (std::size_t i = 0; i < map.leds.size(); ++i)
    if (nominal.fits[i].ok) scale[i] = nominal.fits[i].sigma;
  const auto cost = [&](double k) {
    RoomMap m = map;
    m.receiver.lambertian_order = k;
    return profile_cost(m, L, survey, use, normals, scale, c);
  };
  const double lo = c.receiver_order_range.x(), hi = c.receiver_order_range.y();
  const int steps = std::max(1, static_cast<int>(std::ceil((hi - lo) / 0.2)));
  double best_k = std::nan(""), best = std::numeric_limits<double>::infinity();
  for (int j = 0; j <= steps; ++j) {
    const double k = lo + (hi - lo) * j / steps, v = cost(k);
    if (v < best) best = v, best_k = k;
  }
  if (!std::isfinite(best)) return {std::nan(""), std::nan("")};
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double a = std::max(lo, best_k - (hi - lo) / steps), b = std::min(hi, best_k + (hi - lo) / steps);
  double x1 = b - g * (b - a), x2 = a + g * (b - a), f1 = cost(x1), f2 = cost(x2);
  while (b - a > 1e-3) {
    if (f1 < f2) {
      b = x2, x2 = x1, f2 = f1, x1 = b - g * (b - a), f1 = cost(x1);
    } else {
      a = x1, x1 = x2, f1 = f2, x2 = a + g * (b - a), f2 = cost(x2);
    }
  }
  const double k = f1 < f2 ? x1 : x2, fk = std::min(f1, f2);
  if (fk > best) return {best_k, std::nan("")};
  const double h = 0.02;
  const double d2 = (cost(k + h) - 2.0 * fk + cost(k - h)) / (h * h);
  return {k, d2 > 0.0 && std::isfinite(d2) ? 1.0 / std::sqrt(d2) : std::nan("")};
}

}  // namespace

Calibration calibrate(const RoomMap& nominal, const std::vector<SurveyRow>& survey, const CalibrationConfig& config) {
  config.validate();
  const Layout L(config);
  const auto n_leds = static_cast<Eigen::Index>(nominal.leds.size());
  std::vector<std::size_t> all_rows;
  std::vector<Eigen::Vector3d> normals;
  for (std::size_t r = 0; r < survey.size(); ++r) {
    const SurveyRow& row = survey[r];
    normals.push_back(row.normal.allFinite() && row.normal.norm() > 0.0 ? row.normal.normalized()
                                                                        : nominal.receiver.normal);
    if (row.rss.size() == n_leds && row.position_m.allFinite()) all_rows.push_back(r);
  }
  // The receiver's order first: the LEDs' constants below are fitted at it.
  RoomMap map = nominal;
  std::string order_note;
  double order = std::nan(""), order_se = std::nan("");
  if (config.fit_receiver_order) {
    std::tie(order, order_se) = fit_receiver_order(nominal, L, survey, all_rows, normals, config);
    const Eigen::Vector2d& range = config.receiver_order_range;
    if (!std::isfinite(order))
      order_note = "; the receiver order could not be fitted (no order in range fits every LED): the map's is kept";
    else if (!std::isfinite(order_se))
      order_note = "; the survey does not determine the receiver order: the map's is kept";
    else if (std::min(order - range.x(), range.y() - order) < 1e-2)
      order_note = "; the receiver order is at the end of the range tried";
    if (std::isfinite(order) && std::isfinite(order_se)) map.receiver.lambertian_order = order;
    else order = order_se = std::nan("");
  }
  Calibration cal;
  cal.map = map;
  cal.receiver_order = order;
  cal.receiver_order_se = order_se;
  const double M = map.receiver.lambertian_order;
  std::vector<Eigen::Vector3d> fitted_normals = normals;
  const LedPass pass = calibrate_rows(map, L, survey, all_rows, fitted_normals, config, &cal.carrier_tilt);

  // Cross-validated model error: contiguous blocks of rows, or one block per recording
  // when the rows come from two or more, each predicted by a calibration on the others
  // (its rows' tilt fitted to them as the tracker would; the receiver order stays the one
  // fitted on all rows).
  std::vector<int> recordings;
  for (const std::size_t r : all_rows) {
    const int id = survey[r].recording;
    if (id >= 0 && std::find(recordings.begin(), recordings.end(), id) == recordings.end()) recordings.push_back(id);
  }
  const bool by_recording = recordings.size() >= 2;
  const std::size_t blocks = std::min<std::size_t>(static_cast<std::size_t>(config.folds), all_rows.size() / 2);
  const std::size_t folds = by_recording ? recordings.size() : blocks;
  std::vector<double> cv2(map.leds.size(), 0.0), cv_n(map.leds.size(), 0.0);
  // The same held-out residuals, row by row, for the model error's components
  // (noise_model.hpp). At the rows' given normals, or their carrier's fitted tilt: a tilt
  // fitted to a row alone is the tilt component's to measure, not to hide.
  std::vector<ModelResidualRow> component_rows;
  for (std::size_t f = 0; f < folds && folds >= 2; ++f) {
    const std::size_t lo = f * all_rows.size() / folds, hi = (f + 1) * all_rows.size() / folds;
    std::vector<std::size_t> train, test;
    for (std::size_t k = 0; k < all_rows.size(); ++k) {
      const bool held_out = by_recording ? survey[all_rows[k]].recording == recordings[f] : k >= lo && k < hi;
      (held_out ? test : train).push_back(all_rows[k]);
    }
    std::vector<Eigen::Vector3d> fold_normals = normals;
    const LedPass part = calibrate_rows(map, L, survey, train, fold_normals, config);
    std::vector<double> scale(map.leds.size(), 0.0);
    for (std::size_t i = 0; i < map.leds.size(); ++i)
      if (part.fits[i].ok) scale[i] = part.fits[i].sigma;
    // The held-out rows' tilt fitted to them alone, as the tracker would.
    std::vector<Eigen::Vector3d> test_normals = normals;
    if (fits_tilt(config, survey, test))
      fit_normals(part.leds, scale, M, survey, test, config.survey_tilt_sigma, config.carrier_tilt_sigma,
                  config.robust_k, test_normals);
    for (const std::size_t r : test) {
      const Eigen::Vector3d& n = test_normals[r];
      const Eigen::Vector3d& n0 = survey[r].carrier >= 0 ? test_normals[r] : normals[r];
      const Eigen::Matrix<double, 3, 2> dn = slope_normal_jacobian(n0.x() / n0.z(), n0.y() / n0.z());
      ModelResidualRow row{Eigen::VectorXd::Constant(n_leds, std::nan("")),
                           Eigen::Matrix<double, Eigen::Dynamic, 2>::Constant(n_leds, 2, std::nan(""))};
      for (std::size_t i = 0; i < map.leds.size(); ++i) {
        if (!part.fits[i].ok || !pass.fits[i].ok) continue;
        const auto k = static_cast<Eigen::Index>(i);
        const double P = survey[r].rss[k];
        const double h = rss(part.leds[i], M, survey[r].position_m, n);
        if (!(std::isfinite(P) && P > 0.0 && h > 0.0)) continue;
        const double x = std::log(P) - std::log(h);
        if (std::abs(x) < config.robust_k * pass.fits[i].sigma) {  // outliers are not model error
          cv2[i] += x * x;
          cv_n[i] += 1.0;
          const RssGradient g = rss_with_gradient(part.leds[i], M, survey[r].position_m, n0);
          if (g.rss > 0.0) {
            row.z[k] = std::log(P) - std::log(g.rss);
            row.tilt_jacobian.row(k) = (dn.transpose() * g.d_normal).transpose() / g.rss;
          }
        }
      }
      component_rows.push_back(std::move(row));
    }
  }

  const ModelErrorComponents components = estimate_model_error_components(component_rows, map.leds.size());
  cal.model_error_message = components.message;
  if (components.ok) {
    cal.map.receiver.model_gain_error = cal.model_gain_error = components.gain;
    cal.map.receiver.model_tilt_error = cal.model_tilt_error = components.tilt;
  }
  int fitted = 0, seen = 0;
  for (std::size_t i = 0; i < map.leds.size(); ++i) {
    const Led& base = map.leds[i];
    LedFit fit;
    fit.id = base.id;
    std::vector<std::size_t> row_of;
    const std::vector<Reading> obs = readings(survey, all_rows, fitted_normals, i, &row_of);
    fit.readings = obs.size();
    if (!obs.empty()) ++seen;
    const FitResult& all = pass.fits[i];
    if (!all.ok) {
      fit.message = obs.size() < config.min_rows + static_cast<std::size_t>(L.n)
                        ? std::to_string(obs.size()) + " readings, " +
                              std::to_string(config.min_rows + static_cast<std::size_t>(L.n)) + " needed"
                        : "the fit did not converge to a well-determined solution";
      cal.leds.push_back(fit);
      continue;
    }
    fit.iterations = all.iterations;
    const Led& led = pass.leds[i];
    // A survey that cannot separate the constants can trade them into values no lamp
    // has (a negative order, a lamp outside the room); the map keeps the nominal ones.
    const Eigen::Vector3d& p = led.position_m;
    std::string unphysical;
    if (!(led.gain > 0.0)) unphysical = "gain " + std::to_string(led.gain) + " is not positive";
    else if (!(led.lambertian_order > 0.0)) unphysical = "order " + std::to_string(led.lambertian_order) + " is not positive";
    else if (!(p.x() >= 0.0 && p.x() <= map.size_m.x() && p.y() >= 0.0 && p.y() <= map.size_m.y()))
      unphysical = "position (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ") m is outside the room";
    if (!unphysical.empty()) {
      fit.message = "fitted " + unphysical + ": this survey cannot determine the constants asked for (fit fewer)";
      cal.leds.push_back(fit);
      continue;
    }
    fit.gain = led.gain;
    fit.order = led.lambertian_order;
    fit.position_xy = led.position_m.head<2>();
    fit.axis_slope << -led.axis.x() / led.axis.z(), -led.axis.y() / led.axis.z();
    const auto se = [&](int j) { return j >= 0 ? std::sqrt(all.cov(j, j)) : 0.0; };
    fit.gain_se = L.gain >= 0 ? fit.gain * se(L.gain) : 0.0;  // d exp(t) = exp(t) dt
    fit.order_se = se(L.order);
    if (L.pos >= 0) fit.position_se << se(L.pos), se(L.pos + 1);
    if (L.axis >= 0) fit.axis_se << se(L.axis), se(L.axis + 1);
    const Eigen::VectorXd r = residuals(base, L, all.theta, M, obs);
    double kept = 0.0, r2 = 0.0;
    for (Eigen::Index k = 0; k < r.size(); ++k) {
      if (all.weight[k] > 0.0) {
        kept += 1.0;
        r2 += r[k] * r[k];
      } else {
        ++fit.rejected;
      }
    }
    fit.residual_rms = std::sqrt(r2 / std::max(1.0, kept));
    const double own = components.ok ? components.led[static_cast<Eigen::Index>(i)] : std::nan("");
    fit.model_error = std::isfinite(own) ? own : cv_n[i] > 0.0 ? std::sqrt(cv2[i] / cv_n[i]) : fit.residual_rms;
    // A relative error of 100 % says the readings are not where the survey's truth puts
    // them (another frame, a wrong height), and no map can carry it.
    if (!(fit.model_error < 1.0)) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.3g", fit.model_error);
      fit.message = std::string("fitted model error ") + buf +
                    " (relative) is 100 % or more: the survey does not fit this LED's model (its truth in "
                    "another frame or at another height?)";
      cal.leds.push_back(fit);
      continue;
    }
    fit.fitted = true;
    fit.message = "fitted in " + std::to_string(fit.iterations) + " iterations";
    Led& out = cal.map.leds[i];
    out = led;
    out.model_error = std::max(fit.model_error, 1e-4);  // 0 would read as "not given"
    cal.leds.push_back(fit);
    ++fitted;
  }
  for (const std::size_t r : all_rows) {
    const Eigen::Vector3d& n = fitted_normals[r];
    cal.row_tilt.emplace_back(n.x() / n.z(), n.y() / n.z());
  }
  cal.ok = fitted == seen && fitted > 0;
  cal.message = std::to_string(fitted) + " of " + std::to_string(map.leds.size()) + " LEDs fitted from " +
                std::to_string(all_rows.size()) + " survey rows" + order_note;
  if (config.fit_receiver_order && !std::isfinite(order)) cal.ok = false;
  return cal;
}

}  // namespace vlp
