#include "vlp/tracker.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "vlp/alsq.hpp"
#include "vlp/config_error.hpp"
#include "vlp/eval.hpp"
#include "vlp/lambertian.hpp"
#include "vlp/map.hpp"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Unequal per-LED noise of the paper room with unit gains (RSS 0.002 to 0.4).
const Eigen::VectorXd& true_sigma() {
  static const Eigen::VectorXd s = (Eigen::VectorXd(5) << 0.0004, 0.001, 0.0002, 0.002, 0.0006).finished();
  return s;
}

Eigen::VectorXd noisy_rss(const vlp::RoomMap& map, const Eigen::Vector2d& p, std::mt19937_64& rng) {
  Eigen::VectorXd m(static_cast<Eigen::Index>(map.leds.size()));
  std::normal_distribution<double> g(0.0, 1.0);
  for (std::size_t i = 0; i < map.leds.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    m[k] = vlp::rss(map.leds[i], map.receiver.lambertian_order, {p.x(), p.y(), map.receiver.height_m}) +
           true_sigma()[k] * g(rng);
  }
  return m;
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

// Two paths of other kinds than the triangle (vlp/eval.hpp): a smooth walk and stop and go.
Eigen::Vector2d smooth_walk(double t) { return vlp::track_path_position(vlp::TrackPath::smooth_walk, t); }
const double kSmoothWalkLength = vlp::track_path_lap_s(vlp::TrackPath::smooth_walk);
Eigen::Vector2d stop_and_go(double t) { return vlp::track_path_position(vlp::TrackPath::stop_and_go, t); }
const double kStopAndGoLength = vlp::track_path_lap_s(vlp::TrackPath::stop_and_go);

vlp::TrackerConfig paper_config() {
  vlp::TrackerConfig c;
  c.noise.kind = vlp::NoiseModelKind::paper;
  return c;
}

struct RunStats {
  double track_error_m = 0.0;  // mean over frames with a track
  double fix_error_m = 0.0;    // mean over ok fixes
  double worst_ok_m = 0.0;     // largest error of a step reported ok
  int frames = 0, resets = 0, tracked = 0, outside = 0;
};

using PathFn = Eigen::Vector2d (*)(double);

// Walks path (lap_s seconds a lap) laps times at rate_hz; frames in [gap_from_s,
// gap_to_s) are lost.
RunStats run_path(PathFn path, double lap_s, const vlp::TrackerConfig& cfg, double rate_hz, std::uint64_t seed,
                  bool tell_sigma, double gap_from_s = -1.0, double gap_to_s = -1.0, int laps = 1) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::Tracker tracker(map, cfg);
  if (tell_sigma)
    for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
  std::mt19937_64 rng(seed);
  RunStats r;
  int fixes = 0;
  const double dt = 1.0 / rate_hz;
  for (int k = 0; k * dt <= laps * lap_s; ++k) {
    const double t = k * dt;
    if (t >= gap_from_s && t < gap_to_s) continue;
    const Eigen::Vector2d truth = path(std::fmod(t, lap_s));
    const vlp::TrackerOutput out = tracker.step(t, noisy_rss(map, truth, rng));
    ++r.frames;
    if (out.step.status == vlp::TrackStatus::reset) ++r.resets;
    if (out.fix.ok()) {
      r.fix_error_m += (out.fix.position_m.head<2>() - truth).norm();
      ++fixes;
    }
    if (!out.have_track) continue;
    const double e = (out.position_m - truth).norm();
    r.track_error_m += e;
    ++r.tracked;
    if (out.step.status == vlp::TrackStatus::ok) r.worst_ok_m = std::max(r.worst_ok_m, e);
    if ((out.position_m.array() < 0.0).any() || (out.position_m.array() > map.size_m.head<2>().array()).any())
      ++r.outside;
  }
  r.track_error_m /= std::max(r.tracked, 1);
  r.fix_error_m /= std::max(fixes, 1);
  return r;
}

RunStats run_triangle(const vlp::TrackerConfig& cfg, double rate_hz, std::uint64_t seed, bool tell_sigma,
                      double gap_from_s = -1.0, double gap_to_s = -1.0, int laps = 1) {
  return run_path(triangle, kTriangleLength, cfg, rate_hz, seed, tell_sigma, gap_from_s, gap_to_s, laps);
}

TEST(TrackerConfig, DefaultsAreValid) { EXPECT_NO_THROW(vlp::TrackerConfig{}.validate()); }

TEST(TrackerConfig, TrackerSettingsAreValidated) {
  const auto bad = [](auto set) {
    vlp::TrackerConfig c;
    set(c);
    EXPECT_THROW(c.validate(), vlp::ConfigError);
  };
  bad([](vlp::TrackerConfig& c) { c.lost_after_frames = 0; });
  bad([](vlp::TrackerConfig& c) { c.lost_probability = 1.0; });
  bad([](vlp::TrackerConfig& c) { c.bent_tilt_probability = 0.0; });
  bad([](vlp::TrackerConfig& c) { c.bent_tilt_probability = kNaN; });
  bad([](vlp::TrackerConfig& c) { c.shadow_probability = 1.0; });
  bad([](vlp::TrackerConfig& c) { c.shadow_probability = kNaN; });
  bad([](vlp::TrackerConfig& c) { c.shadow_memory_s = -1.0; });
  bad([](vlp::TrackerConfig& c) { c.shadow_memory_s = kNaN; });
  bad([](vlp::TrackerConfig& c) { c.confirm_probability = 0.0; });
  bad([](vlp::TrackerConfig& c) { c.confirm_probability = kNaN; });
}

TEST(TrackerConfig, ImmSettingsAreValidated) {
  const auto bad = [](auto set) {
    vlp::TrackerConfig c;
    set(c.imm);
    EXPECT_THROW(c.validate(), vlp::ConfigError);
  };
  bad([](vlp::ImmConfig& m) { m.quiet_accel_factor = 0.0; });
  bad([](vlp::ImmConfig& m) { m.maneuver_accel_factor = std::numeric_limits<double>::infinity(); });
  bad([](vlp::ImmConfig& m) { m.quiet_sojourn_s = -1.0; });
  bad([](vlp::ImmConfig& m) { m.maneuver_sojourn_s = kNaN; });
  bad([](vlp::ImmConfig& m) { m.initial_maneuver_probability = 1.0; });
}

TEST(Tracker, ImmOfOneModelIsTheEkf) {
  // Disabled, the IMM is the manoeuvre model alone at probability 1: the EKF of Table II.
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::TrackerConfig cfg = paper_config();
  cfg.imm.enabled = false;
  cfg.constrain_to_room = false;
  vlp::Tracker tracker(map, cfg);
  for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
  vlp::Ekf ekf(map, cfg.ekf);
  std::mt19937_64 rng(3);
  for (int k = 0; k < 20; ++k) {
    const Eigen::VectorXd m = noisy_rss(map, triangle(0.1 * k), rng);
    const vlp::TrackerOutput out = tracker.step(0.1 * k, m);
    if (k == 0) {
      ekf.initialize(out.fix, 0.0);
      continue;
    }
    ASSERT_NE(out.step.status, vlp::TrackStatus::reset) << k;
    ekf.update(0.1 * k, m, out.sigma, out.fix.position_m.head<2>());
    ASSERT_EQ(tracker.filter().probabilities().size(), 1u);
    EXPECT_NEAR((out.position_m - Eigen::Vector2d(ekf.x_m(), ekf.y_m())).norm(), 0.0, 1e-12) << k;
  }
}

TEST(Tracker, PerLedSigmaBeatsEqualWeightsOfTheRightScale) {
  // Only the per-LED weighting of Eq. 22 differs: without sigmas the tracker scales
  // C_R I by the fixes' variance factor (Eq. 25), equal weights of the right size.
  double allan = 0.0, equal = 0.0, worst = 0.0;
  const int runs = 20;
  for (int k = 0; k < runs; ++k) {
    const RunStats a = run_triangle(paper_config(), 10.0, 100 + k, true);
    const RunStats e = run_triangle(paper_config(), 10.0, 100 + k, false);
    allan += a.track_error_m / runs;
    equal += e.track_error_m / runs;
    worst = std::max({worst, a.track_error_m, e.track_error_m});
  }
  std::printf("triangle at 10 Hz, %d runs: mean error R=diag(sigma^2) %.4f m, scaled C_R I %.4f m, "
              "worst run %.4f m\n", runs, allan, equal, worst);
  EXPECT_LT(allan, 0.8 * equal);
  EXPECT_LT(worst, 0.1);  // no run follows the mirror image of the track
}

TEST(Tracker, NeverDivergesFromHalfToHundredHertz) {
  // The triangle turns by 90-135 degrees at once at each corner: at low rates a step
  // covers a metre, and a filter that diverges there used to say ok 10 m away.
  for (const double rate : {0.5, 1.0, 2.0, 5.0, 10.0, 100.0}) {
    for (const bool tell : {true, false}) {
      const RunStats r = run_triangle(paper_config(), rate, 7, tell, -1.0, -1.0, rate < 2.0 ? 4 : 1);
      std::printf("%5.1f Hz %-9s: track %.4f m, fix %.4f m, worst ok %.3f m, %d resets in %d frames\n", rate,
                  tell ? "allan R" : "scaled R", r.track_error_m, r.fix_error_m, r.worst_ok_m, r.resets, r.frames);
      EXPECT_EQ(r.outside, 0) << rate;
      EXPECT_EQ(r.tracked, r.frames) << rate;
      EXPECT_LT(r.worst_ok_m, 0.5) << rate;
      // Never much worse than the fixes it starts from, and better where steps are short.
      EXPECT_LT(r.track_error_m, 1.5 * r.fix_error_m) << rate;
      // With Allan R (the paper's EKF) the track beats the fixes where steps are short.
      if (rate >= 10.0 && tell) {
        EXPECT_LT(r.track_error_m, r.fix_error_m) << rate;
      }
    }
  }
}

TEST(Tracker, ImmBeatsTheFixesByAFifthAtTenHertzAndAbove) {
  // Issue 6: the track's mean error at most 0.8 of the per-frame fixes' at 10 Hz and
  // above, and at most theirs at 2 and 5 Hz, on the paper's triangle (90-135 degree
  // corners at 1 m/s) and on two paths of other kinds, with both R settings. Ratio of
  // the seed-averaged mean errors. The single EKF before the IMM (q = 2 m/s^2) measured
  // 0.997 / 0.845 at 10 Hz on the triangle (Allan / scaled R, 20 seeds), 0.83-0.92 on
  // the other paths; the IMM 0.68-0.76 (README, "Track against fix").
  struct Case {
    const char* name;
    PathFn path;
    double lap_s;
  };
  const Case cases[] = {{"triangle", triangle, kTriangleLength},
                        {"smooth walk", smooth_walk, kSmoothWalkLength},
                        {"stop and go", stop_and_go, kStopAndGoLength}};
  for (const Case& c : cases) {
    for (const double rate : {10.0, 50.0}) {
      for (const bool tell : {true, false}) {
        const int seeds = rate > 10.0 ? 8 : 40;
        double track = 0.0, fix = 0.0;
        for (int s = 0; s < seeds; ++s) {
          const RunStats r = run_path(c.path, c.lap_s, paper_config(), rate, 300 + s, tell);
          EXPECT_EQ(r.tracked, r.frames) << c.name;
          track += r.track_error_m;
          fix += r.fix_error_m;
        }
        std::printf("%-12s %4.0f Hz %-8s: track %.4f m, fix %.4f m, ratio %.3f (%d seeds)\n", c.name, rate,
                    tell ? "allan R" : "scaled R", track / seeds, fix / seeds, track / fix, seeds);
        EXPECT_LE(track, 0.8 * fix) << c.name << " " << rate << " Hz " << (tell ? "allan R" : "scaled R");
      }
    }
    // Below 10 Hz: at most the fixes' error (measured 0.92-0.98 at 2 Hz, 0.75-0.86 at 5).
    for (const double rate : {2.0, 5.0}) {
      for (const bool tell : {true, false}) {
        const int seeds = 20;
        double track = 0.0, fix = 0.0;
        for (int s = 0; s < seeds; ++s) {
          const RunStats r = run_path(c.path, c.lap_s, paper_config(), rate, 300 + s, tell, -1.0, -1.0, 4);
          track += r.track_error_m;
          fix += r.fix_error_m;
        }
        std::printf("%-12s %4.0f Hz %-8s: track %.4f m, fix %.4f m, ratio %.3f (%d seeds)\n", c.name, rate,
                    tell ? "allan R" : "scaled R", track / seeds, fix / seeds, track / fix, seeds);
        EXPECT_LE(track, fix) << c.name << " " << rate << " Hz " << (tell ? "allan R" : "scaled R");
      }
    }
  }
}

TEST(Tracker, RecoversAfterGaps) {
  // A receiver whose data stops comes back on its track, never far away and ok.
  for (const double gap : {1.0, 3.0, 7.0, 20.0}) {
    const RunStats r = run_triangle(paper_config(), 10.0, 11, true, 2.0, 2.0 + gap, 3);
    const RunStats clean = run_triangle(paper_config(), 10.0, 11, true, -1.0, -1.0, 3);
    std::printf("gap %4.1f s: track %.4f m (no gap %.4f m), worst ok %.3f m, %d resets\n", gap, r.track_error_m,
                clean.track_error_m, r.worst_ok_m, r.resets);
    EXPECT_EQ(r.outside, 0) << gap;
    EXPECT_LT(r.worst_ok_m, 0.5) << gap;
    EXPECT_LT(r.track_error_m, 1.5 * clean.track_error_m) << gap;
  }
}

TEST(Tracker, LostTrackIsResetFromTheFix) {
  // A track started 2 m off (e.g. a wrong first fix) is noticed and replaced.
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::Tracker tracker(map, paper_config());
  for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
  std::mt19937_64 rng(5);
  const Eigen::Vector2d wrong{1.0, 4.0}, truth{3.5, 1.5};
  tracker.step(0.0, noisy_rss(map, wrong, rng));
  int resets = 0, ok_far = 0;
  double last_error = 0.0;
  for (int k = 1; k <= 20; ++k) {
    const vlp::TrackerOutput out = tracker.step(0.1 * k, noisy_rss(map, truth, rng));
    last_error = (out.position_m - truth).norm();
    if (out.step.status == vlp::TrackStatus::reset) ++resets;
    if (out.step.status == vlp::TrackStatus::ok && last_error > 0.5) ++ok_far;
  }
  EXPECT_GE(resets, 1);
  EXPECT_EQ(ok_far, 0);
  EXPECT_LT(last_error, 0.05);
}

TEST(Tracker, TwoLedsUpdateTheTrackAsDegraded) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::Tracker tracker(map, paper_config());
  for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
  std::mt19937_64 rng(9);
  const Eigen::Vector2d truth{3.0, 2.0};
  for (int k = 0; k < 10; ++k) tracker.step(0.1 * k, noisy_rss(map, truth, rng));
  const double before = tracker.filter().covariance().topLeftCorner<2, 2>().trace();
  Eigen::VectorXd two = noisy_rss(map, truth, rng);
  two[1] = two[3] = two[4] = kNaN;
  vlp::TrackerOutput out;
  for (int k = 10; k < 30; ++k) {
    two = noisy_rss(map, truth, rng);
    two[1] = two[3] = two[4] = kNaN;
    out = tracker.step(0.1 * k, two);
  }
  EXPECT_FALSE(out.fix.ok());  // ALSQ needs three LEDs
  EXPECT_EQ(out.step.status, vlp::TrackStatus::degraded);
  EXPECT_EQ(out.step.leds_used, 2);
  const double e = (out.position_m - truth).norm();
  std::printf("two LEDs for 2 s: error %.4f m, position sigma %.4f m\n", e, out.position_sigma_m);
  EXPECT_LT(e, 3.0 * out.position_sigma_m);
  EXPECT_LT(e, 0.1);
  // Two LEDs fix both directions here: P stays bounded instead of growing as it would coasting.
  const double after = tracker.filter().covariance().topLeftCorner<2, 2>().trace();
  EXPECT_LT(after, 10.0 * before);
}

TEST(Tracker, BlockedLedIsRejectedAndNamed) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::Tracker tracker(map, paper_config());
  for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
  std::mt19937_64 rng(13);
  const Eigen::Vector2d truth{2.0, 3.0};
  int named = 0, frames = 0;
  double worst = 0.0;
  for (int k = 0; k < 40; ++k) {
    Eigen::VectorXd m = noisy_rss(map, truth, rng);
    const bool blocked = k >= 20;
    if (blocked) m[2] *= 0.3;  // LED3, the strongest here, behind a shoulder
    const vlp::TrackerOutput out = tracker.step(0.1 * k, m);
    if (!blocked) continue;
    ++frames;
    if (std::find(out.rejected.begin(), out.rejected.end(), 2u) != out.rejected.end()) ++named;
    // Without the strongest LED the far ones position it less well: the error must be
    // what the track's covariance says, not the blockage's pull.
    worst = std::max(worst, (out.position_m - truth).norm() / out.position_sigma_m);
  }
  EXPECT_EQ(named, frames);
  EXPECT_LT(worst, 4.0);
}

TEST(Tracker, BlockedLedDoesNotPullTheTrackAtOneHertz) {
  // At 1 Hz the prediction spreads over a metre, so the EKF's gate passes a blocked LED
  // that the fix's residual test caught; the track must not use it either.
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::TrackerConfig cfg = paper_config();
  vlp::Tracker tracker(map, cfg);
  for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
  std::mt19937_64 rng(17);
  double track_sum = 0.0, fix_sum = 0.0;
  int blocked = 0;
  for (int k = 0; k <= 4 * static_cast<int>(kTriangleLength); ++k) {
    const double t = k;
    const Eigen::Vector2d truth = triangle(std::fmod(t, kTriangleLength));
    Eigen::VectorXd m = noisy_rss(map, truth, rng);
    const bool block = k % 3 == 2;
    if (block) m[2] *= 0.2;  // LED3, in the middle of the room
    const vlp::TrackerOutput out = tracker.step(t, m);
    if (!block || (!out.fix.ok() && out.fix.status != vlp::FixStatus::outliers_dropped)) continue;
    ASSERT_TRUE(out.have_track);
    track_sum += (out.position_m - truth).norm();
    fix_sum += (out.fix.position_m.head<2>() - truth).norm();
    ++blocked;
  }
  std::printf("1 Hz, LED3 blocked on %d frames: track %.4f m, fix %.4f m mean error\n", blocked,
              track_sum / blocked, fix_sum / blocked);
  ASSERT_GT(blocked, 10);
  EXPECT_LT(track_sum, 1.5 * fix_sum);
}

// One step of a walk of white acceleration of density q^2, discretised exactly.
void white_acceleration_step(Eigen::Vector2d& p, Eigen::Vector2d& v, double q, double dt,
                             std::normal_distribution<double>& g, std::mt19937_64& rng) {
  for (int a = 0; a < 2; ++a) {
    const double w1 = g(rng), w2 = g(rng), s = q * std::sqrt(dt);
    p[a] += v[a] * dt + s * dt * (0.5 * w1 + w2 / std::sqrt(12.0));
    v[a] += s * w1;
  }
}

// The run-averaged position NEES of 50 runs, step by step, against its 95 % band: times
// 50 it is chi-square with 100 degrees of freedom when the covariance is honest
// (quantiles 74.22 and 129.56).
struct NeesBand {
  double mean = 0.0;
  int inside = 0;
};
NeesBand nees_band(const std::vector<double>& nees, int runs) {
  EXPECT_EQ(runs, 50);
  const double lo = 74.22 / runs, hi = 129.56 / runs;
  NeesBand b;
  for (const double x : nees) {
    b.inside += x >= lo && x <= hi;
    b.mean += x / static_cast<double>(nees.size());
  }
  return b;
}

TEST(Tracker, NeesStaysInsideItsChiSquareBand) {
  // Monte Carlo runs of a walk that follows the filter's own motion model (white
  // acceleration of the IMM's quiet model, Table II's Q; the manoeuvre model, 20 times
  // larger, is there too, so the covariance checked is the IMM's combined one; a walk
  // of the manoeuvre model's q reads a mean of 2.37, measured), from the middle of the room
  // with a velocity drawn from the filter's initial velocity sigma. At each step k the
  // run-averaged position NEES times M is chi-square with 2M degrees of freedom when the
  // covariance is honest (Bar-Shalom, Li, Kirubarajan 2001, 5.4.2): its 95 % band must
  // hold it at about 95 % of the steps, and the overall mean must be close to 2. The walk
  // starts between lamps: right under one (2.5, 2.5), where its gradient vanishes, the
  // linearised covariance of the first fixes is optimistic (run-averaged NEES 3-40 over
  // the first five frames, measured), which the tracker's reset then repairs.
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::TrackerConfig cfg = paper_config();
  const double q = 0.1;  // the walk's white acceleration: the IMM's quiet model
  cfg.ekf.accel_noise_mps2 = q / cfg.imm.quiet_accel_factor;
  cfg.ekf.initial_velocity_sigma_mps = 0.2;
  cfg.constrain_to_room = false;
  const int runs = 50, steps = 60;
  const double dt = 0.1;
  std::vector<double> nees(steps, 0.0);
  std::mt19937_64 rng(21);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int run = 0; run < runs; ++run) {
    vlp::Tracker tracker(map, cfg);
    for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
    Eigen::Vector2d p{1.5, 3.5}, v{cfg.ekf.initial_velocity_sigma_mps * g(rng), cfg.ekf.initial_velocity_sigma_mps * g(rng)};
    for (int k = 0; k < steps; ++k) {
      if (k > 0) {
        white_acceleration_step(p, v, q, dt, g, rng);
      }
      const vlp::TrackerOutput out = tracker.step(k * dt, noisy_rss(map, p, rng));
      ASSERT_TRUE(out.have_track) << run << " " << k;
      const Eigen::Vector2d e = out.position_m - p;
      nees[static_cast<std::size_t>(k)] += e.dot(out.covariance.topLeftCorner<2, 2>().ldlt().solve(e)) / runs;
    }
  }
  const NeesBand band = nees_band(nees, runs);
  std::printf("run-averaged position NEES: mean %.3f (2 expected), %d of %d steps inside its 95 %% band\n",
              band.mean, band.inside, steps);
  EXPECT_GE(band.inside, static_cast<int>(0.9 * steps));
  EXPECT_GT(band.mean, 1.7);
  EXPECT_LT(band.mean, 2.3);
}

// A common gain the EKF estimates (estimate_gain) is carried by that state; a map that
// also gives its shared gain error (model_gain_error, as vlp calibrate measures it) must
// not have it counted again in R. Monte Carlo walks as in NeesStaysInsideItsChiSquareBand,
// at 2 Hz for 10 s, with every lamp's light times a common gain that follows the
// filter's own Gauss-Markov model of it: the run-averaged position NEES must stay inside
// its band. Counted twice, R and the covariance were too wide: a mean of 0.59, no step
// inside the band (measured). On the field runs the track was then ok on 106 rows
// instead of 132.
TEST(Tracker, EstimatedGainIsNotInRTwice) {
  vlp::RoomMap map = vlp::paper_darkroom();
  map.receiver.model_gain_error = 0.05;
  vlp::TrackerConfig cfg;
  cfg.ekf.estimate_gain = true;
  cfg.ekf.gain_sigma = map.receiver.model_gain_error;  // one world: the fix's prior of the gain is the state's spread
  const double q = 0.1;  // the IMM's quiet model, as in NeesStaysInsideItsChiSquareBand
  cfg.ekf.accel_noise_mps2 = q / cfg.imm.quiet_accel_factor;
  cfg.ekf.initial_velocity_sigma_mps = 0.1;
  cfg.constrain_to_room = false;
  const int runs = 50, steps = 20;
  const double dt = 0.5;
  const double phi = std::exp(-dt / cfg.ekf.gain_tau_s);
  std::vector<double> nees(steps, 0.0);
  std::mt19937_64 rng(33);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int run = 0; run < runs; ++run) {
    vlp::Tracker tracker(map, cfg);
    for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
    Eigen::Vector2d p{1.5, 3.5}, v{cfg.ekf.initial_velocity_sigma_mps * g(rng), cfg.ekf.initial_velocity_sigma_mps * g(rng)};
    double log_gain = cfg.ekf.gain_sigma * g(rng);
    for (int k = 0; k < steps; ++k) {
      if (k > 0) {
        white_acceleration_step(p, v, q, dt, g, rng);
        log_gain = phi * log_gain + cfg.ekf.gain_sigma * std::sqrt(1.0 - phi * phi) * g(rng);
      }
      const vlp::TrackerOutput out = tracker.step(k * dt, std::exp(log_gain) * noisy_rss(map, p, rng));
      ASSERT_TRUE(out.have_track) << run << " " << k;
      const Eigen::Vector2d e = out.position_m - p;
      nees[static_cast<std::size_t>(k)] += e.dot(out.covariance.topLeftCorner<2, 2>().ldlt().solve(e)) / runs;
    }
  }
  const NeesBand band = nees_band(nees, runs);
  std::printf("gain a state, the map's gain error 5 %%: run-averaged position NEES mean %.3f (2 expected), "
              "%d of %d steps inside its 95 %% band\n", band.mean, band.inside, steps);
  EXPECT_GE(band.inside, static_cast<int>(0.9 * steps));
  EXPECT_GT(band.mean, 1.7);
  EXPECT_LT(band.mean, 2.3);
}

}  // namespace

// A receiver tilted 0.1 (about 6 degrees) to the right of a cart that drives the stop
// and go square: the tilt is fixed to the cart and turns 90 degrees at every corner.
// Told the cart's turns (a gyro), the tracker turns its tilt estimate with them instead
// of learning each side's tilt anew.
TEST(Tracker, TiltTurnsWithTheCarrierWhenToldItsTurns) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  const Eigen::Vector2d cart_tilt(0.0, -0.1);
  const auto heading = [](double t) {  // side k of the square from t = 5k s (2 s still, 3 s moving)
    const int side = std::min(3, static_cast<int>(std::fmod(t, kStopAndGoLength) / 5.0));
    return side * std::numbers::pi / 2.0;
  };
  vlp::TrackerConfig cfg;
  cfg.ekf.estimate_tilt = true;
  const auto run = [&](bool told, std::uint64_t seed, double& tilt_error, double& position_error) {
    vlp::Tracker tracker(map, cfg);
    for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0);
    tilt_error = position_error = 0.0;
    int n = 0;
    double last = heading(0.0);
    for (int k = 0; k * 0.1 <= 3.0 * kStopAndGoLength; ++k) {
      const double t = k * 0.1;
      const Eigen::Vector2d p = stop_and_go(std::fmod(t, kStopAndGoLength));
      const double h = heading(t);
      const Eigen::Vector2d w = Eigen::Rotation2Dd(h).toRotationMatrix() * cart_tilt;
      const Eigen::Vector3d normal = vlp::slope_normal(w.x(), w.y());
      Eigen::VectorXd rss(5);
      for (std::size_t i = 0; i < 5; ++i)
        rss[static_cast<Eigen::Index>(i)] =
            vlp::rss(map.leds[i], map.receiver.lambertian_order, {p.x(), p.y(), map.receiver.height_m}, normal) +
            true_sigma()[static_cast<Eigen::Index>(i)] * g(rng);
      if (told) tracker.turn(std::remainder(h - last, 2.0 * std::numbers::pi));
      last = h;
      const vlp::TrackerOutput out = tracker.step(t, rss);
      if (!out.have_track || t < kStopAndGoLength) continue;  // judged after the first lap
      tilt_error += (out.tilt - w).norm();
      position_error += (out.position_m - p).norm();
      ++n;
    }
    tilt_error /= n;
    position_error /= n;
  };
  double sums[4] = {0.0, 0.0, 0.0, 0.0};
  for (std::uint64_t seed = 11; seed < 16; ++seed) {
    double tilt_told, pos_told, tilt_not, pos_not;
    run(true, seed, tilt_told, pos_told);
    run(false, seed, tilt_not, pos_not);
    std::printf("seed %llu: told the turns: tilt error %.4f, position %.4f m; not told: %.4f, %.4f m\n",
                static_cast<unsigned long long>(seed), tilt_told, pos_told, tilt_not, pos_not);
    EXPECT_LT(tilt_told, tilt_not) << "seed " << seed;
    EXPECT_LT(pos_told, pos_not) << "seed " << seed;
    sums[0] += tilt_told, sums[1] += tilt_not, sums[2] += pos_told, sums[3] += pos_not;
  }
  // Over the seeds: 0.83 and 0.85 of the errors when not told.
  EXPECT_LT(sums[0], 0.9 * sums[1]);
  EXPECT_LT(sums[2], 0.9 * sums[3]);
}

// A lamp dimmed to 70 % (a hand in the beam, not a wall) on every third frame at 1 Hz:
// often the fix's residual test fails but leaving out the dimmed LED or another passes
// it, so the fix cannot tell which is off (Fix::suspects) and drops the one that fits
// best. The track's prediction tells: of those frames, the tracker rejects the dimmed
// LED on more of them than the fix drops it (82 against 75 of 95 when written).
TEST(Tracker, TrackTellsWhichSuspectIsDimmed) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  int ambiguous = 0, fix_right = 0, track_right = 0;
  for (const std::size_t led : {1u, 4u}) {  // LED2 and LED5, off the room's middle
    for (std::uint64_t seed = 1; seed <= 6; ++seed) {
      vlp::Tracker tracker(map, paper_config());
      for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
      std::mt19937_64 rng(seed);
      for (int k = 0; k <= 4 * static_cast<int>(kTriangleLength); ++k) {
        const double t = k;
        const Eigen::Vector2d truth = triangle(std::fmod(t, kTriangleLength));
        Eigen::VectorXd m = noisy_rss(map, truth, rng);
        const bool dim = k % 3 == 2;
        if (dim) m[static_cast<Eigen::Index>(led)] *= 0.7;
        const vlp::TrackerOutput out = tracker.step(t, m);
        if (out.fix.suspects.empty()) continue;
        ASSERT_EQ(out.fix.dropped.size(), 1u) << out.fix.message;
        EXPECT_NE(std::find(out.fix.suspects.begin(), out.fix.suspects.end(), out.fix.dropped[0]),
                  out.fix.suspects.end());
        if (!dim) continue;
        ++ambiguous;
        EXPECT_NE(std::find(out.fix.suspects.begin(), out.fix.suspects.end(), led), out.fix.suspects.end())
            << "the dimmed LED is a suspect: " << out.fix.message;
        fix_right += out.fix.dropped[0] == led;
        track_right += out.rejected == std::vector<std::size_t>{led};
      }
    }
  }
  std::printf("dimmed LED among the fix's suspects on %d frames: the fix dropped it on %d, the tracker on %d\n",
              ambiguous, fix_right, track_right);
  ASSERT_GE(ambiguous, 40);
  EXPECT_GT(track_right, fix_right);  // before the track was asked, the two were the same
}

// The tracker's IMM judges its combined estimate the same way as one EKF: a tilt far
// beyond its prior is not ok (Ekf.TiltBeyondItsPriorIsNotOk), a plausible one is.
TEST(Tracker, TiltBeyondItsPriorIsNotOk) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::TrackerConfig cfg;
  // The fixes estimate the tilt too, under a prior wide enough for 0.45 (else they drop
  // LEDs the tilt dims).
  cfg.ekf.estimate_tilt = cfg.alsq.estimate_tilt = true;
  cfg.alsq.tilt_prior_sigma = 0.5;
  const Eigen::Vector2d p{2.0, 2.5};
  for (const double slope : {0.1, 0.45}) {
    vlp::Tracker tracker(map, cfg);
    for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
    const Eigen::Vector3d n = vlp::slope_normal(slope, 0.0);
    Eigen::VectorXd rss(5);
    for (std::size_t i = 0; i < 5; ++i)
      rss[static_cast<Eigen::Index>(i)] =
          vlp::rss(map.leds[i], map.receiver.lambertian_order, {p.x(), p.y(), map.receiver.height_m}, n);
    vlp::TrackerOutput out;
    for (int k = 0; k < 5; ++k) {
      tracker.observe_tilt({slope, 0.0}, 1e-3);
      out = tracker.step(0.1 * k, rss);
    }
    ASSERT_TRUE(out.have_track);
    EXPECT_NEAR(out.tilt.x(), slope, 0.02);
    EXPECT_LT(out.position_sigma_m, cfg.ekf.max_ok_sigma_m);
    if (slope < 0.3) {
      EXPECT_EQ(out.step.status, vlp::TrackStatus::ok) << out.step.message;
    } else {
      EXPECT_EQ(out.step.status, vlp::TrackStatus::degraded) << out.step.message;
      EXPECT_NE(out.step.message.find("tilt"), std::string::npos) << out.step.message;
    }
  }
}

// The lamps all dim and brighten together by 10 % over a minute (a supply, the
// receiver's amplifier) while a receiver walks: with the common gain a state the track
// follows the gain and beats the track that takes the map's constants as exact. The
// state has a price where the lamps read as mapped (printed; when written, 0.022 against
// 0.012 m), which is why it is a choice (vlp track --gain, vlp-track gain).
TEST(Tracker, CommonGainDriftIsTracked) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  const auto run = [&](bool drift, bool estimate_gain, double& gain_error) {
    vlp::TrackerConfig cfg;
    cfg.ekf.estimate_gain = estimate_gain;
    vlp::Tracker tracker(map, cfg);
    for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
    std::mt19937_64 rng(21);
    double error = 0.0;
    int n = 0;
    gain_error = 0.0;
    for (int k = 0; k * 0.5 <= 180.0; ++k) {
      const double t = 0.5 * k;
      const double g = drift ? 1.0 + 0.1 * std::sin(2.0 * std::numbers::pi * t / 60.0) : 1.0;
      const Eigen::Vector2d p = smooth_walk(t);
      const vlp::TrackerOutput out = tracker.step(t, g * noisy_rss(map, p, rng));
      if (t < 20.0 || !out.have_track) continue;
      error += (out.position_m - p).norm();
      if (estimate_gain) gain_error = std::max(gain_error, std::abs(out.gain / g - 1.0));
      ++n;
    }
    return error / n;
  };
  double ge = 0.0, unused = 0.0;
  const double drift_state = run(true, true, ge), drift_fixed = run(true, false, unused);
  const double still_state = run(false, true, unused), still_fixed = run(false, false, unused);
  std::printf("mean error, lamps drifting 10 %%: gain a state %.4f m (worst gain error %.3f), fixed %.4f m; "
              "lamps as mapped: gain a state %.4f m, fixed %.4f m\n",
              drift_state, ge, drift_fixed, still_state, still_fixed);
  EXPECT_LT(ge, 0.05);  // within half the drift's amplitude, all the way
  EXPECT_LT(drift_state, drift_fixed);
}

// Kept inside the walls means inside them: the IMM's combined position, a mixture of its
// models' positions on the wall, once came out 1e-15 m beyond it (the field run's
// blocked stretch with --accel, counted outside the room).
TEST(Imm, ConstrainedPositionIsInsideTheWallsExactly) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int outside = 0, moved = 0;
  for (int trial = 0; trial < 300; ++trial) {
    vlp::Imm imm(map, vlp::walking_ekf());
    const double wall = 4.0 + u(rng);  // the box's x wall, below the receiver's true x
    vlp::Fix f;
    f.position_m << wall - 0.1, 1.0 + 3.0 * u(rng), map.receiver.height_m;
    f.covariance.topLeftCorner<2, 2>() = Eigen::Matrix2d::Identity() * 0.09;
    f.status = vlp::FixStatus::ok;
    imm.initialize(f, 0.0);
    imm.update(0.5, noisy_rss(map, {wall + 0.3, f.position_m.y()}, rng), true_sigma());
    if (!imm.constrain_position({0.0, 0.0}, {wall, 5.0})) continue;
    ++moved;
    outside += imm.x_m() > wall || imm.x_m() < 0.0;
  }
  std::printf("%d of 300 constrained, %d of them outside the walls\n", moved, outside);
  ASSERT_GT(moved, 100);
  EXPECT_EQ(outside, 0);
}

// The model error the LEDs share (the map's model_gain_error, model_tilt_error) is in
// the EKF's R of every frame: at the fix, and at the track where the fix has no position
// (two LEDs), where the blocked field run left it out before.
TEST(Tracker, SharedModelErrorIsInTheEkfsRWithOrWithoutAFix) {
  vlp::RoomMap map = vlp::paper_darkroom();
  for (auto& led : map.leds) led.model_error = 0.01;
  map.receiver.model_gain_error = 0.05;
  map.receiver.model_tilt_error = 0.03;
  vlp::Tracker tracker(map, vlp::TrackerConfig{});
  std::mt19937_64 rng(21);
  const Eigen::Vector2d truth{3.0, 2.0};
  const auto own = [&](const Eigen::VectorXd& rss, Eigen::Index i) { return 0.01 * rss[i]; };
  vlp::TrackerOutput out;
  for (int k = 0; k < 10; ++k) out = tracker.step(0.1 * k, noisy_rss(map, truth, rng));
  ASSERT_TRUE(out.fix.ok()) << out.fix.message;
  Eigen::VectorXd rss = noisy_rss(map, truth, rng);
  out = tracker.step(1.0, rss);
  for (Eigen::Index i = 0; i < 5; ++i) EXPECT_GT(out.sigma[i], 4.0 * own(rss, i)) << i;  // 5 % of the gain alone
  rss[1] = rss[3] = rss[4] = kNaN;
  out = tracker.step(1.1, rss);
  ASSERT_FALSE(out.fix.has_position());
  ASSERT_EQ(out.step.leds_used, 2);
  for (const Eigen::Index i : {0, 2}) EXPECT_GT(out.sigma[i], 4.0 * own(rss, i)) << i;
}

// Issue 6: on a map whose constants are off, the first fixes can converge near the
// truth yet fail the residual test (inconsistent: no position to start the track from).
// The track then starts from the whole room; its first update must start from where that
// fix converged too, not from the room's centre alone, whose basin of the misfit may lie
// metres off. Such a start is never ok; nor is it far from the truth more often than the
// fix (before: 14 of 33 more than 0.5 m off, against the fixes' 10; now 6).
TEST(Tracker, FirstTrackStartsWhereAnInconsistentFixConverged) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  int tried = 0, track_far = 0, fix_far = 0;
  std::mt19937_64 rng(29);
  std::uniform_real_distribution<double> u(0.3, 4.7);
  for (int trial = 0; trial < 40; ++trial) {
    const Eigen::Vector2d truth{u(rng), u(rng)};
    Eigen::VectorXd m = noisy_rss(map, truth, rng);
    m[0] *= 1.4;  // two lamps brighter than mapped: readings above the model are not dropped
    m[3] *= 1.3;
    vlp::Tracker tracker(map, paper_config());
    for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
    const vlp::TrackerOutput out = tracker.step(0.0, m);
    if (out.fix.status != vlp::FixStatus::inconsistent || !out.fix.position_m.allFinite()) continue;
    ++tried;
    ASSERT_TRUE(out.have_track);
    EXPECT_NE(out.step.status, vlp::TrackStatus::ok);
    track_far += (out.position_m - truth).norm() > 0.5;
    fix_far += (out.fix.position_m.head<2>() - truth).norm() > 0.5;
  }
  std::printf("%d inconsistent first fixes, %d of them more than 0.5 m off; the track's start %d\n", tried, fix_far,
              track_far);
  EXPECT_GE(tried, 10);
  EXPECT_LE(track_far, fix_far);
}

// Three of the five lamps shadowed at once: the fix finds the readings fit no position
// (inconsistent, outside_room) and the gate, at a 1 s step, lets some of the shadowed
// ones into the update. Such an update is degraded, never ok. On the blocked field run
// (rows 58-59) the track then moved 1.4 m and said ok. Nor is an update ok whose fix
// stands on the guess of a shadowed frame: an ambiguous fix the track did not weigh, or
// one that dropped two lamps and kept three (one degree of freedom). With three lamps
// shadowed, the track was ok 1.5 m off on 5 of 240 such frames; with two, on 3 more
// through an ambiguous fix. Nor, with two shadowed, an update whose fix dropped an
// unshadowed lamp the track reads as predicted and tilted to fit the shadowed ones
// (ok 1.8 m off on 5 of 240 frames, each a track estimating its tilt).
TEST(Tracker, UpdateOnAFrameWhoseFixFitsNowhereIsNotOk) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  for (const int lamps : {3, 2}) {
    int fits_nowhere = 0, ok = 0, ok_far = 0;
    int shadowed = 0, shadowed_ok_far = 0, guessed_ok_far = 0;
    for (std::uint64_t seed = 1; seed <= 12; ++seed) {
      vlp::TrackerConfig cfg;
      cfg.ekf.estimate_tilt = seed % 2 == 0;
      vlp::Tracker tracker(map, cfg);
      for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
      std::mt19937_64 rng(seed);
      for (int k = 0; k <= 4 * static_cast<int>(kSmoothWalkLength); ++k) {
        const double t = k;
        const Eigen::Vector2d truth = smooth_walk(std::fmod(t, kSmoothWalkLength));
        Eigen::VectorXd m = noisy_rss(map, truth, rng);
        if (k % 4 == 3)  // lamps of consecutive index, shadowed to a fifth and less
          for (int j = 0; j < lamps; ++j) m[(k / 4 + j) % 5] *= 0.2 - 0.05 * j;
        const vlp::TrackerOutput out = tracker.step(t, m);
        const bool far_ok = out.step.status == vlp::TrackStatus::ok && (out.position_m - truth).norm() > 0.5;
        if (k % 4 == 3) {
          ++shadowed;
          shadowed_ok_far += far_ok;
          guessed_ok_far += far_ok && (out.fix.status == vlp::FixStatus::ambiguous || out.fix.dropped.size() >= 2);
        }
        if (!out.fix.fits_nowhere()) continue;
        ++fits_nowhere;
        if (out.step.status != vlp::TrackStatus::ok) continue;
        ++ok;
        ok_far += (out.position_m - truth).norm() > 0.5;
      }
    }
    std::printf("%d lamps shadowed: %d frames whose fix fits nowhere, the track ok on %d, %d of them more than "
                "0.5 m off; %d shadowed frames, %d ok more than 0.5 m off, %d of them on a guessing fix\n",
                lamps, fits_nowhere, ok, ok_far, shadowed, shadowed_ok_far, guessed_ok_far);
    EXPECT_EQ(ok, 0) << lamps;
    EXPECT_EQ(guessed_ok_far, 0) << lamps;
    EXPECT_EQ(shadowed_ok_far, 0) << lamps;
    if (lamps == 3) ASSERT_GE(fits_nowhere, 20);
  }
}

namespace {

// The tracker of the shadow walks below: the tilt estimated, the true Allan sigmas.
vlp::Tracker shadow_walk_tracker(const vlp::RoomMap& map,
                                 double shadow_memory_s = vlp::TrackerConfig{}.shadow_memory_s) {
  vlp::TrackerConfig cfg;
  cfg.ekf.estimate_tilt = true;
  cfg.shadow_memory_s = shadow_memory_s;
  vlp::Tracker tracker(map, cfg);
  for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
  return tracker;
}

// A partial shadow: the first `lamps` of lamp read at 10-50 % of their light.
void shadow_lamps(Eigen::VectorXd& m, const std::array<int, 5>& lamp, int lamps, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int j = 0; j < lamps; ++j) m[lamp[static_cast<std::size_t>(j)]] *= 0.1 + 0.4 * u(rng);
}

// Frames of a shadow walk: those shadowed and the rest, and where the track or the fix
// said ok more than 0.5 m off.
struct ShadowTally {
  int shadowed = 0, track_far = 0, fix_far = 0, after_far = 0, clear = 0, clear_ok = 0;
  void add(bool shadow, const vlp::TrackerOutput& out, const Eigen::Vector2d& truth) {
    const bool far_ok = out.step.status == vlp::TrackStatus::ok && (out.position_m - truth).norm() > 0.5;
    if (!shadow) {
      ++clear;
      clear_ok += out.step.status == vlp::TrackStatus::ok;
      after_far += far_ok;
      return;
    }
    ++shadowed;
    track_far += far_ok;
    fix_far += out.fix.ok() && (out.fix.position_m.head<2>() - truth).norm() > 0.5;
  }
};

}  // namespace

// Partial shadows at random: 1-3 of the five lamps read at 10-50 % of their light every
// 3rd-6th second of a 1 Hz walk, the tilt estimated (60 walks of 80 s). A fix of five
// LEDs whose tilt is free fits one or two dimmed lamps at a position 0.7-1.8 m away, and
// the 1 s prediction cannot rule it out; the update that follows it is degraded when
// reading one or two of its LEDs as shadowed fits the rest outside its ellipse, and the
// position's sigma over both hypotheses, at their posterior probabilities, exceeds
// max_ok_sigma_m (TrackerConfig::shadow_probability). Before that test the track was ok
// more than 0.5 m off on 13 / 77 / 158 of the 1155 frames with 1 / 2 / 3 lamps shadowed;
// now 1 / 10 / 36, and 1 / 9 / 32 with the confirmation of the test below (the same
// since the fixes weigh shadows, AlsqConfig::shadow_probability; 1 / 7 / 32 with the
// memory of shadows, TrackerConfig::shadow_memory_s). Their price:
// of the walks without shadows the track is ok on 89.4 % and 89.3 % of the frames
// instead of 90.1 %, and none of them is ok that far off, either way.
TEST(Tracker, RandomPartialShadowsOnAWalk) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  for (const int lamps : {0, 1, 2, 3}) {
    ShadowTally n;
    for (std::uint64_t seed = 100; seed < 160; ++seed) {
      vlp::Tracker tracker = shadow_walk_tracker(map);
      std::mt19937_64 rng(seed);
      const int period = 3 + static_cast<int>(seed % 4);
      for (int k = 0; k <= 80; ++k) {
        const double t = k;
        const Eigen::Vector2d truth = smooth_walk(std::fmod(t + static_cast<double>(seed), kSmoothWalkLength));
        Eigen::VectorXd m = noisy_rss(map, truth, rng);
        const bool shadow = lamps > 0 && k % period == 2;
        if (shadow) {
          std::array<int, 5> lamp{0, 1, 2, 3, 4};
          std::shuffle(lamp.begin(), lamp.end(), rng);
          shadow_lamps(m, lamp, lamps, rng);
        }
        n.add(shadow, tracker.step(t, m), truth);
      }
    }
    std::printf("%d lamps shadowed: %d shadowed frames, the track ok > 0.5 m off on %d, the fix on %d; "
                "%d frames without a shadow ok that far off, %d of %d ok\n",
                lamps, n.shadowed, n.track_far, n.fix_far, n.after_far, n.clear_ok, n.clear);
    if (lamps == 0) {
      EXPECT_EQ(n.after_far, 0);
      EXPECT_GT(n.clear_ok, 0.85 * n.clear);
    } else {
      EXPECT_LT(n.track_far, n.fix_far) << lamps;
      if (lamps <= 2) EXPECT_LE(n.track_far, 0.01 * n.shadowed) << lamps;
    }
  }
}

// The same at 10 Hz with each shadow lasting its second: the same lamps stay dimmed
// for ten frames, each at a new depth. Over those frames the readings pull the track
// and its tilt off a step at a time, and each step, judged against a state already
// moved, passes the tests or fails them in turn. With two lamps shadowed the track was
// ok more than 0.5 m off on 224 of these 3760 shadowed frames (6.0 %), and on 10 frames
// after the shadows. A track degraded for what may be wrong now stays degraded until a
// clean fix agrees with it (TrackerConfig::confirm_probability): 83 (2.2 %) and 1; and
// 63 and 1 since the fixes weigh shadows (an ambiguous fix confirms no track). Once the
// shadow had held two LEDs out for a few frames the track's spread let them through the
// gate, and the update jumped to where a tilt fits them. A shadow now lasts in the
// track's memory (TrackerConfig::shadow_memory_s): an LED that read low a moment ago is
// held out while it reads as shadowed, and the track is ok that far off on 2 frames
// and on none after the shadows (the run without the memory is the one before).
TEST(Tracker, ShadowsLastingASecondAtTenHertz) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  const double memory_s = vlp::TrackerConfig{}.shadow_memory_s;
  ASSERT_GT(memory_s, 0.0);
  int far_without_memory = -1;
  for (const auto& [lamps, memory] : {std::pair{0, memory_s}, std::pair{2, 0.0}, std::pair{2, memory_s}}) {
    ShadowTally n;
    int unconfirmed = 0;
    for (std::uint64_t seed = 100; seed < 120; ++seed) {
      vlp::Tracker tracker = shadow_walk_tracker(map, memory);
      std::mt19937_64 rng(seed);
      const int period = 3 + static_cast<int>(seed % 4);
      std::array<int, 5> lamp{0, 1, 2, 3, 4};
      for (int k = 0; k <= 800; ++k) {
        const double t = 0.1 * k;
        const int second = k / 10;
        const Eigen::Vector2d truth = smooth_walk(std::fmod(t + static_cast<double>(seed), kSmoothWalkLength));
        Eigen::VectorXd m = noisy_rss(map, truth, rng);
        const bool shadow = lamps > 0 && second % period == 2;
        if (shadow) {
          if (k % 10 == 0) std::shuffle(lamp.begin(), lamp.end(), rng);
          shadow_lamps(m, lamp, lamps, rng);
        }
        const vlp::TrackerOutput out = tracker.step(t, m);
        unconfirmed += out.step.message.rfind("not confirmed by a fix since: ", 0) == 0;
        n.add(shadow, out, truth);
      }
    }
    std::printf("%d lamps shadowed, shadow memory %.1f s: %d shadowed frames, the track ok > 0.5 m off on %d; %d "
                "frames without a shadow ok that far off, %d of %d ok; %d updates not confirmed\n",
                lamps, memory, n.shadowed, n.track_far, n.after_far, n.clear_ok, n.clear, unconfirmed);
    EXPECT_LE(n.after_far, 0.0005 * n.clear) << lamps;
    if (lamps == 0) {
      EXPECT_GT(n.clear_ok, 0.99 * n.clear);
    } else if (memory == 0.0) {
      far_without_memory = n.track_far;
    } else {
      EXPECT_GT(unconfirmed, 0);
      EXPECT_LE(n.track_far, 0.002 * n.shadowed);
      EXPECT_LE(n.track_far, far_without_memory / 10);
      EXPECT_GT(n.clear_ok, 0.95 * n.clear);
    }
  }
}

// A held LED comes back: the nearest lamp of five read at a fifth of its light for two
// seconds of a 10 Hz walk is rejected on nearly every shadowed frame, and once its light
// is back it updates the track again within half a second. The memory of its shadow
// (TrackerConfig::shadow_memory_s) is not renewed by holding it, or a reading as
// modelled, never ten times likelier than a shadowed one at the prediction's spread,
// would keep it out for good. (Without the memory the gate alone rejects it: this
// guards the memory, it did not fail before it.)
TEST(Tracker, HeldLedComesBackWhenItsShadowEnds) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  int shadowed = 0, rejected_in_shadow = 0, later = 0, rejected_later = 0, ok_later = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    vlp::Tracker tracker = shadow_walk_tracker(map);
    std::mt19937_64 rng(seed);
    // The lamp brightest where the shadow starts: a dim far lamp's shadow can hide in its noise.
    const Eigen::Vector2d start = smooth_walk(std::fmod(10.0 + static_cast<double>(seed), kSmoothWalkLength));
    Eigen::Index led = 0;
    Eigen::VectorXd light(5);
    for (std::size_t i = 0; i < 5; ++i)
      light[static_cast<Eigen::Index>(i)] =
          vlp::rss(map.leds[i], map.receiver.lambertian_order, {start.x(), start.y(), map.receiver.height_m});
    light.maxCoeff(&led);
    for (int k = 0; k <= 300; ++k) {
      const double t = 0.1 * k;
      const Eigen::Vector2d truth = smooth_walk(std::fmod(t + static_cast<double>(seed), kSmoothWalkLength));
      Eigen::VectorXd m = noisy_rss(map, truth, rng);
      const bool shadow = k >= 100 && k < 120;
      if (shadow) m[led] *= 0.2;
      const vlp::TrackerOutput out = tracker.step(t, m);
      const bool rejected =
          std::find(out.rejected.begin(), out.rejected.end(), static_cast<std::size_t>(led)) != out.rejected.end();
      if (shadow) {
        ++shadowed;
        rejected_in_shadow += rejected;
      } else if (k >= 125) {
        ++later;
        rejected_later += rejected;
        ok_later += out.step.status == vlp::TrackStatus::ok;
      }
    }
  }
  std::printf("shadowed LED rejected on %d of %d shadowed frames; from half a second after, on %d of %d frames "
              "(track ok on %d)\n",
              rejected_in_shadow, shadowed, rejected_later, later, ok_later);
  EXPECT_GE(rejected_in_shadow, 0.95 * shadowed);
  EXPECT_LE(rejected_later, 0.01 * later);
  EXPECT_GT(ok_later, 0.95 * later);
}

// A map that says how far its receiver normal is trusted (model_tilt_error, as vlp
// calibrate writes it) has the tilt estimated under that prior, as its fixes do, though
// the tracker was not asked to (tilt from the map). A receiver tilted by (0.1, -0.05):
// the track leans its tilt that way and beats the one on the map that says nothing of
// it (0.057 against 0.140 m); on the field runs, vlp track at its defaults on a
// calibrated map went 0.156 / 0.176 / 0.108 m -> 0.092 / 0.117 / 0.081 m.
TEST(Tracker, MapsTiltErrorIsEstimated) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  const Eigen::Vector2d slopes(0.1, -0.05);
  const Eigen::Vector3d tilted = vlp::slope_normal(slopes.x(), slopes.y());
  const vlp::TrackerConfig asked;  // the tilt from the map
  EXPECT_FALSE(vlp::tracker_config_for(map, asked).ekf.estimate_tilt);
  vlp::RoomMap trusted = map;
  trusted.receiver.model_tilt_error = 0.1;
  const vlp::TrackerConfig run = vlp::tracker_config_for(trusted, asked);
  EXPECT_TRUE(run.ekf.estimate_tilt);
  EXPECT_EQ(run.ekf.tilt_sigma, 0.1);
  vlp::TrackerConfig paper = asked;
  paper.noise.kind = vlp::NoiseModelKind::paper;  // the paper's R knows no model error
  EXPECT_FALSE(vlp::tracker_config_for(trusted, paper).ekf.estimate_tilt);

  double error[2] = {0.0, 0.0};
  Eigen::Vector2d last_tilt = Eigen::Vector2d::Zero();
  int n = 0;
  for (int m = 0; m < 2; ++m) {
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      vlp::Tracker tracker(m == 0 ? map : trusted, asked);
      EXPECT_EQ(tracker.config().ekf.estimate_tilt, m == 1);
      for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, true_sigma()[static_cast<Eigen::Index>(i)]);
      std::mt19937_64 rng(seed);
      std::normal_distribution<double> g(0.0, 1.0);
      for (int k = 0; k < 80; ++k) {
        const double t = 0.5 * k;
        const Eigen::Vector2d truth = smooth_walk(std::fmod(t, kSmoothWalkLength));
        Eigen::VectorXd rss(5);
        for (std::size_t i = 0; i < 5; ++i)
          rss[static_cast<Eigen::Index>(i)] =
              vlp::rss(map.leds[i], map.receiver.lambertian_order, {truth.x(), truth.y(), map.receiver.height_m},
                       tilted) + true_sigma()[static_cast<Eigen::Index>(i)] * g(rng);
        const vlp::TrackerOutput out = tracker.step(t, rss);
        ASSERT_TRUE(out.have_track);
        error[m] += (out.position_m - truth).norm();
        if (m == 1) last_tilt = out.tilt;
        n += m == 0;
      }
      // The tilt's Gauss-Markov prior (tau 5 s) holds it towards level: half way, here.
      if (m == 1) EXPECT_LT((last_tilt - slopes).norm(), 0.7 * slopes.norm()) << seed << ": " << last_tilt.transpose();
    }
  }
  std::printf("mean error on a receiver tilted by (0.1, -0.05): %.4f m without the map's tilt error, %.4f m with\n",
              error[0] / n, error[1] / n);
  EXPECT_LT(error[1], 0.5 * error[0]);
}

