// Allan deviation (paper Eqs. 1-8, Table I) against exact values, a brute-force
// reference, noise of known type and the incremental form.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "vlp/allan.hpp"

namespace {

using vlp::AllanPoint;
using vlp::TauSet;

std::vector<double> white(std::size_t n, double sigma, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, sigma);
  std::vector<double> y(n);
  for (auto& v : y) v = g(rng);
  return y;
}

// NIST SP 1065 overlapping ADEV straight from its definition, O(N m) per tau.
double reference_oadev(const std::vector<double>& y, std::size_t m) {
  const std::size_t n = y.size();
  double total = 0.0;
  for (std::size_t j = 0; j + 2 * m <= n; ++j) {
    double inner = 0.0;
    for (std::size_t i = j; i < j + m; ++i) inner += y[i + m] - y[i];
    total += inner * inner;
  }
  const double md = static_cast<double>(m);
  return std::sqrt(total / (2.0 * md * md * static_cast<double>(n - 2 * m + 1)));
}

// Least-squares slope of log sigma against log tau.
double loglog_slope(const std::vector<AllanPoint>& pts) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& p : pts) {
    const double x = std::log(p.tau_s), l = std::log(p.oadev);
    sx += x;
    sy += l;
    sxx += x * x;
    sxy += x * l;
  }
  const double k = static_cast<double>(pts.size());
  return (k * sxy - sx * sy) / (k * sxx - sx * sx);
}

TEST(AllanError, Eq8MatchesThePaperNumbers) {
  // 24 h at 1 Hz, n = 1: 0.24 %; 1 minute of 1 Hz data (N_s = 60), n = 1: 9.21 %.
  EXPECT_NEAR(100.0 * vlp::allan_error(86400, 1), 0.24, 0.005);
  EXPECT_NEAR(100.0 * vlp::allan_error(60, 1), 9.21, 0.005);
  EXPECT_DOUBLE_EQ(vlp::allan_error(10, 2), 1.0 / std::sqrt(8.0));
  // The points carry the same error.
  const auto y = white(60, 1.0, 1);
  const auto pts = vlp::overlapping_adev(y, 1.0, {1, 4});
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_DOUBLE_EQ(pts[0].error, vlp::allan_error(60, 1));
  EXPECT_DOUBLE_EQ(pts[1].error, vlp::allan_error(60, 4));
}

TEST(OverlappingAdev, HandComputedExample) {
  // y = 1 2 4 7 11 at 2 Hz. m = 1: first differences 1 2 3 4, sigma^2 = 30 / (2 * 4).
  // m = 2: cluster means 1.5 3 5.5 9, differences 4 6, sigma^2 = 52 / (2 * 2).
  const std::vector<double> y{1, 2, 4, 7, 11};
  const auto pts = vlp::overlapping_adev(y, 2.0, {1, 2, 3});  // 3 does not fit (2 m >= 5)
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_EQ(pts[0].m, 1u);
  EXPECT_DOUBLE_EQ(pts[0].tau_s, 0.5);
  EXPECT_EQ(pts[0].clusters, 4u);
  EXPECT_NEAR(pts[0].oadev, std::sqrt(3.75), 1e-14);
  EXPECT_DOUBLE_EQ(pts[0].error, 1.0 / std::sqrt(8.0));
  EXPECT_EQ(pts[1].m, 2u);
  EXPECT_DOUBLE_EQ(pts[1].tau_s, 1.0);
  EXPECT_EQ(pts[1].clusters, 2u);
  EXPECT_NEAR(pts[1].oadev, std::sqrt(13.0), 1e-14);
  EXPECT_DOUBLE_EQ(pts[1].error, 1.0 / std::sqrt(3.0));
}

TEST(OverlappingAdev, MatchesDefinitionForEveryTau) {
  auto y = white(257, 0.3, 7);
  for (std::size_t i = 0; i < y.size(); ++i) y[i] += 5.0 + 1e-3 * static_cast<double>(i);
  const auto ms = vlp::tau_multiples(y.size(), TauSet::all);
  const auto pts = vlp::overlapping_adev(y, 4.0, ms);
  ASSERT_EQ(pts.size(), ms.size());
  for (const auto& p : pts) {
    const double ref = reference_oadev(y, p.m);
    EXPECT_NEAR(p.oadev, ref, 1e-10 * ref) << "m = " << p.m;
    EXPECT_EQ(p.clusters, y.size() - 2 * p.m + 1);
    EXPECT_DOUBLE_EQ(p.tau_s, static_cast<double>(p.m) / 4.0);
  }
}

TEST(AllanSigmaTau0, IsTheDeviationAtOneSampleAndNaNBelowThree) {
  const std::vector<double> y{1.0, 2.0, 4.0, 7.0, 11.0};  // differences 1, 2, 3, 4
  EXPECT_NEAR(vlp::allan_sigma_tau0(y), std::sqrt(0.5 * 30.0 / 4.0), 1e-12);
  EXPECT_DOUBLE_EQ(vlp::allan_sigma_tau0(y), vlp::overlapping_adev(y, 10.0, {1}).front().oadev);
  EXPECT_TRUE(std::isnan(vlp::allan_sigma_tau0(std::vector<double>{1.0, 2.0})));
  EXPECT_TRUE(std::isnan(vlp::allan_sigma_tau0(std::vector<double>{})));
}

TEST(OverlappingAdev, KeepsOrderAndDropsSizesThatDoNotFit) {
  const auto y = white(21, 1.0, 3);  // 2 m < 21 -> m <= 10
  const auto pts = vlp::overlapping_adev(y, 1.0, {8, 2, 11, 10, 50});
  ASSERT_EQ(pts.size(), 3u);
  EXPECT_EQ(pts[0].m, 8u);
  EXPECT_EQ(pts[1].m, 2u);
  EXPECT_EQ(pts[2].m, 10u);
}

TEST(OverlappingAdev, LargeOffsetDoesNotCostAccuracy) {
  auto y = white(4096, 1e-3, 11);
  const std::vector<double> y0 = y;
  for (auto& v : y) v += 1e6;
  const std::vector<std::size_t> ms{1, 16, 256};
  const auto a = vlp::overlapping_adev(y, 1.0, ms);
  const auto b = vlp::overlapping_adev(y0, 1.0, ms);
  ASSERT_EQ(a.size(), 3u);
  // Adding 1e6 already rounds the samples at 1e-10, i.e. 1e-7 of sigma.
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i].oadev, b[i].oadev, 1e-6 * b[i].oadev);
}

TEST(TauMultiples, Sets) {
  using V = std::vector<std::size_t>;
  EXPECT_EQ(vlp::tau_multiples(20, TauSet::octave), (V{1, 2, 4, 8}));  // m <= 9
  EXPECT_EQ(vlp::tau_multiples(16, TauSet::octave), (V{1, 2, 4}));     // m <= 7
  EXPECT_EQ(vlp::tau_multiples(1000, TauSet::decade), (V{1, 2, 4, 10, 20, 40, 100, 200, 400}));
  EXPECT_EQ(vlp::tau_multiples(81, TauSet::decade), (V{1, 2, 4, 10, 20, 40}));
  EXPECT_EQ(vlp::tau_multiples(8, TauSet::all), (V{1, 2, 3}));
  EXPECT_EQ(vlp::tau_multiples(3, TauSet::all), (V{1}));
  for (auto set : {TauSet::octave, TauSet::decade, TauSet::all}) {
    EXPECT_TRUE(vlp::tau_multiples(2, set).empty());
    EXPECT_TRUE(vlp::tau_multiples(0, set).empty());
  }
  // Every size satisfies Eq. 1, n < N_s / 2.
  for (std::size_t n : {3u, 4u, 99u, 100u, 4097u})
    for (std::size_t m : vlp::tau_multiples(n, TauSet::all)) EXPECT_LT(2 * m, n);
}

TEST(TauMultiples, FromSeconds) {
  using V = std::vector<std::size_t>;
  // 10 Hz, 100 samples: m <= 49. 0.04 s rounds to 0 and is raised to 1; 0.26 s -> 3;
  // 5 s -> 50 and 1e300 s do not fit.
  EXPECT_EQ(vlp::tau_multiples(100, {4.9, 0.26, 0.1, 0.04, 5.0, 1e300}, 10.0), (V{1, 3, 49}));
  EXPECT_TRUE(vlp::tau_multiples(2, {1.0}, 1.0).empty());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {0.0, -1.0, nan, inf})
    EXPECT_THROW(vlp::tau_multiples(100, {1.0, bad}, 10.0), std::invalid_argument);
  for (double rate : {0.0, -1.0, nan, inf})
    EXPECT_THROW(vlp::tau_multiples(100, {1.0}, rate), std::invalid_argument);
}

TEST(OverlappingAdev, WhiteNoiseFallsAsOneOverRootM) {
  const double sigma = 0.7, rate = 50.0;
  const std::size_t n = 1 << 15;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const auto y = white(n, sigma, seed);
    const auto pts = vlp::overlapping_adev(y, rate, vlp::tau_multiples(n, TauSet::octave));
    ASSERT_EQ(pts.size(), 14u);
    for (const auto& p : pts) {
      const double expected = sigma / std::sqrt(static_cast<double>(p.m));  // Eq. 6
      EXPECT_NEAR(p.oadev / expected, 1.0, 4.0 * p.error) << "seed " << seed << " m " << p.m;
    }
    const auto fit = vlp::fit_white_noise(pts, rate);
    ASSERT_TRUE(fit.ok) << fit.message;
    // The fit is dominated by m = 1, whose Eq. 8 error is 0.4 %.
    EXPECT_NEAR(fit.N / (sigma * std::sqrt(1.0 / rate)), 1.0, 0.02) << "seed " << seed;
    EXPECT_NEAR(fit.sigma_tau0 / sigma, 1.0, 0.02) << "seed " << seed;
    EXPECT_DOUBLE_EQ(fit.fit_tau_lo_s, 1.0 / rate);
    EXPECT_GE(fit.points, 10u);
    EXPECT_DOUBLE_EQ(fit.fit_tau_hi_s, pts[fit.points - 1].tau_s);
    EXPECT_TRUE(fit.message.empty());
  }
}

TEST(OverlappingAdev, RandomWalkRisesAsRootTau) {
  const std::size_t n = 1 << 16;
  auto y = white(n, 1.0, 21);
  for (std::size_t i = 1; i < n; ++i) y[i] += y[i - 1];
  std::vector<std::size_t> ms;
  for (std::size_t m = 4; m <= 1024; m *= 2) ms.push_back(m);
  const auto pts = vlp::overlapping_adev(y, 1.0, ms);
  EXPECT_NEAR(loglog_slope(pts), 0.5, 0.1);
  // No -1/2 region at all.
  const auto fit = vlp::fit_white_noise(
      vlp::overlapping_adev(y, 1.0, vlp::tau_multiples(n, TauSet::octave)), 1.0);
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.message.find("-1/2"), std::string::npos) << fit.message;
}

// White noise of sigma 1 at 100 Hz plus a slow process that dominates the long taus.
void expect_white_recovered(const std::vector<double>& y, const char* what) {
  const double rate = 100.0;
  const auto pts = vlp::overlapping_adev(y, rate, vlp::tau_multiples(y.size(), TauSet::octave));
  // The slow process really shows: the longest taus are far above the white line.
  const auto& last = pts.back();
  EXPECT_GT(last.oadev * std::sqrt(static_cast<double>(last.m)), 2.0) << what;
  const auto fit = vlp::fit_white_noise(pts, rate);
  ASSERT_TRUE(fit.ok) << what << ": " << fit.message;
  // The statistical error of the fit is about 0.3 % (Eq. 8 at m = 1 is 0.22 %).
  EXPECT_NEAR(fit.sigma_tau0, 1.0, 0.02) << what;
  EXPECT_NEAR(fit.N, 1.0 / std::sqrt(rate), 0.02 / std::sqrt(rate)) << what;
  EXPECT_LT(fit.fit_tau_hi_s, last.tau_s) << what;
}

TEST(FitWhiteNoise, IgnoresRandomWalkAtLongTaus) {
  const std::size_t n = 100000;
  auto y = white(n, 1.0, 31);
  const auto steps = white(n, 0.002, 32);
  double walk = 0.0;
  for (std::size_t i = 0; i < n; ++i) y[i] += (walk += steps[i]);
  expect_white_recovered(y, "white + random walk");
}

TEST(FitWhiteNoise, IgnoresLinearDrift) {
  const std::size_t n = 100000;
  auto y = white(n, 1.0, 41);
  for (std::size_t i = 0; i < n; ++i) y[i] += 1e-5 * static_cast<double>(i);
  expect_white_recovered(y, "white + linear drift");
}

TEST(FitWhiteNoise, IgnoresSlowSinusoid) {
  const std::size_t n = 100000;
  auto y = white(n, 1.0, 51);
  for (std::size_t i = 0; i < n; ++i)
    y[i] += std::sin(2.0 * std::numbers::pi * static_cast<double>(i) / 20000.0);
  expect_white_recovered(y, "white + slow sinusoid");
}

TEST(FitWhiteNoise, ExactWhiteLine) {
  // sigma = N / sqrt(tau) exactly: the fit returns N and covers every point.
  std::vector<AllanPoint> curve;
  const double N = 0.03, rate = 8.0;
  for (std::size_t m : {1u, 2u, 4u, 8u, 16u}) {
    AllanPoint p;
    p.m = m;
    p.tau_s = static_cast<double>(m) / rate;
    p.oadev = N / std::sqrt(p.tau_s);
    p.clusters = 1000 - 2 * m + 1;
    p.error = vlp::allan_error(1000, m);
    curve.push_back(p);
  }
  const auto fit = vlp::fit_white_noise(curve, rate);
  ASSERT_TRUE(fit.ok);
  EXPECT_NEAR(fit.N, N, 1e-12);
  EXPECT_NEAR(fit.sigma_tau0, N * std::sqrt(rate), 1e-12);
  EXPECT_EQ(fit.points, 5u);
  EXPECT_DOUBLE_EQ(fit.fit_tau_lo_s, 1.0 / rate);
  EXPECT_DOUBLE_EQ(fit.fit_tau_hi_s, 16.0 / rate);
}

TEST(FitWhiteNoise, FlatTwoPointCurveIsNoWhiteRegion) {
  // 200 samples, a curve that hardly falls (slope -0.08, as a moving receiver's RSS
  // gives): each point lies within 3 of its own Eq. 8 errors of the -1/2 line through
  // both, but the departures, whose error is smaller because the line shares the
  // points, are 3.3 of theirs. A slope of -1/2 with the same errors is white.
  const auto curve = [](double slope) {
    std::vector<AllanPoint> c;
    for (std::size_t m : {1u, 2u}) {
      AllanPoint p;
      p.m = m;
      p.tau_s = 0.1 * static_cast<double>(m);
      p.oadev = 1e-3 * std::pow(static_cast<double>(m), slope);
      p.clusters = 200 - 2 * m + 1;
      p.error = vlp::allan_error(200, m);
      c.push_back(p);
    }
    return c;
  };
  const auto flat = vlp::fit_white_noise(curve(-0.08), 10.0);
  EXPECT_FALSE(flat.ok);
  EXPECT_NE(flat.message.find("no -1/2 slope"), std::string::npos) << flat.message;
  const auto white = vlp::fit_white_noise(curve(-0.5), 10.0);
  ASSERT_TRUE(white.ok) << white.message;
  EXPECT_NEAR(white.sigma_tau0, 1e-3, 1e-12);
  EXPECT_EQ(white.points, 2u);
}

TEST(FitWhiteNoise, BadInputs) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto expect_fail = [](const vlp::WhiteNoiseFit& f, const char* what) {
    EXPECT_FALSE(f.ok) << what;
    EXPECT_FALSE(f.message.empty()) << what;
    EXPECT_EQ(f.points, 0u) << what;
  };
  // NaN input poisons the curve, which the fit reports.
  auto y = white(1000, 1.0, 61);
  y[500] = nan;
  const auto nan_curve = vlp::overlapping_adev(y, 1.0, vlp::tau_multiples(1000, TauSet::octave));
  ASSERT_FALSE(nan_curve.empty());
  for (const auto& p : nan_curve) EXPECT_TRUE(std::isnan(p.oadev));
  const auto nan_fit = vlp::fit_white_noise(nan_curve, 1.0);
  expect_fail(nan_fit, "NaN");
  EXPECT_NE(nan_fit.message.find("non-finite"), std::string::npos);
  // Constant data has exactly zero deviation.
  const std::vector<double> flat(1000, 0.1);
  const auto flat_curve = vlp::overlapping_adev(flat, 1.0, vlp::tau_multiples(1000, TauSet::octave));
  for (const auto& p : flat_curve) EXPECT_EQ(p.oadev, 0.0);
  const auto flat_fit = vlp::fit_white_noise(flat_curve, 1.0);
  expect_fail(flat_fit, "constant");
  EXPECT_NE(flat_fit.message.find("constant"), std::string::npos);
  // Too few points.
  expect_fail(vlp::fit_white_noise({}, 1.0), "empty");
  const auto one = vlp::overlapping_adev(white(4, 1.0, 62), 1.0, {1});
  ASSERT_EQ(one.size(), 1u);
  expect_fail(vlp::fit_white_noise(one, 1.0), "one point");
  // Bad rate.
  const auto good = vlp::overlapping_adev(white(1000, 1.0, 63), 1.0, {1, 2, 4});
  for (double rate : {0.0, -2.0, nan}) expect_fail(vlp::fit_white_noise(good, rate), "rate");
}

TEST(OverlappingAdev, BadInputs) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(vlp::overlapping_adev({}, 1.0, {1}).empty());
  const std::vector<double> two{1.0, 2.0};
  EXPECT_TRUE(vlp::overlapping_adev(two, 1.0, {1}).empty());  // 2 m < N fails
  const auto y = white(100, 1.0, 71);
  for (double rate : {0.0, -1.0, nan, std::numeric_limits<double>::infinity()})
    EXPECT_THROW(vlp::overlapping_adev(y, rate, {1}), std::invalid_argument);
  EXPECT_THROW(vlp::overlapping_adev(y, 1.0, {1, 0}), std::invalid_argument);
}

void expect_same_curve(const std::vector<AllanPoint>& inc, const std::vector<AllanPoint>& batch,
                       std::size_t count) {
  ASSERT_EQ(inc.size(), batch.size()) << "after " << count;
  for (std::size_t i = 0; i < inc.size(); ++i) {
    EXPECT_EQ(inc[i].m, batch[i].m);
    EXPECT_EQ(inc[i].clusters, batch[i].clusters);
    EXPECT_DOUBLE_EQ(inc[i].tau_s, batch[i].tau_s);
    EXPECT_DOUBLE_EQ(inc[i].error, batch[i].error);
    EXPECT_NEAR(inc[i].oadev, batch[i].oadev, 1e-9 * batch[i].oadev)
        << "after " << count << " m " << inc[i].m;
  }
}

TEST(IncrementalAllan, EqualsBatchAtEveryStage) {
  const std::size_t n = 6000;
  auto y = white(n, 0.5, 81);
  for (std::size_t i = 0; i < n; ++i)
    y[i] += 3.0 + 2e-4 * static_cast<double>(i) + 0.3 * std::sin(static_cast<double>(i) / 300.0);
  const double rate = 20.0;
  // Unsorted, repeated, and beyond the record: stored sorted and unique.
  vlp::IncrementalAllan inc(rate, {64, 1, 4, 2, 1, 4096, 16, 256, 1024});
  EXPECT_EQ(inc.m_list(), (std::vector<std::size_t>{1, 2, 4, 16, 64, 256, 1024, 4096}));
  EXPECT_DOUBLE_EQ(inc.rate_hz(), rate);
  EXPECT_TRUE(inc.curve().empty());
  std::size_t next_check = 1;
  for (std::size_t k = 0; k < n; ++k) {
    ASSERT_TRUE(inc.add(y[k]));
    const std::size_t count = k + 1;
    if (count == next_check || count == 129 || count == 2048 || count == 2049 || count == n) {
      next_check = next_check < 100 ? next_check + 1 : next_check * 3;
      const std::span<const double> prefix(y.data(), count);
      expect_same_curve(inc.curve(), vlp::overlapping_adev(prefix, rate, inc.m_list()), count);
    }
  }
  EXPECT_EQ(inc.count(), n);
  EXPECT_EQ(inc.rejected(), 0u);
  EXPECT_EQ(inc.curve().size(), 7u);  // 4096 needs more than 8192 samples
}

TEST(IncrementalAllan, RejectsNonFiniteSamples) {
  const auto y = white(3000, 2.0, 91);
  vlp::IncrementalAllan inc(1.0, {1, 2, 8, 32, 128});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(inc.add(nan));  // before the first sample: must not become the offset
  for (std::size_t k = 0; k < y.size(); ++k) {
    EXPECT_TRUE(inc.add(y[k]));
    if (k == 10) EXPECT_FALSE(inc.add(inf));
    if (k == 2000) EXPECT_FALSE(inc.add(-inf));
  }
  EXPECT_EQ(inc.rejected(), 3u);
  EXPECT_EQ(inc.count(), y.size());
  expect_same_curve(inc.curve(), vlp::overlapping_adev(y, 1.0, inc.m_list()), y.size());
  for (const auto& p : inc.curve()) EXPECT_TRUE(std::isfinite(p.oadev));
}

TEST(IncrementalAllan, ConstantDataGivesZero) {
  vlp::IncrementalAllan inc(1.0, {1, 2});
  for (int k = 0; k < 10; ++k) inc.add(0.1);
  const auto c = inc.curve();
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].oadev, 0.0);
  EXPECT_EQ(c[1].oadev, 0.0);
}

TEST(IncrementalAllan, BadConfiguration) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (double rate : {0.0, -1.0, nan})
    EXPECT_THROW(vlp::IncrementalAllan(rate, {1}), std::invalid_argument);
  EXPECT_THROW(vlp::IncrementalAllan(1.0, {}), std::invalid_argument);
  EXPECT_THROW(vlp::IncrementalAllan(1.0, {2, 0}), std::invalid_argument);
}

}  // namespace

namespace {

std::vector<double> white_plus_markov(std::size_t n, double rate_hz, double white, double q, double T,
                                      std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  const double rho = std::exp(-1.0 / (rate_hz * T));
  double c = q * g(rng);
  std::vector<double> y(n);
  for (auto& v : y) {
    c = rho * c + std::sqrt(1.0 - rho * rho) * q * g(rng);
    v = white * g(rng) + c;
  }
  return y;
}

TEST(NoiseModelFit, SeparatesWhiteNoiseFromGaussMarkov) {
  const double rate = 10.0, white = 1e-3, q = 1e-3, T = 2.0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const auto y = white_plus_markov(20000, rate, white, q, T, seed);
    const auto curve = vlp::overlapping_adev(y, rate, vlp::tau_multiples(y.size(), vlp::TauSet::octave));
    const auto fit = vlp::fit_white_and_markov(curve, rate);
    ASSERT_TRUE(fit.ok) << fit.message;
    EXPECT_NEAR(fit.sigma_tau0, white, 0.1 * white) << seed;
    EXPECT_NEAR(fit.markov_sigma, q, 0.25 * q) << seed;
    EXPECT_GT(fit.markov_tau_s, T / 2.5) << seed;
    EXPECT_LT(fit.markov_tau_s, T * 2.5) << seed;
    EXPECT_NEAR(fit.sample_variance(), white * white + q * q, 0.3 * (white * white + q * q)) << seed;
  }
}

TEST(NoiseModelFit, WhiteNoiseAloneHasNoColoredPart) {
  const auto y = white_plus_markov(20000, 10.0, 2e-3, 0.0, 1.0, 4);
  const auto curve = vlp::overlapping_adev(y, 10.0, vlp::tau_multiples(y.size(), vlp::TauSet::octave));
  const auto fit = vlp::fit_white_and_markov(curve, 10.0);
  ASSERT_TRUE(fit.ok);
  EXPECT_NEAR(fit.sigma_tau0, 2e-3, 0.04 * 2e-3);
  EXPECT_LT(fit.markov_sigma, 0.2 * 2e-3);
}

TEST(NoiseModelFit, RejectsTooFewPointsAndBadRate) {
  EXPECT_FALSE(vlp::fit_white_and_markov({}, 10.0).ok);
  const auto y = white_plus_markov(1000, 10.0, 1e-3, 0.0, 1.0, 5);
  const auto curve = vlp::overlapping_adev(y, 10.0, vlp::tau_multiples(y.size(), vlp::TauSet::octave));
  EXPECT_FALSE(vlp::fit_white_and_markov(curve, 0.0).ok);
  EXPECT_FALSE(vlp::fit_white_and_markov(curve, std::nan("")).ok);
}

}  // namespace
