#include "vlp/calibrate.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "vlp/config_error.hpp"
#include "vlp/lambertian.hpp"
#include "vlp/map.hpp"
#include "vlp/noise_model.hpp"


namespace {

// A survey of the paper room whose true LEDs differ from the map's nominal ones: gains
// 0.7-1.3x, orders off, LED2 moved by 10 cm. RSS with 1 % multiplicative noise on a
// 0.5 m grid; blocked readings (x 0.2) on a few rows.
struct Truth {
  vlp::RoomMap nominal = vlp::paper_darkroom();
  vlp::RoomMap real = vlp::paper_darkroom();
  Truth() {
    const double gains[] = {0.7, 1.3, 1.1, 0.85, 1.2};
    const double orders[] = {1.0, 1.3, 0.9, 1.1, 1.0};
    for (std::size_t i = 0; i < 5; ++i) {
      real.leds[i].gain = gains[i];
      real.leds[i].lambertian_order = orders[i];
    }
    real.leds[1].position_m.x() -= 0.1;
  }
};

std::vector<vlp::SurveyRow> survey(const vlp::RoomMap& real, double blocked_fraction, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 0.01);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<vlp::SurveyRow> rows;
  for (double x = 0.25; x < 5.0; x += 0.5) {
    for (double y = 0.25; y < 5.0; y += 0.5) {
      vlp::SurveyRow r;
      r.position_m = {x, y, real.receiver.height_m};
      r.rss.resize(5);
      for (std::size_t i = 0; i < 5; ++i) {
        double p = vlp::rss(real.leds[i], real.receiver.lambertian_order, r.position_m) * (1.0 + g(rng));
        if (u(rng) < blocked_fraction) p *= 0.2;
        r.rss[static_cast<Eigen::Index>(i)] = p;
      }
      rows.push_back(r);
    }
  }
  return rows;
}

TEST(CalibrationConfig, RejectsBadFields) {
  EXPECT_NO_THROW(vlp::CalibrationConfig{}.validate());
  vlp::CalibrationConfig c;
  c.folds = 1;
  EXPECT_THROW(c.validate(), vlp::ConfigError);
  c = {};
  c.survey_tilt_sigma = -1.0;
  EXPECT_THROW(c.validate(), vlp::ConfigError);
}

TEST(Calibrate, GainsRecoveredWithTheirStandardErrors) {
  Truth t;
  for (auto& led : t.real.leds) led.lambertian_order = 1.0;  // only the gains are off
  t.real.leds[1].position_m = t.nominal.leds[1].position_m;
  const vlp::Calibration cal = vlp::calibrate(t.nominal, survey(t.real, 0.0, 1), {});
  ASSERT_TRUE(cal.ok) << cal.message;
  for (std::size_t i = 0; i < 5; ++i) {
    const vlp::LedFit& f = cal.leds[i];
    ASSERT_TRUE(f.fitted) << f.message;
    std::printf("%s: gain %.4f +- %.4f (true %.2f), model error %.4f\n", f.id.c_str(), f.gain, f.gain_se,
                t.real.leds[i].gain, f.model_error);
    EXPECT_GT(f.gain_se, 0.0);
    EXPECT_LT(std::abs(f.gain - t.real.leds[i].gain), 4.0 * f.gain_se) << f.id;
    EXPECT_DOUBLE_EQ(cal.map.leds[i].gain, f.gain);
    // The 1 % noise is the whole model error once the gain is right.
    EXPECT_NEAR(f.model_error, 0.01, 0.003) << f.id;
    EXPECT_DOUBLE_EQ(cal.map.leds[i].model_error, f.model_error);
  }
}

TEST(Calibrate, BlockedReadingsGetNoWeight) {
  Truth t;
  for (auto& led : t.real.leds) led.lambertian_order = 1.0;
  t.real.leds[1].position_m = t.nominal.leds[1].position_m;
  const vlp::Calibration cal = vlp::calibrate(t.nominal, survey(t.real, 0.08, 2), {});
  ASSERT_TRUE(cal.ok) << cal.message;
  for (std::size_t i = 0; i < 5; ++i) {
    const vlp::LedFit& f = cal.leds[i];
    EXPECT_GT(f.rejected, 0u) << f.id;
    EXPECT_LT(std::abs(f.gain / t.real.leds[i].gain - 1.0), 0.01) << f.id;
    EXPECT_LT(f.model_error, 0.02) << f.id;  // the blocked readings are not model error
  }
}

TEST(Calibrate, GainOnlyLeavesTheModelErrorOfWrongOrdersAndPositions) {
  // With orders and a position off, a gain alone cannot fit: the cross-validated model
  // error says so, and fitting gain, order and position removes it.
  Truth t;
  const std::vector<vlp::SurveyRow> rows = survey(t.real, 0.0, 3);
  const vlp::Calibration gain_only = vlp::calibrate(t.nominal, rows, {});
  vlp::CalibrationConfig full;
  full.fit_order = true;
  full.fit_position = true;
  const vlp::Calibration all = vlp::calibrate(t.nominal, rows, full);
  ASSERT_TRUE(gain_only.ok && all.ok) << gain_only.message << all.message;
  for (std::size_t i = 0; i < 5; ++i) {
    std::printf("%s: model error gain only %.4f, gain+order+position %.4f; order %.3f +- %.3f (true %.2f)\n",
                all.leds[i].id.c_str(), gain_only.leds[i].model_error, all.leds[i].model_error, all.leds[i].order,
                all.leds[i].order_se, t.real.leds[i].lambertian_order);
    EXPECT_LT(all.leds[i].model_error, 0.013);
    EXPECT_LT(std::abs(all.leds[i].order - t.real.leds[i].lambertian_order), 4.0 * all.leds[i].order_se + 1e-9);
  }
  EXPECT_GT(gain_only.leds[1].model_error, 2.0 * all.leds[1].model_error);  // LED2: moved and order 1.3
  EXPECT_LT((all.leds[1].position_xy - t.real.leds[1].position_m.head<2>()).norm(), 0.02);
}

// A cart drives the paper room in a serpentine (headings 0 and pi along its rows, pi/2
// between them) with its receiver tilted 0.1 (about 6 degrees) to its right, fixed to
// the cart: the world tilt of each row is that tilt turned by the heading.
std::vector<vlp::SurveyRow> cart_survey(const vlp::RoomMap& real, const Eigen::Vector2d& cart_tilt, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 0.01);
  std::vector<vlp::SurveyRow> rows;
  bool forward = true;
  for (double y = 0.5; y < 5.0; y += 1.0, forward = !forward) {
    const double heading = forward ? 0.0 : std::acos(-1.0);
    for (int k = 0; k < 18; ++k) {
      const double x = forward ? 0.25 + 0.25 * k : 4.5 - 0.25 * k;
      vlp::SurveyRow r;
      r.position_m = {x, y, real.receiver.height_m};
      const Eigen::Vector2d w = Eigen::Rotation2Dd(heading).toRotationMatrix() * cart_tilt;
      const Eigen::Vector3d n = vlp::slope_normal(w.x(), w.y());
      r.rss.resize(5);
      for (std::size_t i = 0; i < 5; ++i)
        r.rss[static_cast<Eigen::Index>(i)] =
            vlp::rss(real.leds[i], real.receiver.lambertian_order, r.position_m, n) * (1.0 + g(rng));
      r.carrier = 0;
      r.heading_rad = heading;
      rows.push_back(r);
    }
  }
  return rows;
}

TEST(Calibrate, CarrierTiltTurnsWithTheHeading) {
  Truth t;
  for (auto& led : t.real.leds) led.lambertian_order = 1.0;  // only the gains are off
  t.real.leds[1].position_m = t.nominal.leds[1].position_m;
  const Eigen::Vector2d cart_tilt(0.0, 0.1);
  const std::vector<vlp::SurveyRow> rows = cart_survey(t.real, cart_tilt, 7);
  vlp::CalibrationConfig c;
  c.survey_tilt_sigma = 0.2;
  const vlp::Calibration cart = vlp::calibrate(t.nominal, rows, c);
  ASSERT_TRUE(cart.ok) << cart.message;
  // The same rows taken as level (on no carrier, no tilt of their own): the tilt's error
  // lands in the gains.
  std::vector<vlp::SurveyRow> level_rows = rows;
  for (vlp::SurveyRow& r : level_rows) r.carrier = -1;
  const vlp::Calibration level = vlp::calibrate(t.nominal, level_rows, {});
  ASSERT_TRUE(level.ok) << level.message;
  double worst_cart = 0.0, worst_level = 0.0;
  for (std::size_t i = 0; i < 5; ++i) {
    const double truth = t.real.leds[i].gain;
    worst_cart = std::max(worst_cart, std::abs(cart.leds[i].gain / truth - 1.0));
    worst_level = std::max(worst_level, std::abs(level.leds[i].gain / truth - 1.0));
    EXPECT_NEAR(cart.leds[i].model_error, 0.01, 0.004) << cart.leds[i].id;  // the noise alone
  }
  std::printf("worst gain error: carrier tilt %.4f, level %.4f\n", worst_cart, worst_level);
  EXPECT_LT(worst_cart, 0.01);
  EXPECT_GT(worst_level, 2.0 * worst_cart);
  // A carrier's tilt is fitted whatever survey_tilt_sigma (it only sets the prior of
  // rows on no carrier).
  const vlp::Calibration cart0 = vlp::calibrate(t.nominal, rows, {});
  ASSERT_EQ(cart0.carrier_tilt.count(0), 1u);
  EXPECT_LT((cart0.carrier_tilt.at(0) - cart_tilt).norm(), 0.01);
  // Every row's tilt is the cart's, turned by the row's heading.
  ASSERT_EQ(cart.row_tilt.size(), rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const Eigen::Vector2d w = Eigen::Rotation2Dd(rows[r].heading_rad).toRotationMatrix() * cart_tilt;
    EXPECT_LT((cart.row_tilt[r] - w).norm(), 0.01) << "row " << r;
  }
}

TEST(Calibrate, LedNeverSeenIsReportedNotFitted) {
  Truth t;
  std::vector<vlp::SurveyRow> rows = survey(t.real, 0.0, 4);
  for (auto& r : rows) r.rss[3] = std::numeric_limits<double>::quiet_NaN();
  const vlp::Calibration cal = vlp::calibrate(t.nominal, rows, {});
  EXPECT_FALSE(cal.leds[3].fitted);
  EXPECT_FALSE(cal.leds[3].message.empty());
  EXPECT_DOUBLE_EQ(cal.map.leds[3].gain, t.nominal.leds[3].gain);  // left as it was
  EXPECT_TRUE(cal.leds[0].fitted);
}

// A survey whose truth is not where the RSS was read (its z 6.25 m off, as a survey in
// another frame): a fitted model error of 100 % or more is no calibration. It was
// written into the map, which then did not read back.
TEST(Calibrate, ModelErrorOfAHundredPercentOrMoreIsNotACalibration) {
  Truth t;
  std::vector<vlp::SurveyRow> rows = survey(t.real, 0.0, 5);
  for (auto& r : rows) r.position_m.z() = -5.0;
  const vlp::Calibration cal = vlp::calibrate(t.nominal, rows, {});
  EXPECT_FALSE(cal.ok) << cal.message;
  std::size_t refused = 0;
  for (std::size_t i = 0; i < 5; ++i) {
    const vlp::LedFit& f = cal.leds[i];
    if (f.fitted) {
      EXPECT_LT(f.model_error, 1.0) << f.id;
    } else {
      ++refused;
      EXPECT_NE(f.message.find("the survey does not fit"), std::string::npos) << f.id << ": " << f.message;
      EXPECT_DOUBLE_EQ(cal.map.leds[i].gain, t.nominal.leds[i].gain) << f.id;  // left as it was
    }
  }
  EXPECT_GT(refused, 0u);
  EXPECT_NO_THROW(vlp::parse_map(vlp::format_map(cal.map), "calibrated.toml"));
}

TEST(FormatMap, CalibratedMapReadsBackTheSame) {
  Truth t;
  vlp::CalibrationConfig full;
  full.fit_order = full.fit_position = full.fit_axis = true;
  const vlp::Calibration cal = vlp::calibrate(t.nominal, survey(t.real, 0.0, 5), full);
  ASSERT_TRUE(cal.ok) << cal.message;
  const std::string text = vlp::format_map(cal.map, "# calibrated", {});
  const vlp::RoomMap back = vlp::parse_map(text, "calibrated.toml");
  ASSERT_EQ(back.leds.size(), cal.map.leds.size());
  for (std::size_t i = 0; i < back.leds.size(); ++i) {
    EXPECT_EQ(back.leds[i].id, cal.map.leds[i].id);
    EXPECT_EQ(back.leds[i].position_m, cal.map.leds[i].position_m);
    EXPECT_EQ(back.leds[i].gain, cal.map.leds[i].gain);
    EXPECT_EQ(back.leds[i].lambertian_order, cal.map.leds[i].lambertian_order);
    EXPECT_LT((back.leds[i].axis - cal.map.leds[i].axis).norm(), 1e-15);
    EXPECT_EQ(back.leds[i].model_error, cal.map.leds[i].model_error);
  }
  EXPECT_EQ(back.receiver.model_gain_error, cal.map.receiver.model_gain_error);
  EXPECT_EQ(back.receiver.model_tilt_error, cal.map.receiver.model_tilt_error);
  EXPECT_EQ(back.size_m, cal.map.size_m);
  EXPECT_EQ(back.receiver.height_m, cal.map.receiver.height_m);
}

}  // namespace

// The cart itself tilts (its accelerometer tells by how much, row by row) and the
// receiver sits on it with a mounting tilt of its own: the carrier fit finds the mounting.
TEST(Calibrate, CarrierTiltIsTheMountingOnTopOfTheMeasuredTilt) {
  Truth t;
  for (auto& led : t.real.leds) led.lambertian_order = 1.0;
  t.real.leds[1].position_m = t.nominal.leds[1].position_m;
  const Eigen::Vector2d mount(0.04, -0.07);
  std::vector<vlp::SurveyRow> rows = cart_survey(t.real, Eigen::Vector2d::Zero(), 8);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(0.0, 0.05);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (auto& r : rows) {
    r.carrier_slopes = {g(rng), g(rng)};  // the floor under the cart
    const Eigen::Vector2d w = Eigen::Rotation2Dd(r.heading_rad).toRotationMatrix() * (r.carrier_slopes + mount);
    const Eigen::Vector3d n = vlp::slope_normal(w.x(), w.y());
    for (std::size_t i = 0; i < 5; ++i)
      r.rss[static_cast<Eigen::Index>(i)] =
          vlp::rss(t.real.leds[i], t.real.receiver.lambertian_order, r.position_m, n) * (1.0 + noise(rng));
  }
  vlp::CalibrationConfig c;
  c.survey_tilt_sigma = 0.2;
  const vlp::Calibration cal = vlp::calibrate(t.nominal, rows, c);
  ASSERT_TRUE(cal.ok) << cal.message;
  ASSERT_EQ(cal.carrier_tilt.count(0), 1u);
  const Eigen::Vector2d m = cal.carrier_tilt.at(0);
  std::printf("mounting fitted (%.4f, %.4f), true (%.4f, %.4f)\n", m.x(), m.y(), mount.x(), mount.y());
  EXPECT_LT((m - mount).norm(), 0.005);
  for (std::size_t i = 0; i < 5; ++i)
    EXPECT_LT(std::abs(cal.leds[i].gain / t.real.leds[i].gain - 1.0), 0.01) << cal.leds[i].id;
}

// A photodiode whose angular response is cos^0.7 (phi), not cos: fitting gains alone
// leaves that in the model error; fitting the receiver's order with them finds it
// (within its standard error) and the model error falls to the survey's 1 % noise.
TEST(Calibrate, ReceiverOrderFoundWithTheGains) {
  Truth t;
  for (auto& led : t.real.leds) led.lambertian_order = 1.0;
  t.real.leds[1].position_m = t.nominal.leds[1].position_m;
  t.real.receiver.lambertian_order = 0.7;
  const std::vector<vlp::SurveyRow> rows = survey(t.real, 0.05, 5);
  const vlp::Calibration gain_only = vlp::calibrate(t.nominal, rows, {});
  vlp::CalibrationConfig c;
  c.fit_receiver_order = true;
  const vlp::Calibration cal = vlp::calibrate(t.nominal, rows, c);
  ASSERT_TRUE(gain_only.ok && cal.ok) << gain_only.message << cal.message;
  std::printf("receiver order %.4f +- %.4f (true 0.7)\n", cal.receiver_order, cal.receiver_order_se);
  EXPECT_GT(cal.receiver_order_se, 0.0);
  EXPECT_LT(std::abs(cal.receiver_order - 0.7), 4.0 * cal.receiver_order_se + 1e-3);
  EXPECT_DOUBLE_EQ(cal.map.receiver.lambertian_order, cal.receiver_order);
  EXPECT_TRUE(std::isnan(gain_only.receiver_order));
  EXPECT_DOUBLE_EQ(gain_only.map.receiver.lambertian_order, 1.0);
  for (std::size_t i = 0; i < 5; ++i) {
    std::printf("%s: model error gain only %.4f, gain + receiver order %.4f\n", cal.leds[i].id.c_str(),
                gain_only.leds[i].model_error, cal.leds[i].model_error);
    EXPECT_LT(cal.leds[i].model_error, 0.013) << cal.leds[i].id;
    EXPECT_GT(gain_only.leds[i].model_error, 1.5 * cal.leds[i].model_error) << cal.leds[i].id;
    EXPECT_LT(std::abs(cal.leds[i].gain / t.real.leds[i].gain - 1.0), 0.02) << cal.leds[i].id;
  }
  // The calibrated map, written and read back, carries the order.
  const vlp::RoomMap back = vlp::parse_map(vlp::format_map(cal.map, "test", {}), "back.toml");
  EXPECT_DOUBLE_EQ(back.receiver.lambertian_order, cal.receiver_order);
  // Three rows determine no LED, so no order either: said, the map's kept, not ok.
  const vlp::Calibration few = vlp::calibrate(t.nominal, {rows.begin(), rows.begin() + 3}, c);
  EXPECT_FALSE(few.ok);
  EXPECT_TRUE(std::isnan(few.receiver_order) && std::isnan(few.receiver_order_se));
  EXPECT_DOUBLE_EQ(few.map.receiver.lambertian_order, 1.0);
  EXPECT_NE(few.message.find("receiver order"), std::string::npos) << few.message;
}

// Under downward LEDs a level receiver sees phi = theta: the LEDs' orders and the
// receiver's trade off exactly, so fitting both is refused; so is a bad range.
TEST(CalibrationConfig, ReceiverOrderWithLedOrdersIsRefused) {
  vlp::CalibrationConfig c;
  c.fit_receiver_order = true;
  EXPECT_NO_THROW(c.validate());
  c.fit_order = true;
  try {
    c.validate();
    ADD_FAILURE() << "receiver and LED orders accepted together";
  } catch (const vlp::ConfigError& e) {
    EXPECT_EQ(e.key(), "fit");
  }
  c = {};
  c.receiver_order_range = {1.0, 0.5};
  EXPECT_THROW(c.validate(), vlp::ConfigError);
  c.receiver_order_range = {0.0, 2.0};
  EXPECT_THROW(c.validate(), vlp::ConfigError);
}

// Two recordings of one room whose lamps read 6 % apart (LED3 brighter in the second):
// blocks within the recordings see little of it, a calibration used on another recording
// meets all of it. With the rows' recordings given, the model error is cross-validated
// recording by recording and holds that difference.
TEST(Calibrate, ModelErrorAcrossRecordingsHoldsTheirDifference) {
  Truth t;
  for (auto& led : t.real.leds) led.lambertian_order = 1.0;
  t.real.leds[1].position_m = t.nominal.leds[1].position_m;
  vlp::RoomMap second = t.real;
  second.leds[2].gain *= 1.06;
  std::vector<vlp::SurveyRow> rows = survey(t.real, 0.0, 6);
  for (vlp::SurveyRow& r : rows) r.recording = 0;
  for (vlp::SurveyRow r : survey(second, 0.0, 7)) {
    r.recording = 1;
    rows.push_back(r);
  }
  std::vector<vlp::SurveyRow> unlabelled = rows;
  for (vlp::SurveyRow& r : unlabelled) r.recording = -1;
  const vlp::Calibration by_block = vlp::calibrate(t.nominal, unlabelled, {});
  const vlp::Calibration by_recording = vlp::calibrate(t.nominal, rows, {});
  ASSERT_TRUE(by_block.ok && by_recording.ok);
  std::printf("LED3 model error: contiguous blocks %.4f, by recording %.4f\n", by_block.leds[2].model_error,
              by_recording.leds[2].model_error);
  // Predicted from the other recording, each is 6 % off (plus the 1 % noise).
  EXPECT_NEAR(by_recording.leds[2].model_error, std::hypot(0.06, 0.01), 0.01);
  EXPECT_LT(by_block.leds[2].model_error, 0.8 * by_recording.leds[2].model_error);
  for (const std::size_t i : {0u, 1u, 3u, 4u}) EXPECT_LT(by_recording.leds[i].model_error, 0.013);
}

namespace {

// The paper room surveyed on a 0.5 m grid where each row's readings share a gain error
// (sigma 5 %, the receiver's or the supply's) and a tilt of the receiver (sigma 0.04 in
// each slope, about 2 degrees), besides each reading's own 1 %.
std::vector<vlp::SurveyRow> shared_error_survey(const vlp::RoomMap& real, double gain_sigma, double tilt_sigma,
                                                std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  std::vector<vlp::SurveyRow> rows;
  for (int pass = 0; pass < 2; ++pass)
    for (double x = 0.25; x < 5.0; x += 0.5)
      for (double y = 0.25; y < 5.0; y += 0.5) {
        vlp::SurveyRow r;
        r.position_m = {x, y, real.receiver.height_m};
        const double gain = std::exp(gain_sigma * n01(rng));
        const Eigen::Vector3d n = vlp::slope_normal(tilt_sigma * n01(rng), tilt_sigma * n01(rng));
        r.rss.resize(5);
        for (std::size_t i = 0; i < 5; ++i)
          r.rss[static_cast<Eigen::Index>(i)] =
              gain * vlp::rss(real.leds[i], real.receiver.lambertian_order, r.position_m, n) * (1.0 + 0.01 * n01(rng));
        rows.push_back(r);
      }
  return rows;
}

// Gains alone off: calibrated on such a survey.
vlp::Calibration shared_error_calibration(double gain_sigma, double tilt_sigma, std::uint64_t seed) {
  Truth t;
  for (auto& led : t.real.leds) led.lambertian_order = 1.0;
  t.real.leds[1].position_m = t.nominal.leds[1].position_m;
  return vlp::calibrate(t.nominal, shared_error_survey(t.real, gain_sigma, tilt_sigma, seed), {});
}

}  // namespace

// Issue 6: the model error's parts that the LEDs share are measured apart from each LED's
// own. Taken per LED, the shared gain and tilt would read as 5-15 % for every LED.
TEST(Calibrate, SharedGainAndTiltAreMeasuredApartFromEachLedsOwn) {
  const vlp::Calibration cal = shared_error_calibration(0.05, 0.04, 8);
  ASSERT_TRUE(cal.ok) << cal.message;
  std::printf("shared gain %.4f (true 0.05), tilt %.4f (true 0.04); %s\n", cal.model_gain_error, cal.model_tilt_error,
              cal.model_error_message.c_str());
  EXPECT_NEAR(cal.model_gain_error, 0.05, 0.01);
  EXPECT_NEAR(cal.model_tilt_error, 0.04, 0.008);
  EXPECT_DOUBLE_EQ(cal.map.receiver.model_gain_error, cal.model_gain_error);
  EXPECT_DOUBLE_EQ(cal.map.receiver.model_tilt_error, cal.model_tilt_error);
  // With three shared unknowns per row of five readings, each LED's own part is weakly
  // determined (0.007-0.016 on 800 rows); together they are the 1 %, none takes up the
  // shared parts, and none falls to 0 (which would weight its LED without bound: the
  // estimate is kept at least at its standard error; LED4 came out at 1e-4 before).
  double sum2 = 0.0;
  for (std::size_t i = 0; i < 5; ++i) {
    std::printf("%s: own model error %.4f (true 0.01)\n", cal.leds[i].id.c_str(), cal.leds[i].model_error);
    EXPECT_LT(cal.leds[i].model_error, 0.025) << cal.leds[i].id;
    EXPECT_GT(cal.leds[i].model_error, 0.004) << cal.leds[i].id;
    sum2 += cal.leds[i].model_error * cal.leds[i].model_error;
  }
  EXPECT_NEAR(std::sqrt(sum2 / 5.0), 0.01, 0.004);
}

TEST(Calibrate, NoSharedErrorWhereTheSurveyHasNone) {
  const vlp::Calibration cal = shared_error_calibration(0.0, 0.0, 9);
  ASSERT_TRUE(cal.ok) << cal.message;
  std::printf("shared gain %.4f, tilt %.4f\n", cal.model_gain_error, cal.model_tilt_error);
  EXPECT_LT(cal.model_gain_error, 0.004);
  EXPECT_LT(cal.model_tilt_error, 0.004);
}

TEST(ModelErrorComponents, TooFewRowsSayWhy) {
  const vlp::ModelErrorComponents none = vlp::estimate_model_error_components({}, 5);
  EXPECT_FALSE(none.ok);
  EXPECT_NE(none.message.find("too few"), std::string::npos) << none.message;
  EXPECT_EQ(none.led.size(), 5);
  EXPECT_TRUE(none.led.array().isNaN().all());
  // Rows of the wrong size are left out, not read out of bounds.
  vlp::ModelResidualRow wrong{Eigen::VectorXd::Zero(3), Eigen::Matrix<double, Eigen::Dynamic, 2>::Zero(3, 2)};
  EXPECT_FALSE(vlp::estimate_model_error_components(std::vector<vlp::ModelResidualRow>(50, wrong), 5).ok);
}

// Rows that cannot separate the parts (one reading each), or whose errors are no model's
// (a factor e^2 either way): the components come out in range, or not at all, never as
// values a map cannot hold.
TEST(ModelErrorComponents, UndeterminedOrWildRowsGiveNoComponentsOutOfRange) {
  std::mt19937_64 rng(12);
  std::normal_distribution<double> n01;
  for (const double scale : {0.05, 2.0}) {
    for (const bool single : {true, false}) {
      std::vector<vlp::ModelResidualRow> rows;
      for (int k = 0; k < 200; ++k) {
        vlp::ModelResidualRow r{Eigen::VectorXd::Constant(5, std::nan("")),
                                Eigen::Matrix<double, Eigen::Dynamic, 2>::Constant(5, 2, 0.3)};
        for (Eigen::Index i = 0; i < 5; ++i)
          if (!single || i == k % 5) r.z[i] = scale * n01(rng);
        rows.push_back(r);
      }
      const vlp::ModelErrorComponents c = vlp::estimate_model_error_components(rows, 5);
      std::printf("scale %.2f, %s: ok %d gain %.3f tilt %.3f; %s\n", scale, single ? "one reading a row" : "five",
                  c.ok, c.gain, c.tilt, c.message.c_str());
      if (!c.ok) {
        EXPECT_FALSE(c.message.empty());
        continue;
      }
      EXPECT_TRUE(c.gain >= 0.0 && c.gain < 1.0);
      EXPECT_TRUE(c.tilt >= 0.0 && c.tilt < 1.0);
      for (const double e : c.led) EXPECT_TRUE(std::isnan(e) || (e > 0.0 && e < 1.0)) << e;
    }
  }
}
