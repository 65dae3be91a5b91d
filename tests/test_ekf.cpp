#include "vlp/ekf.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "vlp/config_error.hpp"
#include "vlp/lambertian.hpp"
#include "vlp/map.hpp"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Unequal per-LED noise (what Allan variance would report), in RSS units of the paper
// room with unit gains: RSS spans about 0.002 (far corner) to 0.4 (under a lamp).
const Eigen::VectorXd& true_sigma() {
  static const Eigen::VectorXd s = (Eigen::VectorXd(5) << 0.0004, 0.001, 0.0002, 0.002, 0.0006).finished();
  return s;
}

Eigen::VectorXd noiseless_rss(const vlp::RoomMap& map, const Eigen::Vector2d& p) {
  Eigen::VectorXd out(static_cast<Eigen::Index>(map.leds.size()));
  const Eigen::Vector3d r{p.x(), p.y(), map.receiver.height_m};
  for (std::size_t i = 0; i < map.leds.size(); ++i)
    out[static_cast<Eigen::Index>(i)] = vlp::rss(map.leds[i], map.receiver.lambertian_order, r);
  return out;
}

Eigen::VectorXd noisy_rss(const vlp::RoomMap& map, const Eigen::Vector2d& p,
                          const Eigen::VectorXd& sigma, std::mt19937_64& rng) {
  Eigen::VectorXd m = noiseless_rss(map, p);
  std::normal_distribution<double> g(0.0, 1.0);
  for (Eigen::Index i = 0; i < m.size(); ++i) m[i] += sigma[i] * g(rng);
  return m;
}

vlp::Fix fix_at(const Eigen::Vector2d& p, double sigma_m) {
  vlp::Fix f;
  f.position_m << p, 1.25;
  f.covariance.topLeftCorner<2, 2>() = Eigen::Matrix2d::Identity() * sigma_m * sigma_m;
  f.status = vlp::FixStatus::ok;
  return f;
}

// The paper's dynamic test (Section V.B.b): clockwise triangle (4.5,4.5) -> (4.5,0.5)
// -> (0.5,0.5) -> (4.5,4.5) at 1 m/s.
Eigen::Vector2d triangle(double t) {
  const Eigen::Vector2d c[] = {{4.5, 4.5}, {4.5, 0.5}, {0.5, 0.5}, {4.5, 4.5}};
  for (int k = 0; k < 3; ++k) {
    const double len = (c[k + 1] - c[k]).norm();
    if (t <= len) return c[k] + (c[k + 1] - c[k]) * (t / len);
    t -= len;
  }
  return c[3];
}
const double kTriangleLength = 8.0 + 4.0 * std::sqrt(2.0);

struct RunStats {
  double mean_error_m = 0.0;
  int steps = 0;
  int not_ok = 0;
  int blocked_steps = 0;
  int blocked_gated = 0;  // blocked steps on which LED1 was gated
};

// Tracks the triangle at 10 Hz with RSS noise true_sigma(); the filter is told
// filter_sigma (empty: C_R = default_variance for every LED). LED1 can be partly blocked
// (RSS x 0.3) during [block_from_s, block_to_s).
RunStats track_triangle(const vlp::EkfConfig& cfg, const Eigen::VectorXd& filter_sigma,
                        std::uint64_t seed, double block_from_s = -1.0, double block_to_s = -1.0) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::Ekf ekf(map, cfg);
  std::mt19937_64 rng(seed);
  ekf.initialize(fix_at(triangle(0.0) + Eigen::Vector2d{0.05, -0.05}, 0.1), 0.0);
  RunStats st;
  double sum = 0.0;
  for (int k = 1; 0.1 * k <= kTriangleLength; ++k) {
    const double t = 0.1 * k;
    Eigen::VectorXd m = noisy_rss(map, triangle(t), true_sigma(), rng);
    const bool blocked = t >= block_from_s && t < block_to_s;
    if (blocked) m[0] *= 0.3;
    const vlp::TrackStep step = ekf.update(t, m, filter_sigma);
    if (step.status != vlp::TrackStatus::ok) ++st.not_ok;
    if (blocked) {
      ++st.blocked_steps;
      if (std::find(step.gated.begin(), step.gated.end(), 0u) != step.gated.end()) ++st.blocked_gated;
    }
    sum += (Eigen::Vector2d{ekf.x_m(), ekf.y_m()} - triangle(t)).norm();
    ++st.steps;
  }
  st.mean_error_m = sum / st.steps;
  return st;
}

void expect_symmetric_pd(const Eigen::Matrix4d& P) {
  ASSERT_TRUE(P.allFinite());
  EXPECT_LE((P - P.transpose()).cwiseAbs().maxCoeff(), 1e-15 * P.cwiseAbs().maxCoeff());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(P);
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
}

TEST(EkfConfig, DefaultsAreValid) { EXPECT_NO_THROW(vlp::EkfConfig{}.validate()); }

TEST(EkfConfig, RejectsEachBadField) {
  const double bad_values[] = {0.0, -1.0, kNaN, std::numeric_limits<double>::infinity()};
  struct Field { const char* key; double vlp::EkfConfig::*member; };
  const Field fields[] = {{"accel_noise_mps2", &vlp::EkfConfig::accel_noise_mps2},
                          {"initial_velocity_sigma_mps", &vlp::EkfConfig::initial_velocity_sigma_mps},
                          {"default_variance", &vlp::EkfConfig::default_variance},
                          {"max_dt_s", &vlp::EkfConfig::max_dt_s},
                          {"gate_probability", &vlp::EkfConfig::gate_probability},
                          {"tilt_ok_probability", &vlp::EkfConfig::tilt_ok_probability},
                          {"gain_sigma", &vlp::EkfConfig::gain_sigma},
                          {"gain_tau_s", &vlp::EkfConfig::gain_tau_s}};
  for (const auto& f : fields) {
    for (double v : bad_values) {
      vlp::EkfConfig c;
      c.*f.member = v;
      try {
        c.validate();
        ADD_FAILURE() << f.key << " = " << v << " accepted";
      } catch (const vlp::ConfigError& e) {
        EXPECT_EQ(e.key(), f.key);
        EXPECT_EQ(e.file(), "EkfConfig");
      }
    }
  }
  // The tilt's sigma is also the fixes' prior: a slope in [1e-6, 1].
  for (double v : {0.0, 1e-300, 2.0, kNaN}) {
    vlp::EkfConfig c;
    c.tilt_sigma = v;
    try {
      c.validate();
      ADD_FAILURE() << "tilt_sigma = " << v << " accepted";
    } catch (const vlp::ConfigError& e) {
      EXPECT_EQ(e.key(), "tilt_sigma");
    }
  }
  vlp::EkfConfig c;
  c.gate_probability = 1.0;
  EXPECT_THROW(c.validate(), vlp::ConfigError);
  c.gate_probability = 0.999;
  EXPECT_NO_THROW(c.validate());
}

TEST(Ekf, ConstructorValidates) {
  vlp::EkfConfig c;
  c.max_dt_s = -1.0;
  EXPECT_THROW(vlp::Ekf(vlp::paper_darkroom(), c), vlp::ConfigError);
}

TEST(Ekf, GateThresholdIsChiSquareQuantile) {
  // Tabulated chi-square (1 dof) upper quantiles.
  const std::pair<double, double> table[] = {{0.05, 3.841458820694124}, {0.01, 6.634896601021214},
                                             {1e-3, 10.82756617139634}, {1e-6, 23.92812697687947}};
  for (auto [p, q] : table) {
    vlp::EkfConfig c;
    c.gate_probability = p;
    EXPECT_NEAR(vlp::Ekf(vlp::paper_darkroom(), c).gate_threshold(), q, 1e-9 * q) << p;
  }
}

TEST(Ekf, StatusNames) {
  EXPECT_EQ(vlp::to_string(vlp::TrackStatus::ok), "ok");
  EXPECT_EQ(vlp::to_string(vlp::TrackStatus::not_initialized), "not_initialized");
  EXPECT_EQ(vlp::to_string(vlp::TrackStatus::degraded), "degraded");
  EXPECT_EQ(vlp::to_string(vlp::TrackStatus::coasting), "coasting");
  EXPECT_EQ(vlp::to_string(vlp::TrackStatus::reset), "reset");
  EXPECT_EQ(vlp::to_string(vlp::TrackStatus::bad_input), "bad_input");
}

TEST(Ekf, InitializeFromFix) {
  vlp::Ekf ekf(vlp::paper_darkroom());
  EXPECT_FALSE(ekf.initialized());
  vlp::Fix f = fix_at({1.0, 2.0}, 0.1);
  f.covariance(0, 1) = f.covariance(1, 0) = 0.004;
  f.covariance(2, 2) = 7.0;  // the z row must not leak into the 2-D state
  ekf.initialize(f, 3.0);
  ASSERT_TRUE(ekf.initialized());
  EXPECT_EQ(ekf.state(), Eigen::Vector4d(1.0, 2.0, 0.0, 0.0));
  EXPECT_EQ(ekf.time_s(), 3.0);
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  P.topLeftCorner<2, 2>() << 0.01, 0.004, 0.004, 0.01;
  P(2, 2) = P(3, 3) = 1.0;  // initial_velocity_sigma_mps^2
  EXPECT_TRUE(ekf.covariance().isApprox(P, 1e-15));
}

TEST(Ekf, InitializeReplacesUnusableCovariance) {
  const Eigen::Matrix2d bad[] = {Eigen::Matrix2d::Zero(), Eigen::Matrix2d{{1.0, 2.0}, {2.0, 1.0}},
                                 Eigen::Matrix2d{{kNaN, 0.0}, {0.0, 1.0}}, -Eigen::Matrix2d::Identity()};
  for (const auto& C : bad) {
    vlp::Ekf ekf(vlp::paper_darkroom());
    vlp::Fix f = fix_at({1.0, 2.0}, 0.1);
    f.covariance.topLeftCorner<2, 2>() = C;
    ekf.initialize(f, 0.0);
    ASSERT_TRUE(ekf.initialized());
    EXPECT_TRUE((ekf.covariance().topLeftCorner<2, 2>().isApprox(Eigen::Matrix2d::Identity() * 0.25)))
        << C;
  }
}

TEST(Ekf, InitializeRejectsNonFinitePositionOrTime) {
  vlp::Ekf ekf(vlp::paper_darkroom());
  ekf.initialize(vlp::Fix{}, 0.0);  // default Fix: NaN position
  EXPECT_FALSE(ekf.initialized());
  ekf.initialize(fix_at({1.0, 1.0}, 0.1), kNaN);
  EXPECT_FALSE(ekf.initialized());
  ekf.initialize(fix_at({1.0, 1.0}, 0.1), 0.0);
  EXPECT_TRUE(ekf.initialized());
  ekf.initialize(vlp::Fix{}, 1.0);  // a bad fix drops an existing track
  EXPECT_FALSE(ekf.initialized());
}

TEST(Ekf, BadInputsLeaveStateUnchanged) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::Ekf ekf(map);
  const Eigen::VectorXd m = noiseless_rss(map, {2.0, 2.0});
  EXPECT_EQ(ekf.update(0.0, m).status, vlp::TrackStatus::not_initialized);

  ekf.initialize(fix_at({2.1, 2.0}, 0.1), 1.0);
  const Eigen::Vector4d s0 = ekf.state();
  const Eigen::Matrix4d P0 = ekf.covariance();
  auto unchanged = [&] {
    EXPECT_EQ(ekf.state(), s0);
    EXPECT_EQ(ekf.covariance(), P0);
    EXPECT_EQ(ekf.time_s(), 1.0);
    EXPECT_TRUE(ekf.initialized());
  };
  vlp::TrackStep st = ekf.update(1.1, m.head(4));
  EXPECT_EQ(st.status, vlp::TrackStatus::bad_input);
  EXPECT_FALSE(st.message.empty());
  unchanged();
  EXPECT_EQ(ekf.update(1.1, Eigen::VectorXd(6).setConstant(0.1)).status, vlp::TrackStatus::bad_input);
  unchanged();
  EXPECT_EQ(ekf.update(1.1, m, Eigen::VectorXd::Constant(3, 0.01)).status, vlp::TrackStatus::bad_input);
  unchanged();
  EXPECT_EQ(ekf.update(0.9, m).status, vlp::TrackStatus::bad_input);  // time went backwards
  unchanged();
  EXPECT_EQ(ekf.update(kNaN, m).status, vlp::TrackStatus::bad_input);
  unchanged();
  EXPECT_EQ(ekf.update(std::numeric_limits<double>::infinity(), m).status, vlp::TrackStatus::bad_input);
  unchanged();
}

TEST(Ekf, NoUsableLedPredictsOnly) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::Ekf ekf(map);
  ekf.initialize(fix_at({2.0, 2.0}, 0.1), 0.0);
  Eigen::VectorXd m(5);
  m << kNaN, 0.0, -0.1, std::numeric_limits<double>::infinity(), kNaN;  // none usable
  const Eigen::Matrix4d P0 = ekf.covariance();
  const vlp::TrackStep st = ekf.update(0.5, m);
  EXPECT_EQ(st.status, vlp::TrackStatus::coasting);
  EXPECT_EQ(st.message, "no LED with a finite positive RSS");
  EXPECT_EQ(st.leds_used, 0);
  EXPECT_EQ(ekf.time_s(), 0.5);
  // Velocity 0, so the mean stays; the position variance grows by dt^2 var(v) + q dt^3/3.
  EXPECT_NEAR(ekf.x_m(), 2.0, 1e-15);
  const double q = 0.25, dt = 0.5;
  EXPECT_NEAR(ekf.covariance()(0, 0), P0(0, 0) + dt * dt * P0(2, 2) + q * dt * dt * dt / 3.0, 1e-15);
  EXPECT_NEAR(ekf.covariance()(0, 2), dt * P0(2, 2) + q * dt * dt / 2.0, 1e-15);
  EXPECT_NEAR(ekf.covariance()(2, 2), P0(2, 2) + q * dt, 1e-15);
}

TEST(Ekf, GapLongerThanMaxDtDropsTrack) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::EkfConfig cfg;
  cfg.max_dt_s = 2.0;
  vlp::Ekf ekf(map, cfg);
  ekf.initialize(fix_at({2.0, 2.0}, 0.1), 0.0);
  const Eigen::VectorXd m = noiseless_rss(map, {2.0, 2.0});
  // Exactly max_dt_s is still a step (R = C_R = 1 leaves P large: degraded, not ok).
  EXPECT_EQ(ekf.update(2.0, m).status, vlp::TrackStatus::degraded);
  const vlp::TrackStep st = ekf.update(4.5, m);
  EXPECT_EQ(st.status, vlp::TrackStatus::not_initialized);
  EXPECT_FALSE(ekf.initialized());
  EXPECT_EQ(ekf.update(4.6, m).status, vlp::TrackStatus::not_initialized);
  ekf.initialize(fix_at({2.0, 2.0}, 0.1), 4.6);
  EXPECT_EQ(ekf.update(4.7, m).status, vlp::TrackStatus::ok);
}

TEST(Ekf, StationaryReceiverConverges) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  const Eigen::Vector2d truth{1.7, 3.2};
  std::mt19937_64 rng(7);
  vlp::EkfConfig cfg;
  cfg.accel_noise_mps2 = 0.05;  // held still
  vlp::Ekf ekf(map, cfg);
  ekf.initialize(fix_at(truth + Eigen::Vector2d{0.3, -0.25}, 0.4), 0.0);
  for (int k = 1; k <= 300; ++k) {
    const vlp::TrackStep st = ekf.update(0.1 * k, noisy_rss(map, truth, true_sigma(), rng), true_sigma());
    ASSERT_EQ(st.status, vlp::TrackStatus::ok) << k;
    EXPECT_EQ(st.leds_used, 5);
  }
  const Eigen::Vector2d est{ekf.x_m(), ekf.y_m()};
  const Eigen::Vector4d sd = ekf.covariance().diagonal().cwiseSqrt();
  std::printf("stationary: error %.4f m, sigma (%.4f, %.4f) m, speed %.4f m/s\n", (est - truth).norm(),
              sd[0], sd[1], ekf.state().tail<2>().norm());
  // Averaging over time beats one snapshot: the CRLB of a single epoch here is
  // (0.0177, 0.0202) m with these sigmas.
  EXPECT_LT(sd[0], 0.0177);
  EXPECT_LT(sd[1], 0.0202);
  // Consistent with its own covariance (4 sigma) and far closer than the 0.39 m start.
  for (int k = 0; k < 4; ++k)
    EXPECT_LT(std::abs(ekf.state()[k] - (k < 2 ? truth[k] : 0.0)), 4.0 * sd[k]) << k;
  EXPECT_LT((est - truth).norm(), 0.03);
}

TEST(Ekf, ExtremeSigmasNeverMakeTheStateNaN) {
  // sigma 1e160 squares to infinity and 1e-170 to zero: either would make S infinite or
  // singular and the update NaN, which the filter would never leave. They count as no
  // sigma (C_R), and the track stays finite and close.
  const vlp::RoomMap map = vlp::paper_darkroom();
  const Eigen::Vector2d truth{2.2, 1.4};
  std::mt19937_64 rng(3);
  vlp::Ekf ekf(map, vlp::EkfConfig{});
  ekf.initialize(fix_at(truth, 0.05), 0.0);
  Eigen::VectorXd sigma = true_sigma();
  sigma[0] = 1e160;
  sigma[1] = 1e-170;
  for (int k = 1; k <= 50; ++k) {
    const vlp::TrackStep st = ekf.update(0.1 * k, noisy_rss(map, truth, true_sigma(), rng), sigma);
    ASSERT_NE(st.status, vlp::TrackStatus::bad_input) << k << ": " << st.message;
    ASSERT_TRUE(ekf.state().allFinite() && ekf.covariance().allFinite()) << k;
  }
  EXPECT_LT((Eigen::Vector2d{ekf.x_m(), ekf.y_m()} - truth).norm(), 0.05);
}

TEST(Ekf, NoiselessUpdateLandsOnMeasurementManifold) {
  // Two LEDs determine (x, y): with R and Q negligible one update is a Gauss-Newton step
  // onto the set where h(s) = m, so both residuals shrink by far more than the offset.
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::EkfConfig cfg;
  cfg.accel_noise_mps2 = 1e-9;
  vlp::Ekf ekf(map, cfg);
  const Eigen::Vector2d truth{3.1, 1.4}, start{3.13, 1.38};
  ekf.initialize(fix_at(start, 0.03), 0.0);
  Eigen::VectorXd m = noiseless_rss(map, truth);
  m[1] = m[3] = m[4] = kNaN;  // LED1 and LED3 only
  const vlp::TrackStep st = ekf.update(0.0, m, Eigen::VectorXd::Constant(5, 1e-12));
  ASSERT_EQ(st.status, vlp::TrackStatus::degraded);  // two LEDs: an update, never ok
  EXPECT_EQ(st.leds_used, 2);
  const Eigen::VectorXd before = m - noiseless_rss(map, start);
  const Eigen::VectorXd after = m - noiseless_rss(map, ekf.state().head<2>());
  for (Eigen::Index i : {0, 2}) EXPECT_LT(std::abs(after[i]), 0.05 * std::abs(before[i])) << i;
  EXPECT_LT((ekf.state().head<2>() - truth).norm(), 0.05 * (start - truth).norm());
  // Both directions are now pinned down.
  EXPECT_LT((ekf.covariance().topLeftCorner<2, 2>().trace()), 0.01 * 2 * 0.03 * 0.03);
}

TEST(Ekf, SingleLedUpdateMovesAlongItsGradient) {
  // Fewer than 3 LEDs is fine for a filter: one LED constrains one direction.
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::Ekf ekf(map);
  const Eigen::Vector2d start{2.0, 2.0};
  ekf.initialize(fix_at(start, 0.2), 0.0);
  Eigen::VectorXd m = Eigen::VectorXd::Constant(5, kNaN);
  m[2] = vlp::rss(map.leds[2], 1.0, {1.9, 2.0, map.receiver.height_m});  // LED3 at (2.5, 2.5)
  const vlp::TrackStep st = ekf.update(0.0, m, Eigen::VectorXd::Constant(5, 1e-4));
  ASSERT_EQ(st.status, vlp::TrackStatus::degraded);
  EXPECT_EQ(st.leds_used, 1);
  const Eigen::Vector2d d = ekf.state().head<2>() - start;
  // P is isotropic, so the step is parallel to the gradient, i.e. along (1, 1), and
  // away from the LED since the measured RSS is weaker.
  EXPECT_NEAR(d.x(), d.y(), 1e-12);
  EXPECT_LT(d.x(), 0.0);
}

// The triangle turns its 1 m/s velocity by 90-135 degrees at once at each corner, under
// a lamp; the white-acceleration density has to cover that manoeuvre.
vlp::EkfConfig triangle_config() {
  vlp::EkfConfig cfg;
  cfg.accel_noise_mps2 = 2.0;
  return cfg;
}

TEST(Ekf, TracksPaperTriangleAndAllanRBeatsIdentity) {
  const vlp::EkfConfig cfg = triangle_config();
  const RunStats allan = track_triangle(cfg, true_sigma(), 42);
  const RunStats identity = track_triangle(cfg, Eigen::VectorXd(), 42);  // R = C_R I, C_R = 1
  std::printf("triangle, %d steps: mean error R=diag(sigma^2) %.4f m, R=I %.4f m (%.1f%% better)\n",
              allan.steps, allan.mean_error_m, identity.mean_error_m,
              100.0 * (1.0 - allan.mean_error_m / identity.mean_error_m));
  EXPECT_EQ(allan.not_ok, 0);
  EXPECT_LT(allan.mean_error_m, 0.05);
  EXPECT_LT(allan.mean_error_m, 0.5 * identity.mean_error_m);
}

TEST(Ekf, GateDropsBlockedLed) {
  const vlp::EkfConfig cfg = triangle_config();
  // LED1 (4.5, 0.5) partly blocked (RSS x 0.3) while the first leg approaches it.
  for (std::uint64_t seed : {42u, 43u, 44u}) {
    const RunStats clean = track_triangle(cfg, true_sigma(), seed);
    const RunStats blocked = track_triangle(cfg, true_sigma(), seed, 1.0, 3.5);
    vlp::EkfConfig open = cfg;
    open.gate_probability = 1e-300;  // threshold ~1380: practically no gate
    const RunStats ungated = track_triangle(open, true_sigma(), seed, 1.0, 3.5);
    std::printf("seed %d, LED1 blocked 1-3.5 s: mean error %.4f m gated (%d/%d blocked steps), "
                "%.4f m without gate, clean %.4f m\n", static_cast<int>(seed), blocked.mean_error_m,
                blocked.blocked_gated, blocked.blocked_steps, ungated.mean_error_m, clean.mean_error_m);
    EXPECT_GE(blocked.blocked_gated, blocked.blocked_steps - 1);
    EXPECT_LT(blocked.mean_error_m, 1.3 * clean.mean_error_m);
    // The blockage matters: without the gate it costs several times the error.
    EXPECT_GT(ungated.mean_error_m, 5.0 * blocked.mean_error_m);
  }
  vlp::EkfConfig strict = cfg;
  strict.gate_probability = 1.0 - 1e-15;  // threshold ~ 0: every LED gated
  const RunStats all_gated = track_triangle(strict, true_sigma(), 42);
  EXPECT_EQ(all_gated.not_ok, all_gated.steps);
}

TEST(Ekf, GateReportsWhichLed) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  const Eigen::Vector2d truth{3.5, 1.5};
  std::mt19937_64 rng(3);
  vlp::Ekf ekf(map);
  ekf.initialize(fix_at(truth, 0.02), 0.0);
  for (int k = 1; k <= 20; ++k) ekf.update(0.1 * k, noisy_rss(map, truth, true_sigma(), rng), true_sigma());
  Eigen::VectorXd m = noisy_rss(map, truth, true_sigma(), rng);
  m[0] *= 0.3;
  vlp::Ekf without_led1 = ekf;
  const vlp::TrackStep st = ekf.update(2.1, m, true_sigma());
  EXPECT_EQ(st.status, vlp::TrackStatus::ok);
  EXPECT_EQ(st.leds_used, 4);
  EXPECT_EQ(st.leds_gated, 1);
  ASSERT_EQ(st.gated.size(), 1u);
  EXPECT_EQ(st.gated[0], 0u);
  // A gated LED has no influence at all: same as not having seen it.
  m[0] = kNaN;
  EXPECT_EQ(without_led1.update(2.1, m, true_sigma()).leds_used, 4);
  EXPECT_EQ(ekf.state(), without_led1.state());
  EXPECT_EQ(ekf.covariance(), without_led1.covariance());
}

TEST(Ekf, AllGatedKeepsPrediction) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::Ekf ekf(map);
  ekf.initialize(fix_at({2.0, 2.0}, 0.01), 0.0);
  const Eigen::VectorXd m = noiseless_rss(map, {4.0, 4.0});  // 2.8 m away: every LED disagrees
  const vlp::TrackStep st = ekf.update(0.1, m, Eigen::VectorXd::Constant(5, 1e-4));
  EXPECT_EQ(st.status, vlp::TrackStatus::coasting);
  EXPECT_EQ(st.message, "every LED failed the innovation gate");
  EXPECT_EQ(st.leds_used, 0);
  EXPECT_EQ(st.leds_gated, 5);
  EXPECT_EQ(ekf.x_m(), 2.0);
  EXPECT_EQ(ekf.y_m(), 2.0);
  EXPECT_EQ(ekf.time_s(), 0.1);
}

TEST(Ekf, RandomLedSubsetsAndIrregularStepsKeepPSymmetricPositiveDefinite) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  vlp::Ekf ekf(map);
  // Constant velocity across the room and back (a slow circle keeps it inside).
  auto truth = [](double t) { return Eigen::Vector2d{2.5 + 1.5 * std::cos(0.2 * t), 2.5 + 1.5 * std::sin(0.2 * t)}; };
  ekf.initialize(fix_at(truth(0.0), 0.1), 0.0);
  double t = 0.0, err_sum = 0.0;
  int counted = 0, few_led_steps = 0;
  const int steps = 5000;
  for (int k = 0; k < steps; ++k) {
    const double r = u(rng);
    t += r < 0.1 ? 0.0 : 0.01 + 0.29 * u(rng);  // some dt == 0, the rest 10-300 ms
    Eigen::VectorXd m = noisy_rss(map, truth(t), true_sigma(), rng);
    int seen = 0;  // finite and positive: noise can push a faint LED below zero
    for (Eigen::Index i = 0; i < 5; ++i) {
      if (u(rng) < 0.5) m[i] = kNaN;
      else if (m[i] > 0.0) ++seen;
    }
    const vlp::TrackStep st = ekf.update(t, m, true_sigma());
    if (seen == 0) {
      EXPECT_EQ(st.status, vlp::TrackStatus::coasting);
    } else {
      EXPECT_TRUE(st.status == vlp::TrackStatus::ok || st.status == vlp::TrackStatus::degraded ||
                  st.status == vlp::TrackStatus::coasting);
      EXPECT_EQ(st.leds_used + st.leds_gated, seen);
      // Fewer than 3 LEDs is degraded, never ok.
      if (seen <= 2 && st.leds_used > 0) {
        EXPECT_EQ(st.status, vlp::TrackStatus::degraded);
        ++few_led_steps;
      }
    }
    expect_symmetric_pd(ekf.covariance());
    if (k >= 100) {
      err_sum += (ekf.state().head<2>() - truth(t)).norm();
      ++counted;
    }
  }
  const double mean_err = err_sum / counted;
  std::printf("random subsets, %d steps (%d with 1-2 LEDs): mean error %.4f m\n", steps, few_led_steps, mean_err);
  EXPECT_GT(few_led_steps, 1000);
  EXPECT_LT(mean_err, 0.05);
}

TEST(Ekf, IrregularStepsEstimateVelocity) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> dt(0.02, 0.4);
  const Eigen::Vector2d p0{1.0, 1.5}, v{0.6, 0.3};
  vlp::Ekf ekf(map);
  ekf.initialize(fix_at(p0, 0.05), 0.0);
  double t = 0.0;
  while (t < 5.0) {
    t += dt(rng);
    ASSERT_EQ(ekf.update(t, noisy_rss(map, p0 + v * t, true_sigma(), rng), true_sigma()).status,
              vlp::TrackStatus::ok);
  }
  EXPECT_LT((ekf.state().head<2>() - (p0 + v * t)).norm(), 0.02);
  EXPECT_LT((ekf.state().tail<2>() - v).norm(), 0.1);
}

}  // namespace

TEST(Ekf, TurnRotatesTheTiltAndItsCovarianceOnly) {
  vlp::EkfConfig c;
  c.estimate_tilt = true;
  vlp::Ekf ekf(vlp::paper_darkroom(), c);
  vlp::Fix f = fix_at({1.0, 2.0}, 0.1);
  f.tilt = {0.05, -0.02};
  ekf.initialize(f, 0.0);
  vlp::Ekf::State s = ekf.state();
  vlp::Ekf::Covariance P = ekf.covariance();
  P(4, 0) = P(0, 4) = 0.001;  // a tilt-position correlation, to see it turn
  P(5, 5) = 0.02;
  ASSERT_TRUE(ekf.set_estimate(s, P));
  ekf.turn(std::numbers::pi / 2.0);  // from +x towards +y: (tx, ty) -> (-ty, tx)
  EXPECT_NEAR(ekf.tilt().x(), 0.02, 1e-12);
  EXPECT_NEAR(ekf.tilt().y(), 0.05, 1e-12);
  EXPECT_EQ(ekf.state().head<4>(), s.head<4>());
  const vlp::Ekf::Covariance& Q = ekf.covariance();
  EXPECT_TRUE((Q.topLeftCorner<4, 4>().array() == P.topLeftCorner<4, 4>().array()).all());
  EXPECT_NEAR(Q(4, 4), P(5, 5), 1e-15);
  EXPECT_NEAR(Q(5, 5), P(4, 4), 1e-15);
  EXPECT_NEAR(Q(5, 0), 0.001, 1e-15);  // the x-slope's correlation is now the y-slope's
  EXPECT_NEAR(Q(4, 0), 0.0, 1e-15);
  EXPECT_TRUE(Q.isApprox(Q.transpose(), 1e-14));
  // A non-finite turn changes nothing; without tilt states there is nothing to turn.
  const vlp::Ekf::State before = ekf.state();
  ekf.turn(std::nan(""));
  EXPECT_EQ(ekf.state(), before);
  vlp::Ekf level(vlp::paper_darkroom());
  level.initialize(fix_at({1.0, 2.0}, 0.1), 0.0);
  const vlp::Ekf::Covariance P0 = level.covariance();
  level.turn(1.0);
  EXPECT_EQ(level.covariance(), P0);
  EXPECT_EQ(level.state().size(), 4);
}

TEST(Ekf, ObservedTiltIsAppliedAtTheNextUpdateOnly) {
  vlp::EkfConfig c;
  c.estimate_tilt = true;
  vlp::Ekf ekf(vlp::paper_darkroom(), c);
  ekf.initialize(fix_at({1.0, 2.0}, 0.1), 0.0);
  const Eigen::VectorXd unseen = Eigen::VectorXd::Constant(5, std::nan(""));
  ekf.observe_tilt({0.05, -0.03}, 1e-4);
  EXPECT_EQ(ekf.tilt(), Eigen::Vector2d::Zero());  // not before the update
  ekf.update(0.0, unseen);  // no LED: the observation alone
  EXPECT_NEAR(ekf.tilt().x(), 0.05, 1e-6);
  EXPECT_NEAR(ekf.tilt().y(), -0.03, 1e-6);
  EXPECT_NEAR(ekf.covariance()(4, 4), 1e-8, 1e-9);
  EXPECT_NEAR(ekf.x_m(), 1.0, 1e-12);  // no correlation: the position stays
  // Consumed: the next update predicts from the observed tilt and applies nothing more.
  const double observed = ekf.tilt().x();  // 0.05 P / (P + R), P = tilt_sigma^2, R = 1e-8
  EXPECT_NEAR(observed, 0.05 * 0.01 / (0.01 + 1e-8), 1e-12);
  ekf.update(1.0, unseen);
  EXPECT_NEAR(ekf.tilt().x(), observed * std::exp(-1.0 / c.tilt_tau_s), 1e-12);
  // Before initialisation, it sets the start's tilt; refused input is ignored.
  vlp::Ekf fresh(vlp::paper_darkroom(), c);
  fresh.observe_tilt({0.02, 0.01}, 0.005);
  fresh.initialize(fix_at({1.0, 2.0}, 0.1), 0.0);
  EXPECT_NEAR(fresh.tilt().x(), 0.02, 1e-15);
  EXPECT_NEAR(fresh.covariance()(5, 5), 0.005 * 0.005, 1e-15);
  fresh.observe_tilt({std::nan(""), 0.0}, 0.01);
  fresh.observe_tilt({0.1, 0.1}, -1.0);
  fresh.update(0.0, unseen);
  EXPECT_NEAR(fresh.tilt().x(), 0.02, 1e-15);
}

// A tilt estimate far outside its stationary prior means the tilt states bent the model
// to fit (on the blocked field run an undetected blocked LED pulled the tilt to 0.45,
// 24 degrees, and the position 0.7 m off, reported ok). Such an update is degraded; the
// same update with a plausible tilt is ok.
TEST(Ekf, TiltBeyondItsPriorIsNotOk) {
  vlp::EkfConfig c;
  c.estimate_tilt = true;
  const vlp::RoomMap map = vlp::paper_darkroom();
  const Eigen::Vector2d p{2.0, 2.5};
  for (const double slope : {0.1, 0.45}) {
    vlp::Ekf ekf(map, c);
    ekf.initialize(fix_at(p, 0.05), 0.0);
    const Eigen::Vector3d n = vlp::slope_normal(slope, 0.0);
    Eigen::VectorXd z(5);
    for (std::size_t i = 0; i < 5; ++i)
      z[static_cast<Eigen::Index>(i)] =
          vlp::rss(map.leds[i], map.receiver.lambertian_order, {p.x(), p.y(), map.receiver.height_m}, n);
    vlp::TrackStep st;
    for (int k = 0; k < 3; ++k) {
      ekf.observe_tilt({slope, 0.0}, 1e-3);
      st = ekf.update(0.1 * k, z, true_sigma());
    }
    ASSERT_EQ(st.leds_used, 5) << st.message;
    EXPECT_NEAR(ekf.tilt().x(), slope, 0.01);
    EXPECT_LT(ekf.position_sigma_m(), c.max_ok_sigma_m);
    if (slope < 0.3) {
      EXPECT_EQ(st.status, vlp::TrackStatus::ok) << st.message;
    } else {
      EXPECT_EQ(st.status, vlp::TrackStatus::degraded);
      EXPECT_NE(st.message.find("tilt"), std::string::npos) << st.message;
    }
  }
  // The reason, on its own: 3.72 tilt_sigma (chi-square, 2 dof, 1e-3) is the bound.
  EXPECT_EQ(vlp::not_ok_reason(c, 5, 0.05, {0.37, 0.0}), "");
  EXPECT_NE(vlp::not_ok_reason(c, 5, 0.05, {0.3, 0.25}), "");
  EXPECT_EQ(vlp::not_ok_reason(c, 5, 0.05, Eigen::Vector2d::Constant(kNaN)), "");  // not estimated
  EXPECT_NE(vlp::not_ok_reason(c, 2, 0.05, {0.0, 0.0}).find("2 LEDs"), std::string::npos);
  EXPECT_NE(vlp::not_ok_reason(c, 5, 0.2, {0.0, 0.0}).find("max_ok_sigma_m"), std::string::npos);
}

// All lamps read 15 % low (the receiver's amplifier drifted, the lamps dimmed together):
// with the common gain a state, the EKF finds it and keeps the position about as well as
// with the lamps as mapped; with the map's constants taken as exact, the position is
// pulled off.
TEST(Ekf, CommonGainIsEstimatedAndKeepsThePosition) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  const Eigen::Vector2d p{1.0, 1.5};
  const auto run = [&](double factor, bool estimate_gain, double& error, double& gain) {
    std::mt19937_64 rng(11);
    vlp::EkfConfig c;
    c.estimate_gain = estimate_gain;
    vlp::Ekf ekf(map, c);
    ekf.initialize(fix_at(p, 0.05), 0.0);
    error = 0.0;
    for (int k = 1; k <= 200; ++k) {
      const vlp::TrackStep st = ekf.update(0.1 * k, factor * noisy_rss(map, p, true_sigma(), rng), true_sigma());
      ASSERT_GT(st.leds_used, 0) << st.message;
      if (k > 100) error += (Eigen::Vector2d(ekf.x_m(), ekf.y_m()) - p).norm() / 100.0;
    }
    gain = std::exp(ekf.log_gain());
  };
  double with = 0.0, without = 0.0, mapped = 0.0, mapped_fixed = 0.0;
  double g_with = 0.0, g_without = 0.0, g_mapped = 0.0, g_fixed = 0.0;
  run(0.85, true, with, g_with);
  run(0.85, false, without, g_without);
  run(1.0, true, mapped, g_mapped);
  run(1.0, false, mapped_fixed, g_fixed);
  std::printf("mean error, lamps 15 %% dim: gain a state %.4f m (gain %.4f), fixed %.4f m; lamps as mapped: "
              "gain a state %.4f m (gain %.4f), fixed %.4f m\n",
              with, g_with, without, mapped, g_mapped, mapped_fixed);
  EXPECT_NEAR(g_with, 0.85, 0.02);
  EXPECT_NEAR(g_mapped, 1.0, 0.02);
  EXPECT_EQ(g_without, 1.0);
  // With the state the dimming costs nothing: the error is the state's own price.
  EXPECT_LT(std::abs(with - mapped), 0.2 * mapped);
  EXPECT_GT(without, 5.0 * with);
  // The state is the last one, after the tilt's when both are estimated.
  vlp::EkfConfig c;
  c.estimate_gain = true;
  EXPECT_EQ(vlp::Ekf(map, c).dimension(), 5);
  EXPECT_EQ(vlp::Ekf(map, c).gain_index(), 4);
  c.estimate_tilt = true;
  EXPECT_EQ(vlp::Ekf(map, c).dimension(), 7);
  EXPECT_EQ(vlp::Ekf(map, c).gain_index(), 6);
}
