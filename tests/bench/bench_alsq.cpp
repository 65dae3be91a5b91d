// Microseconds per fix: paper room, noisy RSS with per-LED sigma, grid initial guess
// included. Inputs are generated before timing.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <random>
#include <vector>

#include "vlp/alsq.hpp"
#include "vlp/lambertian.hpp"
#include "vlp/map.hpp"

namespace {

struct Inputs {
  std::vector<Eigen::VectorXd> rss;
  Eigen::VectorXd sigma;
};

// Receiver positions uniform over the room (x, y), at the receiver height in 2-D or at a
// random height in [0.5, 2.0] m in 3-D; white noise of sigma 2e-4 (about 1 cm RMSE).
Inputs make_inputs(const vlp::RoomMap& map, bool three_d) {
  Inputs in;
  in.sigma = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(map.leds.size()), 2e-4);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> ux(0.05, map.size_m.x() - 0.05), uy(0.05, map.size_m.y() - 0.05),
      uz(0.5, 2.0);
  std::normal_distribution<double> n01;
  for (int k = 0; k < 1024; ++k) {
    const Eigen::Vector3d p{ux(rng), uy(rng), three_d ? uz(rng) : map.receiver.height_m};
    Eigen::VectorXd z(in.sigma.size());
    for (Eigen::Index i = 0; i < z.size(); ++i)
      z[i] = vlp::rss(map.leds[static_cast<std::size_t>(i)], map.receiver.lambertian_order, p) +
             in.sigma[i] * n01(rng);
    in.rss.push_back(z);
  }
  return in;
}

// weigh_shadows false: shadow_probability 0, the fix without the fits that read each LED
// as shadowed (their price).
void BM_Fix(benchmark::State& state, vlp::SolverKind kind, bool three_d, bool weigh_shadows = true) {
  vlp::AlsqConfig config;
  config.solver = kind;
  config.solve_height = three_d;
  if (!weigh_shadows) config.shadow_probability = 0.0;
  const vlp::PositionSolver solver(vlp::paper_darkroom(), config);
  const Inputs in = make_inputs(solver.map(), three_d);
  std::size_t k = 0;
  long failures = 0;
  for (auto _ : state) {
    const vlp::Fix fix = solver.solve(in.rss[k], in.sigma);
    failures += !fix.ok();
    benchmark::DoNotOptimize(fix.position_m);
    k = (k + 1) % in.rss.size();
  }
  state.counters["failures"] = static_cast<double>(failures);
}

BENCHMARK_CAPTURE(BM_Fix, alsq_2d, vlp::SolverKind::alsq, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Fix, lm_2d, vlp::SolverKind::lm, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Fix, alsq_3d, vlp::SolverKind::alsq, true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Fix, lm_3d, vlp::SolverKind::lm, true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Fix, alsq_2d_no_shadows, vlp::SolverKind::alsq, false, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Fix, alsq_3d_no_shadows, vlp::SolverKind::alsq, true, false)->Unit(benchmark::kMicrosecond);

}  // namespace
