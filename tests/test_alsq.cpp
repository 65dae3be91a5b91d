#include "vlp/alsq.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "vlp/config_error.hpp"
#include "vlp/ekf.hpp"
#include "vlp/lambertian.hpp"
#include "vlp/map.hpp"

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::Vector3d at_receiver(const vlp::RoomMap& map, double x, double y) {
  return {x, y, map.receiver.height_m};
}

// Whether the truth lies inside the fix's 95 % error ellipse.
bool inside_95(const vlp::Fix& f, const Eigen::Vector3d& truth) {
  return vlp::horizontal_nees(f.covariance.topLeftCorner<2, 2>(), f.position_m.head<2>() - truth.head<2>()) <=
         vlp::chi_square_quantile(0.05, 2);
}

Eigen::VectorXd noiseless(const vlp::RoomMap& map, const Eigen::Vector3d& p) {
  Eigen::VectorXd z(map.leds.size());
  for (std::size_t i = 0; i < map.leds.size(); ++i)
    z[static_cast<Eigen::Index>(i)] = vlp::rss(map.leds[i], map.receiver.lambertian_order, p);
  return z;
}

Eigen::VectorXd noisy(const vlp::RoomMap& map, const Eigen::Vector3d& p, const Eigen::VectorXd& sigma,
                      std::mt19937_64& rng) {
  std::normal_distribution<double> n01;
  Eigen::VectorXd z = noiseless(map, p);
  for (Eigen::Index i = 0; i < z.size(); ++i) z[i] += sigma[i] * n01(rng);
  return z;
}

// Fisher information of the x, y (or x, y, z) position with independent Gaussian RSS noise.
Eigen::MatrixXd fisher(const vlp::RoomMap& map, const Eigen::Vector3d& p, const Eigen::VectorXd& sigma, int dim) {
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(dim, dim);
  for (std::size_t i = 0; i < map.leds.size(); ++i) {
    const auto g = vlp::rss_with_gradient(map.leds[i], map.receiver.lambertian_order, p);
    const Eigen::VectorXd h = g.d_position.head(dim);
    const double s = sigma[static_cast<Eigen::Index>(i)];
    J += h * h.transpose() / (s * s);
  }
  return J;
}

// The paper's 25 test locations: x, y in {0.5, ..., 4.5}, numbered row by row from (0.5, 0.5).
Eigen::Vector2d paper_location(int number) {
  const int k = number - 1;
  return {0.5 + (k % 5), 0.5 + (k / 5)};
}

vlp::AlsqConfig lm_config() {
  vlp::AlsqConfig c;
  c.solver = vlp::SolverKind::lm;
  return c;
}

// ---------------------------------------------------------------------------------------

// Closed forms of the chi-square upper tail: for even k, exp(-t) sum_{j<k/2} t^j / j!;
// for odd k, erfc(sqrt t) + exp(-t) sum_{j=1}^{(k-1)/2} t^(j-1/2) / Gamma(j+1/2); t = x / 2.
double chi2_upper_tail(double x, int k) {
  const double t = x / 2.0;
  double q = 0.0;
  if (k % 2 == 0) {
    for (int j = 0; j < k / 2; ++j) q += std::pow(t, j) / std::tgamma(j + 1.0);
    return std::exp(-t) * q;
  }
  for (int j = 1; j <= (k - 1) / 2; ++j) q += std::pow(t, j - 0.5) / std::tgamma(j + 0.5);
  return std::erfc(std::sqrt(t)) + std::exp(-t) * q;
}

TEST(ChiSquareQuantile, MatchesClosedFormTail) {
  for (int k : {1, 2, 3, 4, 5, 7, 10, 31})
    for (double p : {0.5, 0.05, 0.01, 1e-4, 1e-8}) {
      const double x = vlp::chi_square_quantile(p, k);
      EXPECT_NEAR(chi2_upper_tail(x, k), p, 1e-10 * p) << "k=" << k << " p=" << p;
    }
  EXPECT_NEAR(vlp::chi_square_quantile(0.05, 1), 3.8414588206941254, 1e-10);
  EXPECT_NEAR(vlp::chi_square_quantile(0.05, 3), 7.81472790325118, 1e-10);
  EXPECT_NEAR(vlp::chi_square_quantile(1e-4, 2), -2.0 * std::log(1e-4), 1e-10);
}

TEST(HorizontalNees, IsTheErrorsSquaredMahalanobisLengthAndNaNWithoutACovariance) {
  Eigen::Matrix2d P;
  P << 4.0, 0.0, 0.0, 1.0;
  EXPECT_NEAR(vlp::horizontal_nees(P, Eigen::Vector2d(2.0, 1.0)), 2.0, 1e-12);
  P << 2.0, 1.0, 1.0, 2.0;  // d along an eigenvector of eigenvalue 3
  EXPECT_NEAR(vlp::horizontal_nees(P, Eigen::Vector2d(3.0, 3.0)), 6.0, 1e-12);
  EXPECT_TRUE(std::isnan(vlp::horizontal_nees(Eigen::Matrix2d::Zero(), Eigen::Vector2d(1.0, 0.0))));
  P << 1.0, 2.0, 2.0, 1.0;  // indefinite
  EXPECT_TRUE(std::isnan(vlp::horizontal_nees(P, Eigen::Vector2d(1.0, 0.0))));
  P << 1.0, 0.0, 0.0, kNaN;
  EXPECT_TRUE(std::isnan(vlp::horizontal_nees(P, Eigen::Vector2d(1.0, 0.0))));
}

TEST(ChiSquareQuantile, RejectsBadArguments) {
  EXPECT_TRUE(std::isnan(vlp::chi_square_quantile(0.0, 2)));
  EXPECT_TRUE(std::isnan(vlp::chi_square_quantile(1.0, 2)));
  EXPECT_TRUE(std::isnan(vlp::chi_square_quantile(kNaN, 2)));
  EXPECT_TRUE(std::isnan(vlp::chi_square_quantile(0.05, 0)));
}

TEST(FixStatus, ToString) {
  EXPECT_EQ(vlp::to_string(vlp::FixStatus::ok), "ok");
  EXPECT_EQ(vlp::to_string(vlp::FixStatus::outliers_dropped), "outliers_dropped");
  EXPECT_EQ(vlp::to_string(vlp::FixStatus::ambiguous), "ambiguous");
  EXPECT_EQ(vlp::to_string(vlp::FixStatus::too_few_leds), "too_few_leds");
  EXPECT_EQ(vlp::to_string(vlp::FixStatus::no_convergence), "no_convergence");
  EXPECT_EQ(vlp::to_string(vlp::FixStatus::bad_input), "bad_input");
}

// ---------------------------------------------------------------------------------------

void expect_rejected(const vlp::AlsqConfig& c, const std::string& key) {
  try {
    c.validate();
    ADD_FAILURE() << "accepted bad " << key;
  } catch (const vlp::ConfigError& e) {
    EXPECT_EQ(e.key(), key);
    EXPECT_EQ(e.file(), "AlsqConfig");
  }
  EXPECT_THROW(vlp::PositionSolver(vlp::paper_darkroom(), c), vlp::ConfigError) << key;
}

TEST(AlsqConfig, DefaultsAreValidAndPaperValues) {
  const vlp::AlsqConfig c;
  EXPECT_NO_THROW(c.validate());
  EXPECT_EQ(c.lambda1, 1.3);
  EXPECT_EQ(c.lambda2, 0.7);
}

TEST(AlsqConfig, RejectsBadValues) {
  const auto with = [](auto change) {
    vlp::AlsqConfig c;
    change(c);
    return c;
  };
  expect_rejected(with([](auto& c) { c.lambda1 = 1.0; }), "lambda1");
  expect_rejected(with([](auto& c) { c.lambda1 = 0.9; }), "lambda1");
  expect_rejected(with([](auto& c) { c.lambda1 = kNaN; }), "lambda1");
  expect_rejected(with([](auto& c) { c.lambda2 = 1.0; }), "lambda2");
  expect_rejected(with([](auto& c) { c.lambda2 = 0.0; }), "lambda2");
  expect_rejected(with([](auto& c) { c.lambda2 = -0.5; }), "lambda2");
  expect_rejected(with([](auto& c) { c.initial_lr = 0.0; }), "initial_lr");
  expect_rejected(with([](auto& c) { c.initial_lr = kInf; }), "initial_lr");
  expect_rejected(with([](auto& c) { c.max_lr = 0.4; }), "max_lr");
  expect_rejected(with([](auto& c) { c.max_lr = kNaN; }), "max_lr");
  expect_rejected(with([](auto& c) { c.max_iterations = 0; }), "max_iterations");
  expect_rejected(with([](auto& c) { c.tolerance_m = 0.0; }), "tolerance_m");
  expect_rejected(with([](auto& c) { c.tolerance_m = -1e-9; }), "tolerance_m");
  expect_rejected(with([](auto& c) { c.grid_step_m = 0.0; }), "grid_step_m");
  expect_rejected(with([](auto& c) { c.grid_step_m = kNaN; }), "grid_step_m");
  expect_rejected(with([](auto& c) { c.grid_candidates = 0; }), "grid_candidates");
  expect_rejected(with([](auto& c) { c.default_variance = 0.0; }), "default_variance");
  expect_rejected(with([](auto& c) { c.default_variance = kInf; }), "default_variance");
  expect_rejected(with([](auto& c) { c.tilt_prior_sigma = 0.0; }), "tilt_prior_sigma");
  expect_rejected(with([](auto& c) { c.tilt_prior_sigma = 1e-300; }), "tilt_prior_sigma");
  expect_rejected(with([](auto& c) { c.tilt_prior_sigma = 2.0; }), "tilt_prior_sigma");
  expect_rejected(with([](auto& c) { c.tilt_prior_sigma = kNaN; }), "tilt_prior_sigma");
  expect_rejected(with([](auto& c) { c.outlier_probability = 0.0; }), "outlier_probability");
  expect_rejected(with([](auto& c) { c.outlier_probability = 1.0; }), "outlier_probability");
  expect_rejected(with([](auto& c) { c.outlier_probability = kNaN; }), "outlier_probability");
  expect_rejected(with([](auto& c) { c.shadow_probability = -0.1; }), "shadow_probability");
  expect_rejected(with([](auto& c) { c.shadow_probability = 1.0; }), "shadow_probability");
  expect_rejected(with([](auto& c) { c.shadow_probability = kNaN; }), "shadow_probability");
  expect_rejected(with([](auto& c) { c.max_shadow_sigma_m = -0.1; }), "max_shadow_sigma_m");
  expect_rejected(with([](auto& c) { c.max_shadow_sigma_m = kInf; }), "max_shadow_sigma_m");
  expect_rejected(with([](auto& c) { c.max_shadow_sigma_m = kNaN; }), "max_shadow_sigma_m");
  expect_rejected(with([](auto& c) { c.outside_room_margin_m = -0.1; }), "outside_room_margin_m");
  expect_rejected(with([](auto& c) { c.max_wall_allowance_m = -0.1; }), "max_wall_allowance_m");
  expect_rejected(with([](auto& c) { c.max_wall_allowance_m = kInf; }), "max_wall_allowance_m");
}

TEST(PositionSolver, RejectsMapWithoutLeds) {
  vlp::RoomMap map = vlp::paper_darkroom();
  map.leds.clear();
  EXPECT_THROW(vlp::PositionSolver{map}, vlp::ConfigError);
}

// ---------------------------------------------------------------------------------------

TEST(PositionSolver, BadInputSizes) {
  const vlp::PositionSolver solver(vlp::paper_darkroom());
  const Eigen::VectorXd z = noiseless(solver.map(), at_receiver(solver.map(), 2.0, 3.0));
  for (int n : {0, 4, 6}) {
    const vlp::Fix fix = solver.solve(Eigen::VectorXd::Constant(n, 0.1));
    EXPECT_EQ(fix.status, vlp::FixStatus::bad_input);
    EXPECT_FALSE(fix.ok());
    EXPECT_THAT(fix.message, testing::HasSubstr("rss"));
    EXPECT_TRUE(fix.position_m.array().isNaN().all());
  }
  for (int n : {1, 4, 6}) {
    const vlp::Fix fix = solver.solve(z, Eigen::VectorXd::Constant(n, 0.01));
    EXPECT_EQ(fix.status, vlp::FixStatus::bad_input);
    EXPECT_THAT(fix.message, testing::HasSubstr("sigma"));
  }
  const vlp::Fix fix = solver.solve(z, {}, Eigen::Vector3d(kNaN, 1.0, 1.0));
  EXPECT_EQ(fix.status, vlp::FixStatus::bad_input);
  EXPECT_THAT(fix.message, testing::HasSubstr("initial"));
}

TEST(PositionSolver, TooFewLeds2D) {
  const vlp::PositionSolver solver(vlp::paper_darkroom());
  const Eigen::VectorXd truth = noiseless(solver.map(), at_receiver(solver.map(), 2.0, 3.0));
  // Three LEDs are unusable in every way at once: NaN, +inf, negative, zero, -inf.
  const double unusable[] = {kNaN, kInf, -0.1, 0.0, -kInf};
  for (double a : unusable)
    for (double b : unusable)
      for (double c : unusable) {
        Eigen::VectorXd z = truth;
        z[0] = a;
        z[2] = b;
        z[4] = c;
        const vlp::Fix fix = solver.solve(z);
        EXPECT_EQ(fix.status, vlp::FixStatus::too_few_leds);
        EXPECT_FALSE(fix.ok());
        EXPECT_THAT(fix.message, testing::HasSubstr("2 LEDs"));
        EXPECT_THAT(fix.used, testing::ElementsAre(1u, 3u));
      }
  Eigen::VectorXd three = truth;
  three[0] = three[4] = kNaN;
  const vlp::Fix fix = solver.solve(three);
  EXPECT_TRUE(fix.ok()) << fix.message;
  EXPECT_THAT(fix.used, testing::ElementsAre(1u, 2u, 3u));
  EXPECT_NEAR((fix.position_m - at_receiver(solver.map(), 2.0, 3.0)).norm(), 0.0, 1e-9);
}

TEST(PositionSolver, TooFewLeds3D) {
  vlp::AlsqConfig c;
  c.solve_height = true;
  const vlp::PositionSolver solver(vlp::paper_darkroom(), c);
  Eigen::VectorXd z = noiseless(solver.map(), {2.0, 3.0, 1.0});
  z[1] = kNaN;
  z[3] = -1.0;
  const vlp::Fix fix = solver.solve(z);
  EXPECT_EQ(fix.status, vlp::FixStatus::too_few_leds);
  EXPECT_THAT(fix.message, testing::HasSubstr("4 needed"));
}

TEST(PositionSolver, NoConvergenceIsReported) {
  vlp::AlsqConfig c;
  c.max_iterations = 2;
  for (vlp::SolverKind kind : {vlp::SolverKind::alsq, vlp::SolverKind::lm}) {
    c.solver = kind;
    const vlp::PositionSolver solver(vlp::paper_darkroom(), c);
    const vlp::Fix fix = solver.solve(noiseless(solver.map(), at_receiver(solver.map(), 3.5, 4.5)), {},
                                      Eigen::Vector3d(1.0, 1.0, 0.0));
    EXPECT_EQ(fix.status, vlp::FixStatus::no_convergence);
    EXPECT_FALSE(fix.ok());
    EXPECT_THAT(fix.message, testing::HasSubstr("no convergence"));
    EXPECT_EQ(fix.iterations, 2);
  }
}

// ---------------------------------------------------------------------------------------

// A dense set of true positions over the whole room, including 5 cm from every wall and
// far outside the LEDs' hull [0.5, 4.5]^2: noiseless solves are exact.
void expect_exact_everywhere(const vlp::AlsqConfig& c) {
  const vlp::PositionSolver solver(vlp::paper_darkroom(), c);
  const vlp::RoomMap& map = solver.map();
  std::vector<double> coords;
  for (double v = 0.05; v < 5.0; v += 0.1) coords.push_back(v);
  coords.push_back(4.95);
  int failures = 0;
  for (double x : coords)
    for (double y : coords) {
      const Eigen::Vector3d truth = at_receiver(map, x, y);
      const vlp::Fix fix = solver.solve(noiseless(map, truth));
      const double err = (fix.position_m - truth).norm();
      if (!(fix.status == vlp::FixStatus::ok && err < 1e-9)) {
        ++failures;
        ADD_FAILURE() << "truth (" << x << ", " << y << "): " << vlp::to_string(fix.status) << " "
                      << fix.message << " at (" << fix.position_m.transpose() << "), error " << err;
      }
      if (failures > 10) return;
    }
}

// A receiver outside the walls is never an ok fix, whether R carries a scale (sigma given)
// or not (C_R I: the a priori covariance then has none, and its sd of tens of metres let
// fixes at (50, 50) m pass as inside the room).
TEST(PositionSolver, ReceiverOutsideTheRoomIsNotOkWithOrWithoutSigma) {
  const vlp::PositionSolver solver(vlp::paper_darkroom());
  const vlp::RoomMap& map = solver.map();
  const Eigen::VectorXd sigma = Eigen::VectorXd::Constant(5, 1e-4);
  std::mt19937_64 rng(7);
  for (const auto& [x, y] : {std::pair{50.0, 50.0}, {8.0, 2.5}, {6.0, 2.5}, {-3.0, -3.0}, {2.5, 5.6}, {-0.8, 1.0}}) {
    const Eigen::Vector3d truth = at_receiver(map, x, y);
    const Eigen::VectorXd z = noiseless(map, truth);
    Eigen::VectorXd three = z;  // one LED more than the unknowns: one dof to scale by
    three[1] = three[3] = kNaN;
    for (const vlp::Fix& fix : {solver.solve(z), solver.solve(z, sigma), solver.solve(three),
                                solver.solve(noisy(map, truth, sigma, rng))}) {
      EXPECT_FALSE(fix.ok()) << "truth (" << x << ", " << y << "): " << vlp::to_string(fix.status) << " "
                             << fix.message << " at (" << fix.position_m.transpose() << ")";
      if (fix.status == vlp::FixStatus::outside_room) EXPECT_THAT(fix.message, testing::HasSubstr("outside the room"));
    }
  }
  // Inside, by the walls, C_R I with residuals: still ok and within the noise.
  for (const auto& [x, y] : {std::pair{0.05, 2.5}, {4.95, 4.95}, {2.5, 0.05}}) {
    const Eigen::Vector3d truth = at_receiver(map, x, y);
    const vlp::Fix fix = solver.solve(noisy(map, truth, sigma, rng));
    EXPECT_TRUE(fix.ok()) << vlp::to_string(fix.status) << " " << fix.message;
    EXPECT_LT((fix.position_m - truth).head<2>().norm(), 0.05);
  }
}

TEST(PositionSolver, NoiselessExactOverWholeRoomAlsq) { expect_exact_everywhere({}); }
TEST(PositionSolver, NoiselessExactOverWholeRoomLm) { expect_exact_everywhere(lm_config()); }

void expect_exact_3d(vlp::SolverKind kind) {
  vlp::AlsqConfig c;
  c.solve_height = true;
  c.solver = kind;
  const vlp::PositionSolver solver(vlp::paper_darkroom(), c);
  int failures = 0;
  for (double z : {0.3, 0.8, 1.25, 1.7, 2.2})
    for (double x : {0.05, 0.4, 1.1, 2.5, 3.3, 4.6, 4.95})
      for (double y : {0.05, 0.7, 1.9, 2.5, 3.8, 4.4, 4.95}) {
        const Eigen::Vector3d truth{x, y, z};
        const vlp::Fix fix = solver.solve(noiseless(solver.map(), truth));
        const double err = (fix.position_m - truth).norm();
        if (!(fix.status == vlp::FixStatus::ok && err < 1e-9)) {
          ++failures;
          ADD_FAILURE() << "truth (" << truth.transpose() << "): " << vlp::to_string(fix.status) << " "
                        << fix.message << " at (" << fix.position_m.transpose() << "), error " << err;
        }
        if (failures > 10) return;
      }
}

TEST(PositionSolver, HallGridIsCappedAndStillFindsTheReceiver) {
  // 900 m x 900 m: at the 0.25 m step the start grid would be 3601^2 points; capped at
  // 400 a side (2.26 m), it still lands in the basin of a receiver among lamps 3 m apart.
  vlp::RoomMap hall = vlp::paper_darkroom();
  hall.name = "hall";
  hall.size_m = {900.0, 900.0, 2.843};
  for (vlp::Led& led : hall.leds) led.position_m.head<2>() += Eigen::Vector2d(447.0, 447.0);
  const vlp::PositionSolver solver(hall);
  for (const Eigen::Vector2d xy : {Eigen::Vector2d(449.5, 449.5), Eigen::Vector2d(448.1, 450.7)}) {
    const Eigen::Vector3d truth = at_receiver(hall, xy.x(), xy.y());
    const vlp::Fix fix = solver.solve(noiseless(hall, truth));
    ASSERT_EQ(fix.status, vlp::FixStatus::ok) << fix.message;
    EXPECT_LT((fix.position_m - truth).norm(), 1e-9) << fix.position_m.transpose();
  }
}

TEST(PositionSolver, NoiselessExact3DAlsq) { expect_exact_3d(vlp::SolverKind::alsq); }
TEST(PositionSolver, NoiselessExact3DLm) { expect_exact_3d(vlp::SolverKind::lm); }

TEST(PositionSolver, ThreeDNeedsNoHeightHintAndReportsFullCovariance) {
  vlp::AlsqConfig c;
  c.solve_height = true;
  const vlp::PositionSolver solver(vlp::paper_darkroom(), c);
  const Eigen::Vector3d truth{1.7, 3.1, 0.9};
  const Eigen::VectorXd sigma = Eigen::VectorXd::Constant(5, 1e-3);
  const vlp::Fix fix = solver.solve(noiseless(solver.map(), truth), sigma);
  ASSERT_EQ(fix.status, vlp::FixStatus::ok) << fix.message;
  const Eigen::Matrix3d expected = fisher(solver.map(), truth, sigma, 3).inverse();
  EXPECT_TRUE(fix.covariance.isApprox(expected, 1e-9)) << fix.covariance << "\n" << expected;
}

// Fig. 3: ALSQ from a poor start converges on location "24" in a few tens of iterations.
TEST(PositionSolver, AlsqConvergesOnLocation24FromPoorStart) {
  const vlp::PositionSolver solver(vlp::paper_darkroom());
  const Eigen::Vector2d xy = paper_location(24);
  ASSERT_EQ(xy, Eigen::Vector2d(3.5, 4.5));
  const Eigen::Vector3d truth = at_receiver(solver.map(), xy.x(), xy.y());
  const vlp::Fix fix = solver.solve(noiseless(solver.map(), truth), {}, Eigen::Vector3d(2.5, 2.5, 0.0));
  ASSERT_EQ(fix.status, vlp::FixStatus::ok) << fix.message;
  EXPECT_LT((fix.position_m - truth).norm(), 1e-9);
  EXPECT_GE(fix.iterations, 5);
  EXPECT_LE(fix.iterations, 40);
}

TEST(PositionSolver, InitialGuessZIsIgnoredIn2D) {
  const vlp::PositionSolver solver(vlp::paper_darkroom());
  const Eigen::Vector3d truth = at_receiver(solver.map(), 1.2, 0.8);
  const vlp::Fix fix = solver.solve(noiseless(solver.map(), truth), {}, Eigen::Vector3d(1.0, 1.0, kNaN));
  ASSERT_EQ(fix.status, vlp::FixStatus::ok) << fix.message;
  EXPECT_LT((fix.position_m - truth).norm(), 1e-9);
  EXPECT_EQ(fix.position_m.z(), solver.map().receiver.height_m);
}

// ---------------------------------------------------------------------------------------

TEST(PositionSolver, CovarianceIsEq25AtTheSolution) {
  const vlp::PositionSolver solver(vlp::paper_darkroom());
  const Eigen::Vector3d truth = at_receiver(solver.map(), 1.3, 3.7);
  Eigen::VectorXd sigma(5);
  sigma << 1e-3, 2e-3, 0.5e-3, 3e-3, 1e-3;
  const vlp::Fix fix = solver.solve(noiseless(solver.map(), truth), sigma);
  ASSERT_EQ(fix.status, vlp::FixStatus::ok) << fix.message;
  const Eigen::Matrix2d expected = fisher(solver.map(), truth, sigma, 2).inverse();
  EXPECT_TRUE((fix.covariance.topLeftCorner<2, 2>().isApprox(expected, 1e-9)));
  EXPECT_EQ(fix.covariance.row(2).norm(), 0.0);
  EXPECT_EQ(fix.covariance.col(2).norm(), 0.0);
  EXPECT_NEAR(fix.chi2, 0.0, 1e-12);
  EXPECT_THAT(fix.used, testing::ElementsAre(0u, 1u, 2u, 3u, 4u));
  EXPECT_TRUE(fix.dropped.empty());
}

TEST(PositionSolver, UnusableSigmaEntriesMeanDefaultVariance) {
  vlp::AlsqConfig c;
  c.default_variance = 4e-6;
  const vlp::PositionSolver solver(vlp::paper_darkroom(), c);
  std::mt19937_64 rng(7);
  const Eigen::Vector3d truth = at_receiver(solver.map(), 2.9, 1.4);
  Eigen::VectorXd sigma(5);
  sigma << 1e-3, 2e-3, 1.5e-3, 3e-3, 1e-3;
  const Eigen::VectorXd z = noisy(solver.map(), truth, sigma, rng);
  Eigen::VectorXd odd = sigma;
  odd[1] = kNaN;
  odd[2] = 0.0;
  odd[3] = -1.0;
  odd[4] = kInf;
  Eigen::VectorXd replaced = sigma;
  // Squares that overflow or underflow (weights 0 or infinite) are unusable too.
  Eigen::VectorXd extreme = odd;
  extreme[2] = 1e-170;
  extreme[3] = 1e160;
  replaced.tail<4>().setConstant(std::sqrt(c.default_variance));
  const vlp::Fix a = solver.solve(z, odd);
  const vlp::Fix b = solver.solve(z, replaced);
  const vlp::Fix e = solver.solve(z, extreme);
  ASSERT_TRUE(a.ok() && b.ok() && e.ok()) << e.message;
  EXPECT_LT((a.position_m - b.position_m).norm(), 1e-12);
  EXPECT_LT((e.position_m - b.position_m).norm(), 1e-12);
  EXPECT_NEAR(a.hdop, b.hdop, 1e-12 * b.hdop);
  // No sigma at all is R = C_R I (Eq. 15).
  const vlp::Fix none = solver.solve(z);
  const vlp::Fix constant = solver.solve(z, Eigen::VectorXd::Constant(5, std::sqrt(c.default_variance)));
  EXPECT_LT((none.position_m - constant.position_m).norm(), 1e-12);
}

TEST(PositionSolver, LmAndAlsqAgreeOnNoisyData) {
  const vlp::PositionSolver alsq(vlp::paper_darkroom());
  const vlp::PositionSolver lm(vlp::paper_darkroom(), lm_config());
  std::mt19937_64 rng(11);
  const Eigen::VectorXd sigma = Eigen::VectorXd::Constant(5, 2e-4);
  for (int k = 1; k <= 25; ++k) {
    const Eigen::Vector2d xy = paper_location(k);
    const Eigen::VectorXd z = noisy(alsq.map(), at_receiver(alsq.map(), xy.x(), xy.y()), sigma, rng);
    const vlp::Fix a = alsq.solve(z, sigma);
    const vlp::Fix b = lm.solve(z, sigma);
    ASSERT_EQ(a.status, vlp::FixStatus::ok) << a.message;
    ASSERT_EQ(b.status, vlp::FixStatus::ok) << b.message;
    // Both stop at a 1e-10 m step; near their common minimum the misclosure cannot resolve
    // position much better than 1e-8 m (it is flat to rounding there).
    EXPECT_LT((a.position_m - b.position_m).norm(), 1e-8) << "location " << k;
    EXPECT_NEAR(a.hdop, b.hdop, 1e-6 * a.hdop);
    EXPECT_NEAR(a.chi2, b.chi2, 1e-9 * (1.0 + a.chi2));
  }
}

// ---------------------------------------------------------------------------------------

TEST(Hdop, LargerAtCornersThanAtCentre) {
  const vlp::PositionSolver solver(vlp::paper_darkroom());
  const auto hdop_at = [&](int location) {
    const Eigen::Vector2d xy = paper_location(location);
    const vlp::Fix fix = solver.solve(noiseless(solver.map(), at_receiver(solver.map(), xy.x(), xy.y())));
    EXPECT_TRUE(fix.ok()) << fix.message;
    return fix.hdop;
  };
  const double centre = hdop_at(13);
  ASSERT_TRUE(std::isfinite(centre));
  for (int corner : {1, 5, 21, 25}) EXPECT_GT(hdop_at(corner), centre) << "location " << corner;
}

// Eqs. 24-27 by hand on a small room with three LEDs and per-LED sigma (Eq. 22).
TEST(Hdop, MatchesEq27ByHand) {
  vlp::RoomMap map;
  map.name = "small";
  map.size_m = {3.0, 3.0, 2.5};
  map.receiver = {1.0, 1.0};
  map.leds = {{"A", {0.5, 0.5, 2.5}, 1000.0, 1.0, 1.0},
              {"B", {2.5, 0.8, 2.5}, 1500.0, 1.0, 1.0},
              {"C", {1.2, 2.6, 2.5}, 2000.0, 1.0, 1.0}};
  const vlp::PositionSolver solver(map);
  const double x = 1.4, y = 1.1;
  Eigen::Vector3d sigma{1e-3, 2e-3, 4e-3};
  const vlp::Fix fix = solver.solve(noiseless(map, at_receiver(map, x, y)), sigma);
  ASSERT_EQ(fix.status, vlp::FixStatus::ok) << fix.message;

  // Eq. 12 with m = M = 1: a = C h^2, b = 2.
  const double h = 1.5, a = h * h, b = 2.0;
  Eigen::Matrix<double, 3, 2> H;
  for (int i = 0; i < 3; ++i) {
    const double xi = map.leds[i].position_m.x(), yi = map.leds[i].position_m.y();
    const double q = (x - xi) * (x - xi) + (y - yi) * (y - yi) + h * h;
    H(i, 0) = a * -b * 2.0 * (x - xi) / std::pow(q, b + 1.0);
    H(i, 1) = a * -b * 2.0 * (y - yi) / std::pow(q, b + 1.0);
  }
  const double sigma2 = sigma.squaredNorm() / 3.0;  // variance factor: mean sigma_i^2
  const Eigen::Matrix3d Q_R = (sigma.array().square() / sigma2).matrix().asDiagonal();
  const Eigen::Matrix2d Q_P = (H.transpose() * Q_R.inverse() * H).inverse();  // Eq. 26
  EXPECT_NEAR(fix.hdop, std::sqrt(Q_P(0, 0) + Q_P(1, 1)), 1e-9 * fix.hdop);  // Eq. 27
  // Eq. 25: P = sigma^2 Q_P.
  EXPECT_TRUE((fix.covariance.topLeftCorner<2, 2>().isApprox(sigma2 * Q_P, 1e-9)));
  // Eq. 24: HDOP = sqrt(sigma_x^2 + sigma_y^2) / sigma.
  EXPECT_NEAR(fix.hdop, std::sqrt(fix.covariance.trace() / sigma2), 1e-9 * fix.hdop);
}

TEST(Hdop, IndependentOfOverallNoiseLevel) {
  // Eq. 25 alone: the share of the shadow hypotheses (AlsqConfig::shadow_probability),
  // whose posteriors follow the noise level, is not part of it.
  vlp::AlsqConfig c;
  c.shadow_probability = 0.0;
  const vlp::PositionSolver solver(vlp::paper_darkroom(), c);
  const Eigen::VectorXd z = noiseless(solver.map(), at_receiver(solver.map(), 1.5, 3.5));
  Eigen::VectorXd sigma(5);
  sigma << 1e-3, 2e-3, 0.5e-3, 3e-3, 1e-3;
  const vlp::Fix a = solver.solve(z, sigma);
  const vlp::Fix b = solver.solve(z, 10.0 * sigma);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NEAR(a.hdop, b.hdop, 1e-9 * a.hdop);
  EXPECT_NEAR(b.covariance.trace(), 100.0 * a.covariance.trace(), 1e-9 * b.covariance.trace());
}

// ---------------------------------------------------------------------------------------

double rmse(const vlp::PositionSolver& solver, const Eigen::Vector3d& truth, const Eigen::VectorXd& noise_sigma,
            const Eigen::VectorXd& solver_sigma, int trials, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  double sum = 0.0;
  for (int t = 0; t < trials; ++t) {
    const vlp::Fix fix = solver.solve(noisy(solver.map(), truth, noise_sigma, rng), solver_sigma);
    // Every estimate counts, an ambiguous one (a false alarm of the residual test) too.
    EXPECT_TRUE(fix.has_position()) << fix.message;
    sum += (fix.position_m - truth).head<2>().squaredNorm();
  }
  return std::sqrt(sum / trials);
}

// Eq. 22: weighting by the per-LED noise beats R = C_R I (Eq. 15) when the noise differs.
TEST(Weighting, AllanWeightsBeatIdentityWeights) {
  vlp::AlsqConfig c;
  c.reject_outliers = false;  // compare the estimators themselves
  const vlp::PositionSolver solver(vlp::paper_darkroom(), c);
  Eigen::VectorXd sigma(5);
  sigma << 1e-4, 8e-4, 2e-4, 0.5e-4, 5e-4;
  for (int k : {3, 7, 13, 19, 24}) {
    const Eigen::Vector2d xy = paper_location(k);
    const Eigen::Vector3d truth = at_receiver(solver.map(), xy.x(), xy.y());
    const double weighted = rmse(solver, truth, sigma, sigma, 2000, 100 + k);
    const double unweighted = rmse(solver, truth, sigma, {}, 2000, 100 + k);
    EXPECT_LT(weighted, unweighted) << "location " << k;
  }
}

// The weighted solution is efficient: its RMSE is close to the CRLB sqrt(tr(J^-1)). With
// 4000 trials the relative standard error of an RMSE estimate is below 1.2 %, so 10 % is
// a test of the estimator, not of luck; the noise is small enough for the bias to be tiny.
TEST(Weighting, WeightedRmseNearCrlb) {
  const vlp::PositionSolver solver(vlp::paper_darkroom());
  Eigen::VectorXd sigma(5);
  sigma << 1e-4, 4e-4, 2e-4, 0.5e-4, 3e-4;
  for (int k : {7, 13, 24}) {
    const Eigen::Vector2d xy = paper_location(k);
    const Eigen::Vector3d truth = at_receiver(solver.map(), xy.x(), xy.y());
    const double bound = std::sqrt(fisher(solver.map(), truth, sigma, 2).inverse().trace());
    const double r = rmse(solver, truth, sigma, sigma, 4000, 200 + k);
    EXPECT_NEAR(r / bound, 1.0, 0.10) << "location " << k << " rmse " << r << " crlb " << bound;
  }
}

// ---------------------------------------------------------------------------------------

// A blocked lamp (RSS scaled by 0.3) with 5 LEDs in view is found, dropped and the fix
// stays close to the truth. The noise is small enough that even the farthest LED's loss
// (0.7 of an RSS of about 3e-3) is many sigma.
TEST(Outliers, BlockedLedIsDropped) {
  std::mt19937_64 rng(3);
  const Eigen::VectorXd sigma = Eigen::VectorXd::Constant(5, 1e-4);
  for (vlp::SolverKind kind : {vlp::SolverKind::alsq, vlp::SolverKind::lm}) {
    vlp::AlsqConfig c;
    c.solver = kind;
    const vlp::PositionSolver solver(vlp::paper_darkroom(), c);
    for (int k : {1, 8, 13, 17, 24}) {
      for (std::size_t bad = 0; bad < 5; ++bad) {
        const Eigen::Vector2d xy = paper_location(k);
        const Eigen::Vector3d truth = at_receiver(solver.map(), xy.x(), xy.y());
        Eigen::VectorXd z = noisy(solver.map(), truth, sigma, rng);
        z[static_cast<Eigen::Index>(bad)] *= 0.3;
        const vlp::Fix fix = solver.solve(z, sigma);
        ASSERT_EQ(fix.status, vlp::FixStatus::outliers_dropped) << "location " << k << " LED " << bad << ": " << fix.message;
        EXPECT_THAT(fix.dropped, testing::ElementsAre(bad));
        EXPECT_EQ(fix.used.size(), 4u);
        EXPECT_THAT(fix.message, testing::HasSubstr(solver.map().leds[bad].id));
        // Close: within 5 standard deviations of the 4-LED fix (its Eq. 25 covariance).
        const double err = (fix.position_m - truth).norm();
        EXPECT_LT(err, 5.0 * std::sqrt(fix.covariance.trace())) << "location " << k << " LED " << bad;
      }
    }
  }
}

// The paper's locations that are not directly below an LED. Below an LED its gradient
// vanishes, so its residual is not absorbed linearly by the fix and the misclosure is not
// chi-square with n - 2 degrees of freedom there (the test then fires somewhat more often).
std::vector<Eigen::Vector2d> off_led_locations() {
  std::vector<Eigen::Vector2d> out;
  for (int k = 1; k <= 25; ++k)
    if (k != 1 && k != 5 && k != 13 && k != 21 && k != 25) out.push_back(paper_location(k));
  return out;
}

// Clean noisy data: the residual test drops LEDs at its configured false-alarm rate.
TEST(Outliers, FalseDropRateMatchesConfiguredProbability) {
  vlp::AlsqConfig c;
  c.outlier_probability = 0.05;
  const vlp::PositionSolver solver(vlp::paper_darkroom(), c);
  const Eigen::VectorXd sigma = Eigen::VectorXd::Constant(5, 2e-4);
  const auto locations = off_led_locations();
  std::mt19937_64 rng(5);
  const int trials = 5000;
  int drops = 0;
  for (int t = 0; t < trials; ++t) {
    const Eigen::Vector2d& xy = locations[t % locations.size()];
    const vlp::Fix fix = solver.solve(noisy(solver.map(), at_receiver(solver.map(), xy.x(), xy.y()), sigma, rng), sigma);
    // After a (false) drop the 4 LEDs left may fail the 5 % test again: inconsistent; or
    // leaving out another LED may pass it too: ambiguous.
    ASSERT_TRUE(fix.has_position() || (fix.status == vlp::FixStatus::inconsistent && !fix.dropped.empty()))
        << fix.message;
    drops += !fix.dropped.empty();
  }
  // Binomial(5000, 0.05): mean 250, sd 15.4; 4 sd either side.
  EXPECT_NEAR(drops, 250, 62);
}

TEST(Outliers, NoDropsOnCleanDataAtDefaultProbability) {
  const vlp::PositionSolver solver(vlp::paper_darkroom());
  const Eigen::VectorXd sigma = Eigen::VectorXd::Constant(5, 2e-4);
  std::mt19937_64 rng(9);
  int drops = 0;
  for (int t = 0; t < 2500; ++t) {
    const Eigen::Vector2d xy = paper_location(1 + t % 25);
    const vlp::Fix fix = solver.solve(noisy(solver.map(), at_receiver(solver.map(), xy.x(), xy.y()), sigma, rng), sigma);
    ASSERT_TRUE(fix.ok()) << fix.message;
    drops += fix.status == vlp::FixStatus::outliers_dropped;
  }
  // Expected about 0.25 false drops at p = 1e-4 (a little more below the LEDs); P(>= 4) < 1e-3.
  EXPECT_LE(drops, 3);
}

TEST(Outliers, DisabledRejectionKeepsEveryLed) {
  vlp::AlsqConfig c;
  c.reject_outliers = false;
  const vlp::PositionSolver solver(vlp::paper_darkroom(), c);
  const Eigen::VectorXd sigma = Eigen::VectorXd::Constant(5, 1e-3);
  Eigen::VectorXd z = noiseless(solver.map(), at_receiver(solver.map(), 2.0, 1.0));
  z[2] *= 0.3;
  const vlp::Fix fix = solver.solve(z, sigma);
  EXPECT_EQ(fix.status, vlp::FixStatus::ok);
  EXPECT_TRUE(fix.dropped.empty());
  EXPECT_EQ(fix.used.size(), 5u);
}

TEST(Outliers, InconsistentWithTooFewLedsIsReportedNotDropped) {
  const vlp::PositionSolver solver(vlp::paper_darkroom());
  const Eigen::VectorXd sigma = Eigen::VectorXd::Constant(5, 1e-3);
  Eigen::VectorXd z = noiseless(solver.map(), at_receiver(solver.map(), 2.0, 1.0));
  z[0] = z[1] = kNaN;
  z[2] *= 0.3;
  const vlp::Fix fix = solver.solve(z, sigma);
  // A fix that may be wrong says so: inconsistent, not ok.
  EXPECT_EQ(fix.status, vlp::FixStatus::inconsistent);
  EXPECT_FALSE(fix.ok());
  EXPECT_THAT(fix.message, testing::HasSubstr("too few LEDs to isolate"));
  EXPECT_GT(fix.chi2, vlp::chi_square_quantile(solver.config().outlier_probability, 1));
}

}  // namespace

// A room that is not the paper's (random_room(5, 2) of the evaluation module): five
// LEDs of unequal gains and orders, the receiver 5 cm from two walls in the corner
// beyond L3. L2 and L3 give two ranges whose circles also meet at the mirror image of
// the truth across the line L2-L3, just outside the room, and the far LEDs barely tell
// the two apart. The mirror's valley runs diagonally to the initial-guess grid: with
// four-neighbour grid minima every grid step along it was a "minimum", all the
// candidates were copies of that one basin, and these fixes ended there although the
// data fit the basin at the truth better. RSS vectors and Allan sigma recorded from
// the evaluation (vlp eval rooms, seed 1, room 2, location 31).
TEST(GlobalGuess, NoFixInAWrongBasinNearACorner) {
  vlp::RoomMap map;
  map.name = "random-5-2";
  map.size_m = {6.975765980256738, 4.810089743244939, 3.070292279241289};
  map.receiver = {1.2626585500577039, 1.126451832087203};
  map.leds = {
      {"L1", {0.82396429296038731, 0.93752560302435128, 3.0603272457157651}, 1000.0, 0.82650528640438536,
       1.5287643044782484},
      {"L2", {3.9235383381289317, 1.4943326912459829, 3.0570144448385266}, 1350.0, 1.0409277659950051,
       0.60143654013520187},
      {"L3", {5.8744991580850447, 1.064456077547411, 3.031914837888475}, 1700.0, 0.86875385377010694,
       0.6059356846966264},
      {"L4", {1.1040687251211505, 3.8736338718051417, 3.0375518803744099}, 2050.0, 1.3616998510284619,
       0.693017265275781},
      {"L5", {3.1861701128672739, 3.5360463668982169, 3.0344925764203299}, 2400.0, 1.9773113754386979,
       1.0072116392755999}};
  const Eigen::Vector3d truth = at_receiver(map, 6.9257659802567382, 0.05);
  Eigen::VectorXd sigma(5);
  sigma << 0.00036578044106881142, 0.00088464929937342627, 0.00038154372875011611, 0.00024708492533406741,
      0.0004812882107861423;
  std::vector<Eigen::VectorXd> recorded(4, Eigen::VectorXd(5));
  recorded[0] << 0.0033227597185665468, 0.0091637042246430992, 0.069282735166886572, 0.00030893439760353882,
      0.0011576569628894756;
  recorded[1] << 0.003869110441726901, 0.0082386017642887069, 0.069134938656530684, 0.00046239046794652216,
      0.0010375130850469084;
  recorded[2] << 0.003435618644842175, 0.0084905832514286413, 0.069079105519693859, 0.00073237578543893249,
      0.0013218904205692539;
  recorded[3] << 0.0030586801513327907, 0.0096958764501653156, 0.069138507765441184, 0.00021531505297426841,
      0.00076980046875515086;
  const vlp::PositionSolver solver(map);
  for (std::size_t k = 0; k < recorded.size(); ++k) {
    const vlp::Fix fix = solver.solve(recorded[k], sigma);
    const vlp::Fix near_truth = solver.solve(recorded[k], sigma, truth);
    ASSERT_EQ(fix.status, vlp::FixStatus::ok) << k << ": " << fix.message;
    ASSERT_EQ(near_truth.status, vlp::FixStatus::ok) << k << ": " << near_truth.message;
    // The deepest minimum is the one next to the truth (0.18 to 0.27 m from it; the
    // CRLB there is 0.17 m); the mirror's is 1.3 to 1.5 m away.
    EXPECT_LE(fix.chi2, near_truth.chi2 * (1.0 + 1e-9)) << k;
    EXPECT_LT((fix.position_m - truth).norm(), 0.5) << k << ": at " << fix.position_m.transpose();
  }
}

// A lamp dimmed to 70 %: where leaving out another LED passes the residual test as well,
// the fix names the suspects (the dimmed one among them) and its covariance spans the
// fits without each, so that it still holds the truth about as often as it claims.
TEST(Outliers, AmbiguousDropNamesItsSuspectsAndItsCovarianceHoldsTheTruth) {
  const vlp::PositionSolver solver(vlp::paper_darkroom());
  const Eigen::VectorXd sigma = (Eigen::VectorXd(5) << 0.0004, 0.001, 0.0002, 0.002, 0.0006).finished();
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(0.3, 4.7);
  int ambiguous = 0, named = 0, inside = 0;
  for (int t = 0; t < 4000; ++t) {
    const std::size_t led = static_cast<std::size_t>(t % 5);
    const Eigen::Vector3d truth = at_receiver(solver.map(), u(rng), u(rng));
    Eigen::VectorXd z = noisy(solver.map(), truth, sigma, rng);
    z[static_cast<Eigen::Index>(led)] *= 0.7;
    const vlp::Fix fix = solver.solve(z, sigma);
    if (fix.suspects.empty()) continue;
    ++ambiguous;
    EXPECT_EQ(fix.status, vlp::FixStatus::ambiguous) << fix.message;
    EXPECT_FALSE(fix.ok()) << fix.message;
    EXPECT_TRUE(fix.has_position()) << fix.message;
    named += std::find(fix.suspects.begin(), fix.suspects.end(), led) != fix.suspects.end();
    EXPECT_NE(std::find(fix.suspects.begin(), fix.suspects.end(), fix.dropped.at(0)), fix.suspects.end());
    EXPECT_NE(fix.message.find("not identifiable"), std::string::npos) << fix.message;
    const Eigen::Vector2d e = (fix.position_m - truth).head<2>();
    inside += e.dot(fix.covariance.topLeftCorner<2, 2>().ldlt().solve(e)) <= 5.991;  // chi-square 2 dof, 95 %
  }
  // When written: 1477 ambiguous drops, the dimmed LED a suspect on 1470; the truth
  // inside on 1395 (94 %), and on 1140 (77 %) with the covariance of the chosen fit alone.
  std::printf("%d ambiguous drops, the dimmed LED a suspect on %d; truth inside the 95 %% ellipse on %d\n", ambiguous,
              named, inside);
  ASSERT_GE(ambiguous, 100);
  EXPECT_GE(named, 0.99 * ambiguous);
  EXPECT_GE(inside, 0.9 * ambiguous);
}

// Two lamps dimmed to half: the fix drops LEDs one at a time, and two blocked lamps and
// a clear one can fit each other as well as the three clear ones; three clear LEDs in a
// line fit the truth and its mirror image equally. Where another set of as many LEDs
// passes the residual test too, or a mirror inside the room is likely, the fix is
// ambiguous, not ok. Before, all 1132 fixes that dropped two LEDs were ok, 430 of them
// more than 0.5 m off (309 of those had dropped a clear LED), and the truth was inside
// the 95 % ellipse of 742 (66 %).
TEST(Outliers, TwoDimmedLampsWhereAnotherSetPassesTooTheFixIsNotOk) {
  const vlp::PositionSolver solver(vlp::paper_darkroom());
  const Eigen::VectorXd sigma = (Eigen::VectorXd(5) << 0.0004, 0.001, 0.0002, 0.002, 0.0006).finished();
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> u(0.3, 4.7);
  int dropped_two = 0, ok = 0, ok_far = 0, ambiguous = 0, inside = 0;
  for (int t = 0; t < 4000; ++t) {
    const std::size_t a = static_cast<std::size_t>(t % 5), b = (a + 1 + static_cast<std::size_t>(t / 5) % 4) % 5;
    const Eigen::Vector3d truth = at_receiver(solver.map(), u(rng), u(rng));
    Eigen::VectorXd z = noisy(solver.map(), truth, sigma, rng);
    z[static_cast<Eigen::Index>(a)] *= 0.5;
    z[static_cast<Eigen::Index>(b)] *= 0.5;
    const vlp::Fix fix = solver.solve(z, sigma);
    if (fix.dropped.size() < 2 || !fix.has_position()) continue;
    ++dropped_two;
    const Eigen::Vector2d e = (fix.position_m - truth).head<2>();
    inside += e.dot(fix.covariance.topLeftCorner<2, 2>().ldlt().solve(e)) <= 5.991;  // chi-square 2 dof, 95 %
    if (fix.ok()) {
      ++ok;
      ok_far += e.norm() > 0.5;
    } else {
      ASSERT_EQ(fix.status, vlp::FixStatus::ambiguous) << fix.message;
      EXPECT_NE(fix.message.find("not identifiable"), std::string::npos) << fix.message;
      ++ambiguous;
    }
  }
  // When written: 1153 fixes dropped two LEDs, 845 ambiguous; none of the 308 ok more
  // than 0.5 m off; the truth inside the 95 % ellipse on 1011 (88 %).
  std::printf("%d fixes dropped two LEDs: %d ambiguous, %d ok (%d of them more than 0.5 m off); truth inside the "
              "95 %% ellipse on %d\n",
              dropped_two, ambiguous, ok, ok_far, inside);
  ASSERT_GE(dropped_two, 500);
  EXPECT_GE(ambiguous, dropped_two / 2);
  EXPECT_LE(ok_far, 0.01 * ok);
  EXPECT_GE(inside, 0.85 * dropped_two);
}

// One lamp of five in a partial shadow (10-50 % of its light), the tilt estimated: the
// fix of all five passes its test where the tilt lets the dimmed lamp fit, 0.5-1.8 m
// from the truth, with a covariance that put the truth 20 sd away. Read as shadowed, the
// dimmed lamp lets the other four fit the truth; weighed against "no shadow" at the
// prior shadow_probability, that hypothesis makes such a fix ambiguous and its
// covariance spans both. Without it (shadow_probability 0), the same frames: 108 of 2046
// ok fixes more than 0.5 m off, the truth inside the 95 % ellipse on 79 % of them; with
// it, when written, 12 of 1650 (some with an sd of 1-1.4 m) and 97 %. Of the clear
// frames 5 of 3000 read as shadowed, and 2923 are ok instead of 2928.
TEST(Outliers, ShadowedLampFittedWithTheTiltIsNotOk) {
  struct Tally {
    int frames = 0, ok = 0, ok_far = 0, far = 0, inside = 0, clear = 0, clear_ok = 0, clear_shadow = 0;
  };
  const auto run = [](double shadow_probability) {
    vlp::AlsqConfig c;
    c.estimate_tilt = true;
    c.shadow_probability = shadow_probability;
    const vlp::PositionSolver solver(vlp::paper_darkroom(), c);
    const Eigen::VectorXd sigma = (Eigen::VectorXd(5) << 0.0004, 0.001, 0.0002, 0.002, 0.0006).finished();
    std::mt19937_64 rng(23);
    std::uniform_real_distribution<double> u(0.3, 4.7), depth(0.1, 0.5);
    Tally n;
    for (int t = 0; t < 3000; ++t) {
      const Eigen::Vector3d truth = at_receiver(solver.map(), u(rng), u(rng));
      Eigen::VectorXd z = noisy(solver.map(), truth, sigma, rng);
      const vlp::Fix clear = solver.solve(z, sigma);
      ++n.clear;
      n.clear_ok += clear.ok();
      n.clear_shadow += clear.message.find("read as shadowed") != std::string::npos;
      z[t % 5] *= depth(rng);
      const vlp::Fix fix = solver.solve(z, sigma);
      if (!fix.has_position()) continue;
      ++n.frames;
      const Eigen::Vector2d e = (fix.position_m - truth).head<2>();
      n.far += e.norm() > 0.5;
      n.inside += e.dot(fix.covariance.topLeftCorner<2, 2>().ldlt().solve(e)) <= 5.991;  // chi-square 2 dof, 95 %
      if (!fix.ok()) continue;
      ++n.ok;
      n.ok_far += e.norm() > 0.5;
    }
    std::printf("shadow_probability %.2f: %d shadowed frames with a position, %d more than 0.5 m off, %d ok (%d of "
                "them that far off), truth inside the 95 %% ellipse on %d; %d clear frames, %d ok, %d read as "
                "shadowed\n",
                shadow_probability, n.frames, n.far, n.ok, n.ok_far, n.inside, n.clear, n.clear_ok, n.clear_shadow);
    return n;
  };
  const Tally before = run(0.0);
  const Tally now = run(vlp::AlsqConfig{}.shadow_probability);
  ASSERT_GE(before.ok_far, 20);  // the failure, on these frames
  EXPECT_LE(now.ok_far, 0.2 * before.ok_far);
  EXPECT_LE(now.ok_far, 0.01 * now.ok);
  EXPECT_GT(now.inside, before.inside);
  // Clear frames: the shadow's reading seldom fires, and costs few ok fixes.
  EXPECT_LE(now.clear_shadow, 0.005 * now.clear);
  EXPECT_GE(now.clear_ok, before.clear_ok - 0.005 * now.clear);
}

// With 12 LEDs in view and two blocked there are 65 other pairs to leave out: the fix
// tries the 20 that put back one LED of its pair, then 44 of the 45 that put back both,
// and says that the rest were not.
TEST(Outliers, ManyLedsTheOtherSetsNotTriedAreNamed) {
  vlp::RoomMap map;
  map.name = "grid-12";
  map.size_m = {6.0, 4.5, 3.0};
  map.receiver = {1.0, 1.0};
  for (int i = 0; i < 12; ++i)
    map.leds.push_back({"L" + std::to_string(i + 1), {0.75 + 1.5 * (i % 4), 0.75 + 1.5 * (i / 4), 3.0},
                        1000.0 + 100.0 * i, 1.0, 1.0});
  const vlp::PositionSolver solver(map);
  const Eigen::VectorXd sigma = Eigen::VectorXd::Constant(12, 1e-4);
  const Eigen::Vector3d truth = at_receiver(map, 2.6, 2.1);
  Eigen::VectorXd z = noiseless(map, truth);
  z[5] *= 0.3;  // L6 and L7, the two nearest
  z[6] *= 0.3;
  const vlp::Fix fix = solver.solve(z, sigma);
  ASSERT_EQ(fix.status, vlp::FixStatus::outliers_dropped) << fix.message;
  EXPECT_THAT(fix.dropped, testing::UnorderedElementsAre(5u, 6u));
  EXPECT_THAT(fix.message,
              testing::HasSubstr("64 other sets of 2 LEDs left out tried, none passes; the rest were not"));
  EXPECT_LT((fix.position_m - truth).norm(), 1e-6);
}

namespace {

struct SharedGainRun {
  int not_ok = 0;
  double mean_error_m = 0.0;
  double inside_95 = 0.0;  // share of fixes whose 95 % ellipse holds the truth
  Eigen::VectorXd normalised_residual2;  // per LED, mean of v^2 / (r R_ii)
};

// Frames in the paper room whose five readings share a gain error (sigma 10 %: the
// receiver's, the supply's) besides their own 1 %.
SharedGainRun shared_gain_run(double common_gain_sigma, std::uint64_t seed) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::AlsqConfig c;
  c.common_gain_sigma = common_gain_sigma;
  const vlp::PositionSolver solver(map, c);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> u(0.5, 4.5);
  const double chi2_95 = -2.0 * std::log(0.05);  // 2 dof
  SharedGainRun out;
  out.normalised_residual2 = Eigen::VectorXd::Zero(5);
  Eigen::VectorXd counted = Eigen::VectorXd::Zero(5);
  constexpr int kFrames = 2000;
  for (int k = 0; k < kFrames; ++k) {
    const Eigen::Vector3d p = at_receiver(map, u(rng), u(rng));
    const double gain = std::exp(0.1 * n01(rng));
    Eigen::VectorXd z = noiseless(map, p) * gain, sigma(5);
    for (Eigen::Index i = 0; i < 5; ++i) {
      z[i] *= 1.0 + 0.01 * n01(rng);
      // Without the common gain in the fix, its share counted in each LED's own sigma.
      sigma[i] = z[i] * (common_gain_sigma > 0.0 ? 0.01 : std::hypot(0.01, 0.1));
    }
    const vlp::Fix f = solver.solve(z, sigma);
    out.not_ok += !f.ok();
    const Eigen::Vector2d e = f.position_m.head<2>() - p.head<2>();
    out.mean_error_m += e.norm() / kFrames;
    out.inside_95 += (e.dot(f.covariance.topLeftCorner<2, 2>().ldlt().solve(e)) <= chi2_95) / double(kFrames);
    for (Eigen::Index i = 0; i < 5; ++i)
      if (f.redundancy[i] > 0.05) {
        out.normalised_residual2[i] += f.residual[i] * f.residual[i] / (f.redundancy[i] * sigma[i] * sigma[i]);
        counted[i] += 1.0;
      }
  }
  out.normalised_residual2.array() /= counted.array();
  return out;
}

}  // namespace

// Issue 6 (noise_model.hpp): an error all LEDs share, weighted as if each LED had its own,
// biases the fix; as the fix's common-gain unknown it is taken up, the covariance
// still holds the truth as often as it claims, and the residuals and redundancy numbers
// the online model-error estimate uses still satisfy E[v^2] = r R.
TEST(SharedModelError, CommonGainInTheFixTakesUpWhatAllLedsShare) {
  const SharedGainRun apart = shared_gain_run(0.0, 41);
  const SharedGainRun common = shared_gain_run(0.1, 41);
  std::printf("mean error: per-LED sigma %.4f m, common gain %.4f m; inside the 95%% ellipse %.3f; "
              "not ok %d and %d of 2000\n",
              apart.mean_error_m, common.mean_error_m, common.inside_95, apart.not_ok, common.not_ok);
  EXPECT_LT(common.mean_error_m, 0.5 * apart.mean_error_m);
  // The residual test sees R as it is: few false drops (1e-4 configured; up to 0.5 %
  // allowed for the linearisation about the measured RSS).
  EXPECT_LE(common.not_ok, 10);
  EXPECT_NEAR(common.inside_95, 0.95, 0.015);
  for (Eigen::Index i = 0; i < 5; ++i) {
    std::printf("LED%ld: mean v^2 / (r R) %.3f\n", static_cast<long>(i + 1), common.normalised_residual2[i]);
    EXPECT_NEAR(common.normalised_residual2[i], 1.0, 0.1);
  }
}

TEST(SharedModelError, CommonGainSigmaIsValidated) {
  vlp::AlsqConfig c;
  c.common_gain_sigma = -0.1;
  EXPECT_THROW(c.validate(), vlp::ConfigError);
  c.common_gain_sigma = kNaN;
  EXPECT_THROW(c.validate(), vlp::ConfigError);
  c.common_gain_sigma = 1.0;
  EXPECT_THROW(c.validate(), vlp::ConfigError);
}

// A receiver the map says is pitched (a known mount) and whose tilt is estimated: the
// prior is about the map's tilt, so noiseless RSS at that tilt give it back exactly
// (a prior about level pulled the fix several centimetres off).
TEST(PositionSolver, TiltIsEstimatedAboutTheMapsKnownTilt) {
  vlp::RoomMap map = vlp::paper_darkroom();
  map.receiver.normal = vlp::roll_pitch_normal(0.0, 8.0 * std::numbers::pi / 180.0);
  const Eigen::Vector2d slopes(map.receiver.normal.x() / map.receiver.normal.z(),
                               map.receiver.normal.y() / map.receiver.normal.z());
  vlp::AlsqConfig c;
  c.estimate_tilt = true;
  c.tilt_prior_sigma = 0.02;
  const vlp::PositionSolver solver(map, c);
  for (double x = 1.0; x < 4.5; x += 0.7)
    for (double y = 1.0; y < 4.5; y += 0.7) {
      const Eigen::Vector3d p = at_receiver(map, x, y);
      Eigen::VectorXd z(5);
      for (Eigen::Index i = 0; i < 5; ++i)
        z[i] = vlp::rss(map.leds[static_cast<std::size_t>(i)], map.receiver.lambertian_order, p, map.receiver.normal);
      const vlp::Fix f = solver.solve(z, Eigen::VectorXd::Constant(5, 0.01));
      ASSERT_TRUE(f.ok()) << f.message;
      EXPECT_LT((f.position_m.head<2>() - p.head<2>()).norm(), 1e-6) << x << ", " << y;
      EXPECT_LT((f.tilt - slopes).norm(), 1e-6) << x << ", " << y;
    }
}

// The fix's tilt prior is the tracker's. A receiver that tilts as much as that prior
// says (slopes of sd EkfConfig::tilt_sigma, a cart or a hand) gets fixes whose ellipse
// holds the truth about as often as it claims. Under the former prior of 0.05 it held
// 87 % (rmse 0.11 m against 0.08 m).
TEST(PositionSolver, TiltPriorIsTheTrackersAndHoldsTiltsOfThatSpread) {
  const vlp::AlsqConfig defaults;
  const double tilt_sigma = vlp::EkfConfig{}.tilt_sigma;
  EXPECT_EQ(defaults.tilt_prior_sigma, tilt_sigma);
  const vlp::RoomMap map = vlp::paper_darkroom();
  vlp::AlsqConfig c;
  c.estimate_tilt = true;
  const vlp::PositionSolver solver(map, c);
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> place(0.5, 4.5);
  int fixes = 0, inside = 0;
  for (int k = 0; k < 1000; ++k) {
    const Eigen::Vector3d p = at_receiver(map, place(rng), place(rng));
    const Eigen::Vector3d normal = Eigen::Vector3d(tilt_sigma * n01(rng), tilt_sigma * n01(rng), 1.0).normalized();
    Eigen::VectorXd z(5), sigma(5);
    for (Eigen::Index i = 0; i < 5; ++i) {
      const double P = vlp::rss(map.leds[static_cast<std::size_t>(i)], map.receiver.lambertian_order, p, normal);
      sigma[i] = 0.01 * P;
      z[i] = P + sigma[i] * n01(rng);
    }
    const vlp::Fix f = solver.solve(z, sigma);
    ASSERT_TRUE(f.has_position()) << f.message;
    ++fixes;
    inside += inside_95(f, p);
  }
  // 1000 fixes: the binomial sd of a 95 % rate is 0.7 %.
  EXPECT_GE(inside, 0.92 * fixes) << inside << " of " << fixes;
}

// Eq. 25 takes R as right; on real data R holds the model error only in part. Where the
// residuals spread wider than R says, the covariance widens by the a posteriori variance
// factor chi2 / dof. Paper room, 5 LEDs (3 degrees of freedom): with R right the 95 %
// ellipse holds the truth about 95 % of the time; with the noise twice what R says,
// Eq. 25's held it 52 % of the time, the widened one 80 %.
TEST(PositionSolver, CovarianceWidensWhereTheResidualsExceedR) {
  const vlp::RoomMap map = vlp::paper_darkroom();
  const vlp::PositionSolver solver(map);
  const auto coverage = [&](double noise_over_r) {
    std::mt19937 rng(3);
    std::normal_distribution<double> n01;
    std::uniform_real_distribution<double> place(0.5, 4.5);
    int fixes = 0, inside = 0;
    for (int k = 0; k < 2000; ++k) {
      const Eigen::Vector3d p = at_receiver(map, place(rng), place(rng));
      Eigen::VectorXd z = noiseless(map, p), sigma = 0.01 * z;
      for (Eigen::Index i = 0; i < z.size(); ++i) z[i] += noise_over_r * sigma[i] * n01(rng);
      const vlp::Fix f = solver.solve(z, sigma);
      if (!f.ok()) continue;
      ++fixes;
      inside += inside_95(f, p);
    }
    return static_cast<double>(inside) / fixes;
  };
  // 2000 fixes: the binomial sd of a 95 % rate is 0.5 %.
  const double right = coverage(1.0), twice = coverage(2.0);
  std::printf("truth inside the 95 %% ellipse: R right %.3f, noise twice R %.3f\n", right, twice);
  EXPECT_GE(right, 0.93);
  EXPECT_LE(right, 0.975);
  EXPECT_GE(twice, 0.75);
}
