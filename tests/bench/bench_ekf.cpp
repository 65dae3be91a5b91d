// Cost of one EKF step (predict + per-LED gate + joint update) in the paper's room, and
// of one tracker frame (the ALSQ fix, the IMM update and the tracker's checks on it).
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "vlp/ekf.hpp"
#include "vlp/lambertian.hpp"
#include "vlp/map.hpp"
#include "vlp/tracker.hpp"

namespace {

// 1024 noisy RSS vectors along a 1 m/s circle sampled at 10 Hz; `seen` LEDs visible.
std::vector<Eigen::VectorXd> measurements(const vlp::RoomMap& map, const Eigen::VectorXd& sigma,
                                          int seen) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::VectorXd> out;
  for (int k = 0; k < 1024; ++k) {
    const double a = 0.1 * k / 1.5;
    const Eigen::Vector3d r{2.5 + 1.5 * std::cos(a), 2.5 + 1.5 * std::sin(a), map.receiver.height_m};
    Eigen::VectorXd m(5);
    for (Eigen::Index i = 0; i < 5; ++i)
      m[i] = i < seen ? vlp::rss(map.leds[static_cast<std::size_t>(i)], 1.0, r) + sigma[i] * g(rng)
                      : std::nan("");
    out.push_back(m);
  }
  return out;
}

void BM_EkfStep(benchmark::State& state) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  const Eigen::VectorXd sigma = (Eigen::VectorXd(5) << 0.0004, 0.001, 0.0002, 0.002, 0.0006).finished();
  const auto ms = measurements(map, sigma, static_cast<int>(state.range(0)));
  vlp::EkfConfig cfg;
  cfg.accel_noise_mps2 = 2.0;
  vlp::Ekf ekf(map, cfg);
  vlp::Fix fix;
  fix.position_m = {4.0, 2.5, map.receiver.height_m};
  fix.covariance.topLeftCorner<2, 2>() = Eigen::Matrix2d::Identity() * 0.01;
  ekf.initialize(fix, 0.0);
  std::size_t k = 0;
  double t = 0.0;
  for (auto _ : state) {
    t += 0.1;
    benchmark::DoNotOptimize(ekf.update(t, ms[k], sigma));
    k = (k + 1) % ms.size();
    if (k == 0) {  // the sequence starts over at the first point: so does the track
      state.PauseTiming();
      ekf.initialize(fix, t);
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EkfStep)->Arg(5)->Arg(3)->Arg(1)->ArgName("leds");

void BM_TrackerStep(benchmark::State& state) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  const Eigen::VectorXd sigma = (Eigen::VectorXd(5) << 0.0004, 0.001, 0.0002, 0.002, 0.0006).finished();
  const auto ms = measurements(map, sigma, static_cast<int>(state.range(0)));
  vlp::Tracker tracker(map, vlp::TrackerConfig{});
  for (std::size_t i = 0; i < 5; ++i) tracker.set_noise_sigma(i, sigma[static_cast<Eigen::Index>(i)]);
  std::size_t k = 0;
  double t = 0.0;
  for (auto _ : state) {
    t += 0.1;
    benchmark::DoNotOptimize(tracker.step(t, ms[k]));
    k = (k + 1) % ms.size();
    if (k == 0) {
      state.PauseTiming();
      tracker.restart();
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TrackerStep)->Arg(5)->Arg(3)->ArgName("leds");

}  // namespace
