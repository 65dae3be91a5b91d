// QuantileSketch (tools/vlp/quantile_sketch.hpp): vlp monitor's bounded percentiles
// agree with the exact order statistics within the stated relative accuracy.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "quantile_sketch.hpp"

using vlp::tool::QuantileSketch;

namespace {

double order_statistic(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::floor(q * static_cast<double>(v.size() - 1)))];
}

}  // namespace

TEST(QuantileSketch, WithinRelativeAccuracyOfTheOrderStatistic) {
  // Latency-like (log-normal, ms) and error-like (Rayleigh, m) streams.
  std::mt19937_64 rng(3);
  std::lognormal_distribution<double> latency(0.0, 1.5);
  std::normal_distribution<double> g(0.0, 0.02);
  for (const bool rayleigh : {false, true}) {
    QuantileSketch s;
    std::vector<double> all;
    for (int i = 0; i < 20000; ++i) {
      const double v = rayleigh ? std::hypot(g(rng), g(rng)) : latency(rng);
      s.add(v);
      all.push_back(v);
    }
    EXPECT_EQ(s.count(), all.size());
    for (const double q : {0.0, 0.01, 0.5, 0.95, 0.99, 1.0}) {
      const double exact = order_statistic(all, q);
      EXPECT_NEAR(s.quantile(q), exact, 0.005 * exact * (1 + 1e-9)) << "q " << q << " rayleigh " << rayleigh;
    }
  }
}

TEST(QuantileSketch, EmptyNanZeroAndOutOfRange) {
  QuantileSketch s(0.01, 1e-3, 1e3);
  EXPECT_TRUE(std::isnan(s.quantile(0.5)));
  s.add(std::nan(""));
  EXPECT_EQ(s.count(), 0u);
  s.add(0.0);   // below min_value: min_value's bin
  s.add(1e9);   // above max_value: max_value's bin
  s.add(std::numeric_limits<double>::infinity());  // so is infinity
  s.add(-1.0);  // and a negative value is min_value's
  EXPECT_EQ(s.count(), 4u);
  EXPECT_NEAR(s.quantile(0.0), 1e-3, 0.01 * 1e-3);
  EXPECT_NEAR(s.quantile(1.0), 1e3, 0.01 * 1e3);
}

TEST(QuantileSketch, MemoryDoesNotGrowWithTheStream) {
  // Its size is set by the range of the values, not their number: a million more values
  // of the same range add no counter.
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0.1, 100.0);
  QuantileSketch s;
  for (int i = 0; i < 1000000; ++i) s.add(u(rng));
  const std::size_t bins = s.bins();
  EXPECT_LE(bins, static_cast<std::size_t>(std::ceil(std::log(1000.0) / std::log(1.005 / 0.995))) + 1);
  for (int i = 0; i < 1000000; ++i) s.add(u(rng));
  EXPECT_EQ(s.bins(), bins);
  EXPECT_EQ(s.count(), 2000000u);
}

TEST(QuantileSketch, MergedEqualsOneStreamAndStatsAreExact) {
  std::mt19937_64 rng(4);
  std::exponential_distribution<double> e(2.0);
  QuantileSketch a, b, both;
  vlp::tool::StreamStats sa, sb;
  double sum = 0.0, mx = 0.0;
  for (int i = 0; i < 5000; ++i) {
    const double v = e(rng);
    (i % 3 == 0 ? a : b).add(v);
    (i % 3 == 0 ? sa : sb).add(v);
    both.add(v);
    sum += v;
    mx = std::max(mx, v);
  }
  a.merge(b);
  sa.merge(sb);
  EXPECT_EQ(a.count(), both.count());
  for (const double q : {0.0, 0.5, 0.95, 0.99, 1.0}) EXPECT_EQ(a.quantile(q), both.quantile(q)) << q;
  EXPECT_EQ(sa.count(), 5000u);
  EXPECT_NEAR(sa.mean(), sum / 5000.0, 1e-12);
  EXPECT_EQ(sa.max(), mx);
  EXPECT_TRUE(std::isnan(vlp::tool::StreamStats{}.mean()));
}
