// The claims about the simulation study, checked on fixed seeds.
#include "vlp/eval.hpp"

#include <gtest/gtest.h>

#include "vlp/config_error.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace {

TEST(ErrorStats, MeanRmsAndNearestRankPercentiles) {
  const auto s = vlp::error_stats({0.4, 0.1, 0.3, 0.2, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0}, 2);
  EXPECT_EQ(s.count, 10u);
  EXPECT_EQ(s.failures, 2u);
  EXPECT_NEAR(s.mean_m, 0.55, 1e-12);
  EXPECT_NEAR(s.rms_m, std::sqrt(3.85 / 10.0), 1e-12);
  EXPECT_DOUBLE_EQ(s.p50_m, 0.5);
  EXPECT_DOUBLE_EQ(s.p90_m, 0.9);
  EXPECT_TRUE(std::isnan(vlp::error_stats({}).mean_m));
}

TEST(NoiseMeasurement, AllanRecoversThePerLedWhiteSigma) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::RssNoiseConfig noise;
  noise.led_sigma = {1e-3, 2e-3, 3e-3, 4e-3, 5e-3};
  vlp::RssSimulator sim(map, noise, 7);
  const vlp::Placement p = sim.place({2.0, 3.0});
  vlp::NoiseMeasurementConfig cfg;
  cfg.samples = 4000;
  const Eigen::VectorXd sigma = vlp::measure_noise_allan(sim, p, cfg);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(sigma[i], noise.led_sigma[i], 0.06 * noise.led_sigma[i]) << i;
}

TEST(PaperStudy, DeNoisingLowersTheErrorInEveryScenario) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  std::uint64_t seed = 11;
  for (const auto& sc : vlp::paper_scenarios()) {
    vlp::StaticStudyConfig cfg;
    cfg.noise = sc.noise;
    cfg.baselines = sc.name == "colored";
    const auto st = vlp::run_static_study(map, vlp::grid25(map), cfg, seed++);
    EXPECT_EQ(st.before.count + st.before.failures, 25u * 60u);
    EXPECT_LT(st.after.mean_m, st.before.mean_m) << sc.name;
    EXPECT_LT(st.after.rms_m, st.before.rms_m) << sc.name;
    if (cfg.baselines) {
      // Table VII's filters help too; which of them and Allan comes first varies by seed.
      EXPECT_LT(st.moving_average.mean_m, st.before.mean_m);
      EXPECT_LT(st.wavelet.mean_m, st.before.mean_m);
    }
  }
}

TEST(PaperStudy, WeightedRmseIsWithinTenPercentOfTheCrlbInTheNormalCase) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::StaticStudyConfig cfg;
  cfg.noise = vlp::paper_scenarios().front().noise;
  cfg.trials = 200;
  const auto st = vlp::run_static_study(map, vlp::grid25(map), cfg, 3);
  EXPECT_GT(st.crlb_rmse_m, 0.0);
  EXPECT_LT(st.after.rms_m, 1.10 * st.crlb_rmse_m);
  // Location by location too, so that the corners (where the fix, biased towards the
  // RSS peak of the LED overhead, beats the bound) cannot hide a loss elsewhere.
  EXPECT_LT(st.crlb_ratio_rms, 1.10);
  EXPECT_GT(st.crlb_ratio_rms, 0.80);
}

TEST(RoomsThatAreNotThePapers, WeightedRmseIsWithinTenPercentOfTheCrlb) {
  for (int n_leds : {4, 6, 9, 12, 16}) {
    const auto room = vlp::random_room(n_leds, 100 + static_cast<std::uint64_t>(n_leds));
    vlp::StaticStudyConfig cfg;
    cfg.noise = room.noise;
    cfg.trials = 100;
    const auto st = vlp::run_static_study(room.map, vlp::evaluation_points(room.map, 6), cfg, 5);
    EXPECT_EQ(st.after.failures, 0u) << room.map.name;
    EXPECT_LT(st.after.rms_m, 1.10 * st.crlb_rmse_m) << room.map.name;
    EXPECT_LT(st.crlb_ratio_rms, 1.10) << room.map.name;
  }
}

TEST(PaperStudy, EkfWithAllanNoiseBeatsIdentityOnTheTriangle) {
  vlp::DynamicStudyConfig cfg;
  cfg.noise = vlp::paper_dynamic_noise();
  cfg.runs = 3;
  const auto d = vlp::run_dynamic_study(vlp::paper_darkroom(), vlp::Trajectory::paper_triangle(), cfg, 9);
  EXPECT_GT(d.r_allan.count, 100u);
  EXPECT_LT(d.r_allan.mean_m, d.r_identity.mean_m);
  EXPECT_LT(d.r_allan.mean_m, d.r_equal.mean_m);
}

TEST(TrackPaths, TheTriangleIsThePapersAndEveryPathStaysInsideTheRoomLapAfterLap) {
  const vlp::Trajectory triangle = vlp::Trajectory::paper_triangle();
  EXPECT_DOUBLE_EQ(vlp::track_path_lap_s(vlp::TrackPath::triangle), triangle.duration_s());
  for (const vlp::TrackPath p : {vlp::TrackPath::triangle, vlp::TrackPath::smooth_walk, vlp::TrackPath::stop_and_go}) {
    const double lap = vlp::track_path_lap_s(p);
    double fastest = 0.0;
    for (double t = 0.0; t < lap; t += 0.01) {
      const Eigen::Vector2d x = vlp::track_path_position(p, t);
      if (p == vlp::TrackPath::triangle) EXPECT_LT((x - triangle.at(t)).norm(), 1e-12) << t;
      EXPECT_TRUE((x.array() >= 0.5).all() && (x.array() <= 4.5).all()) << vlp::to_string(p) << " " << t;
      EXPECT_LT((vlp::track_path_position(p, t + 2.0 * lap) - x).norm(), 1e-9) << vlp::to_string(p) << " " << t;
      fastest = std::max(fastest, (vlp::track_path_position(p, t + 0.01) - x).norm() / 0.01);
    }
    EXPECT_LT(fastest, 1.15) << vlp::to_string(p);  // walking speed, 1 m/s on the straights
  }
  // Stop and go: still at each corner for 2 s, then 3 s to the next.
  EXPECT_EQ(vlp::track_path_position(vlp::TrackPath::stop_and_go, 1.5), Eigen::Vector2d(1.0, 1.0));
  EXPECT_EQ(vlp::track_path_position(vlp::TrackPath::stop_and_go, 6.0), Eigen::Vector2d(4.0, 1.0));
  EXPECT_LT((vlp::track_path_position(vlp::TrackPath::stop_and_go, 3.5) - Eigen::Vector2d(2.5, 1.0)).norm(), 1e-12);
}

// Issue 6: the track's mean error at most 0.8 of the fixes' at 10 Hz (the study that
// `vlp eval track` prints), and a gap loses exactly its frames and leaves the track in
// the room, never ok far off.
TEST(TrackStudy, CountsItsFramesLosesAGapsAndTheTrackBeatsTheFixesAtTenHertz) {
  vlp::TrackStudyConfig c;
  c.rate_hz = 10.0;
  c.laps = 2;
  c.seeds = 4;
  const vlp::RoomMap map = vlp::paper_darkroom();
  const std::size_t per_run = static_cast<std::size_t>(std::floor(2.0 * vlp::track_path_lap_s(c.path) * 10.0)) + 1;
  for (const bool allan : {true, false}) {
    c.allan_r = allan;
    c.gap_s = 0.0;
    const vlp::TrackStudy st = vlp::run_track_study(map, c, 11);
    EXPECT_EQ(st.frames, 4 * per_run);
    EXPECT_EQ(st.tracked, st.frames);
    EXPECT_GT(st.fixes_ok, st.frames * 9 / 10);
    EXPECT_EQ(st.outside, 0u);
    EXPECT_EQ(st.ok_far, 0u);
    // Paired over the frames of the ok fixes; the track's mean over all frames is no worse here.
    EXPECT_NEAR(st.ratio, st.track_mean_m / st.fix_mean_m, 0.05);
    EXPECT_LE(st.ratio, 0.8) << (allan ? "allan" : "scaled");
    EXPECT_GT(st.inside_95, 0.8);
    c.gap_s = 3.0;
    const vlp::TrackStudy gap = vlp::run_track_study(map, c, 11);
    EXPECT_EQ(gap.frames, st.frames - 4 * 30);
    EXPECT_EQ(gap.outside, 0u);
    EXPECT_EQ(gap.ok_far, 0u);
    EXPECT_LE(gap.ratio, 1.0) << (allan ? "allan" : "scaled");
  }
}

TEST(TrackStudy, SettingsAreValidatedNamingTheKey) {
  const auto key_of = [](const vlp::TrackStudyConfig& c) {
    try {
      c.validate();
    } catch (const vlp::ConfigError& e) {
      return e.key();
    }
    return std::string();
  };
  EXPECT_EQ(key_of(vlp::TrackStudyConfig{}), "");
  vlp::TrackStudyConfig c;
  c.rate_hz = 0.0;
  EXPECT_EQ(key_of(c), "rate_hz");
  c = {};
  c.rate_hz = std::nan("");
  EXPECT_EQ(key_of(c), "rate_hz");
  c = {};
  c.seeds = 0;
  EXPECT_EQ(key_of(c), "seeds");
  c = {};
  c.laps = 0;
  EXPECT_EQ(key_of(c), "laps");
  c = {};
  c.gap_s = -1.0;
  EXPECT_EQ(key_of(c), "gap_s");
  c = {};
  c.gap_from_s = std::nan("");
  EXPECT_EQ(key_of(c), "gap_from_s");
  c = {};
  c.tracker.lost_after_frames = 0;
  EXPECT_THROW(vlp::run_track_study(vlp::paper_darkroom(), c, 1), vlp::ConfigError);
}

TEST(EvaluationPoints, ReachWithinFiveCentimetresOfTheWalls) {
  const auto pts = vlp::evaluation_points(vlp::paper_darkroom(), 5);
  ASSERT_EQ(pts.size(), 25u);
  EXPECT_DOUBLE_EQ(pts.front().x(), 0.05);
  EXPECT_DOUBLE_EQ(pts.back().y(), 4.95);
}

}  // namespace
