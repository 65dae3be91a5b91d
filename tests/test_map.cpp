#include "vlp/map.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace {

using ::testing::HasSubstr;

// A valid three-LED map; the tests below edit single lines of it (line numbers matter).
const char* const kBase =
    "# test map\n"                           // 1
    "[room]\n"                               // 2
    "name = \"test-room\"\n"                 // 3
    "size_m = [6.0, 4.0, 3.0]\n"             // 4
    "\n"                                     // 5
    "[receiver]\n"                           // 6
    "height_m = 1.0\n"                       // 7
    "lambertian_order = 1.0\n"               // 8
    "\n"                                     // 9
    "[[led]]\n"                              // 10
    "id = \"A\"\n"                           // 11
    "position_m = [1.0, 1.0, 2.9]\n"         // 12
    "frequency_hz = 1500.0\n"                // 13
    "lambertian_order = 1.0\n"               // 14
    "gain = 1.0\n"                           // 15
    "\n"                                     // 16
    "[[led]]\n"                              // 17
    "id = \"B\"\n"                           // 18
    "position_m = [5.0, 1.0, 2.9]\n"         // 19
    "frequency_hz = 1800.0\n"                // 20
    "lambertian_order = 2.0\n"               // 21
    "gain = 0.5\n"                           // 22
    "\n"                                     // 23
    "[[led]]\n"                              // 24
    "id = \"C\"\n"                           // 25
    "position_m = [3.0, 3.0, 2.9]\n"         // 26
    "frequency_hz = 2120.0\n"                // 27
    "lambertian_order = 1.5\n"               // 28
    "gain = 2\n";                            // 29

const char* const kFile = "rooms/test.toml";

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::string join(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}

// kBase with 1-based line n replaced (an empty replacement keeps the numbering).
std::string with_line(int n, const std::string& replacement, std::string text = kBase) {
  auto lines = lines_of(text);
  lines.at(static_cast<std::size_t>(n - 1)) = replacement;
  return join(lines);
}

std::string without_lines(int first, int last, std::string text = kBase) {
  for (int n = first; n <= last; ++n) text = with_line(n, "", text);
  return text;
}

// Parsing must fail with a ConfigError naming the file, the line and the key.
void expect_error(const std::string& text, int line, const std::string& key,
                  const std::string& fragment, const vlp::MapRules& rules = {}) {
  try {
    vlp::parse_map(text, kFile, rules);
    ADD_FAILURE() << "accepted a bad map; expected an error at line " << line << " key " << key;
  } catch (const vlp::ConfigError& e) {
    EXPECT_EQ(e.file(), kFile);
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), key) << e.what();
    const std::string what = e.what();
    EXPECT_THAT(what, HasSubstr(std::string(kFile) + ":" + std::to_string(line) + ":"));
    if (!key.empty()) EXPECT_THAT(what, HasSubstr("'" + key + "'"));
    EXPECT_THAT(what, HasSubstr(fragment));
  }
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Writes a map back as TOML, exactly (17 significant digits), for round trips.
std::string to_toml(const vlp::RoomMap& m) {
  std::ostringstream s;
  s << std::setprecision(std::numeric_limits<double>::max_digits10);
  const auto vec = [&](const Eigen::Vector3d& v) {
    s << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]\n";
  };
  s << "[room]\nname = \"" << m.name << "\"\nsize_m = ";
  vec(m.size_m);
  s << "[receiver]\nheight_m = " << m.receiver.height_m
    << "\nlambertian_order = " << m.receiver.lambertian_order << "\n";
  for (const auto& l : m.leds) {
    s << "[[led]]\nid = \"" << l.id << "\"\nposition_m = ";
    vec(l.position_m);
    if (l.frequency_hz != 0.0) s << "frequency_hz = " << l.frequency_hz << "\n";  // 0: not given
    s << "lambertian_order = " << l.lambertian_order << "\ngain = " << l.gain << "\n";
  }
  return s.str();
}

void expect_same_map(const vlp::RoomMap& a, const vlp::RoomMap& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.size_m, b.size_m);
  EXPECT_EQ(a.receiver.height_m, b.receiver.height_m);
  EXPECT_EQ(a.receiver.lambertian_order, b.receiver.lambertian_order);
  ASSERT_EQ(a.leds.size(), b.leds.size());
  for (std::size_t i = 0; i < a.leds.size(); ++i) {
    SCOPED_TRACE(a.leds[i].id);
    EXPECT_EQ(a.leds[i].id, b.leds[i].id);
    EXPECT_EQ(a.leds[i].position_m, b.leds[i].position_m);
    EXPECT_EQ(a.leds[i].frequency_hz, b.leds[i].frequency_hz);
    EXPECT_EQ(a.leds[i].lambertian_order, b.leds[i].lambertian_order);
    EXPECT_EQ(a.leds[i].gain, b.leds[i].gain);
  }
}

// ---- good maps ----

TEST(MapParse, ReadsEveryField) {
  const vlp::RoomMap m = vlp::parse_map(kBase, kFile);
  EXPECT_EQ(m.name, "test-room");
  EXPECT_EQ(m.size_m, Eigen::Vector3d(6.0, 4.0, 3.0));
  EXPECT_EQ(m.receiver.height_m, 1.0);
  EXPECT_EQ(m.receiver.lambertian_order, 1.0);
  ASSERT_EQ(m.leds.size(), 3u);
  EXPECT_EQ(m.leds[1].id, "B");
  EXPECT_EQ(m.leds[1].position_m, Eigen::Vector3d(5.0, 1.0, 2.9));
  EXPECT_EQ(m.leds[1].frequency_hz, 1800.0);
  EXPECT_EQ(m.leds[1].lambertian_order, 2.0);
  EXPECT_EQ(m.leds[1].gain, 0.5);
  EXPECT_EQ(m.leds[2].gain, 2.0);  // written as the integer 2
  EXPECT_EQ(m.find("C"), 2u);
}

TEST(MapParse, AcceptsIntegersForFloatsAndIgnoresUnknownKeys) {
  std::string text = with_line(4, "size_m = [6, 4, 3]");
  text = with_line(5, "comment = \"extra keys are fine\"", text);
  text = with_line(16, "colour = \"warm white\"", text);
  const vlp::RoomMap m = vlp::parse_map(text, kFile);
  EXPECT_EQ(m.size_m, Eigen::Vector3d(6.0, 4.0, 3.0));
  EXPECT_EQ(m.leds.size(), 3u);
}

TEST(MapParse, LedsOnTheRoomBoundaryAreInside) {
  std::string text = with_line(12, "position_m = [0.0, 0.0, 3.0]");
  text = with_line(19, "position_m = [6.0, 4.0, 3.0]", text);
  const vlp::RoomMap m = vlp::parse_map(text, kFile);
  EXPECT_EQ(m.leds[0].position_m, Eigen::Vector3d(0.0, 0.0, 3.0));
  EXPECT_EQ(m.leds[1].position_m, Eigen::Vector3d(6.0, 4.0, 3.0));
}

TEST(MapParse, SingleLedIsEnoughForAMap) {
  const vlp::RoomMap m = vlp::parse_map(without_lines(17, 29), kFile);
  ASSERT_EQ(m.leds.size(), 1u);
  EXPECT_EQ(m.leds[0].id, "A");
}

// Only demodulation needs a frequency: a map for solving recorded RSS may leave it out.
TEST(MapParse, FrequencyIsOptional) {
  const vlp::RoomMap m = vlp::parse_map(with_line(20, ""), kFile);
  ASSERT_EQ(m.leds.size(), 3u);
  EXPECT_EQ(m.leds[1].frequency_hz, 0.0);  // not given
  EXPECT_EQ(m.leds[1].lambertian_order, 2.0);
  EXPECT_EQ(m.leds[1].gain, 0.5);
  EXPECT_EQ(m.leds[0].frequency_hz, 1500.0);
  EXPECT_EQ(m.leds[2].frequency_hz, 2120.0);
  expect_same_map(vlp::parse_map(to_toml(m), "round-trip"), m);

  // None given: the separation rules have nothing to check, whatever the sample rate.
  const std::string none = with_line(27, "", with_line(20, "", with_line(13, "")));
  vlp::MapRules rules;
  rules.sample_rate_hz = 100.0;
  rules.min_separation_hz = 1000.0;
  const vlp::RoomMap m0 = vlp::parse_map(none, kFile, rules);
  for (const auto& led : m0.leds) EXPECT_EQ(led.frequency_hz, 0.0) << led.id;
}

TEST(MapParse, SeparationRulesApplyAmongTheLedsThatGiveAFrequency) {
  // Without B, C at 1530 Hz is still 30 Hz from A and rejected, naming A's line.
  const std::string text = with_line(27, "frequency_hz = 1530.0", with_line(20, ""));
  expect_error(text, 27, "led[2].frequency_hz", "LED 'A' at line 13");
  // B without a frequency conflicts with nothing: C at B's old 1800 Hz is fine.
  EXPECT_NO_THROW(vlp::parse_map(with_line(27, "frequency_hz = 1800.0", with_line(20, "")), kFile));
  // A given frequency is still checked in full.
  expect_error(with_line(20, "frequency_hz = 0.0"), 20, "led[1].frequency_hz", "must be > 0");
  expect_error(with_line(20, "frequency_hz = \"fast\""), 20, "led[1].frequency_hz",
               "must be a number");
}

TEST(MapErrors, DemodulationRequiresEveryFrequency) {
  vlp::MapRules rules;
  rules.require_frequency = true;
  EXPECT_NO_THROW(vlp::parse_map(kBase, kFile, rules));
  // Named at the LED's [[led]] line, with its id and the key.
  expect_error(with_line(20, ""), 17, "led[1].frequency_hz",
               "LED 'B': frequency_hz is required to demodulate", rules);
  expect_error(with_line(13, ""), 10, "led[0].frequency_hz",
               "LED 'A': frequency_hz is required to demodulate", rules);
}

TEST(MapParse, PaperFileIsTheBuiltInDarkroom) {
  const std::string path = std::string(VLP_SOURCE_DIR) + "/deploy/maps/paper-darkroom.toml";
  expect_same_map(vlp::parse_map(read_file(path), path), vlp::paper_darkroom());
}

TEST(MapParse, PaperFrequenciesPassAtTheDefaultRules) {
  // Closest pair: 2 x 2572 = 5144 Hz against LED2's 5000 Hz, 144 Hz apart.
  const vlp::RoomMap paper = vlp::paper_darkroom();
  EXPECT_NO_THROW(vlp::parse_map(to_toml(paper), kFile));
  vlp::MapRules rules;
  rules.min_separation_hz = 144.0;  // "closer than": exactly 144 Hz still separates
  EXPECT_NO_THROW(vlp::parse_map(to_toml(paper), kFile, rules));
  rules.min_separation_hz = 145.0;
  try {
    vlp::parse_map(to_toml(paper), kFile, rules);
    ADD_FAILURE() << "144 Hz apart accepted at a 145 Hz separation";
  } catch (const vlp::ConfigError& e) {
    // LED3 is checked against the earlier LED2 when it is read.
    EXPECT_EQ(e.key(), "led[2].frequency_hz");
    EXPECT_THAT(std::string(e.what()),
                HasSubstr("the 2nd harmonic of LED 'LED3' (aliased to 5144 Hz) and LED 'LED2'"));
  }
}

TEST(MapParse, ShippedMapsRoundTrip) {
  for (const char* rel : {"deploy/maps/paper-darkroom.toml", "tests/data/maps/office-12.toml",
                          "tests/data/maps/corridor-4.toml", "tests/data/maps/hall-16.toml"}) {
    SCOPED_TRACE(rel);
    const std::string path = std::string(VLP_SOURCE_DIR) + "/" + rel;
    const vlp::RoomMap m = vlp::parse_map(read_file(path), path);
    expect_same_map(vlp::parse_map(to_toml(m), "round-trip"), m);
  }
}

TEST(MapParse, NonPaperMapsHaveTheAdvertisedVariety) {
  const auto load = [](const char* name) {
    const std::string path = std::string(VLP_SOURCE_DIR) + "/tests/data/maps/" + name;
    return vlp::parse_map(read_file(path), path);
  };
  const vlp::RoomMap office = load("office-12.toml");
  const vlp::RoomMap corridor = load("corridor-4.toml");
  const vlp::RoomMap hall = load("hall-16.toml");
  EXPECT_EQ(office.leds.size(), 12u);
  EXPECT_EQ(corridor.leds.size(), 4u);
  EXPECT_EQ(hall.leds.size(), 16u);
  for (const vlp::RoomMap* m : {&office, &hall}) {
    SCOPED_TRACE(m->name);
    bool unequal_gain = false, unequal_order = false;
    for (const auto& l : m->leds) {
      unequal_gain |= l.gain != m->leds[0].gain;
      unequal_order |= l.lambertian_order != m->leds[0].lambertian_order;
    }
    EXPECT_TRUE(unequal_gain);
    EXPECT_TRUE(unequal_order);
    EXPECT_NE(m->receiver.lambertian_order, 1.0);
  }
}

// ---- bad input: one test per kind of error ----

TEST(MapErrors, TomlSyntaxErrorReportsItsLine) {
  expect_error(with_line(13, "frequency_hz = = 1500.0"), 13, "", "TOML syntax error");
  expect_error(with_line(16, "gain = 3.0"), 16, "", "TOML syntax error");  // redefined key
}

TEST(MapErrors, MissingTablesAndKeys) {
  expect_error(without_lines(2, 4), 1, "room", "missing required key");
  expect_error(without_lines(6, 8), 1, "receiver", "missing required key");
  expect_error(with_line(3, ""), 2, "room.name", "missing required key");
  expect_error(with_line(4, ""), 2, "room.size_m", "missing required key");
  expect_error(with_line(7, ""), 6, "receiver.height_m", "missing required key");
  expect_error(with_line(8, ""), 6, "receiver.lambertian_order", "missing required key");
  expect_error(with_line(25, ""), 24, "led[2].id", "missing required key");
  expect_error(with_line(19, ""), 17, "led[1].position_m", "missing required key");
  expect_error(with_line(21, ""), 17, "led[1].lambertian_order", "missing required key");
  expect_error(with_line(22, ""), 17, "led[1].gain", "missing required key");
}

TEST(MapErrors, WrongTypes) {
  expect_error(with_line(3, "name = 5"), 3, "room.name", "must be a string, got an integer");
  expect_error(with_line(13, "frequency_hz = \"1500\""), 13, "led[0].frequency_hz",
               "must be a number, got a string");
  expect_error(with_line(15, "gain = true"), 15, "led[0].gain", "must be a number, got a boolean");
  expect_error(with_line(4, "size_m = [6.0, false, 3.0]"), 4, "room.size_m[1]",
               "must be a number, got a boolean");
  expect_error(with_line(12, "position_m = 1.0"), 12, "led[0].position_m",
               "must be an array, got a float");
  // A root key must come before the first table: prepend it (line 3), drop [receiver].
  expect_error("#\n\nreceiver = 1\n" + without_lines(6, 8), 3, "receiver",
               "must be a table, got an integer");
  expect_error(with_line(11, "id = 7"), 11, "led[0].id", "must be a string");
}

TEST(MapErrors, EmptyStrings) {
  expect_error(with_line(3, "name = \"\""), 3, "room.name", "must not be empty");
  expect_error(with_line(18, "id = \"\""), 18, "led[1].id", "must not be empty");
}

// An id the topics cannot carry, or one that names an RSS CSV column of its own ("t" took
// the time column's cells as that LED's RSS).
TEST(MapErrors, LedIdsOutsideTheIdSetOrNamingACsvColumn) {
  for (const char* id : {"a b", "a,b", "a#b", "a\\tb", "LED\\u00e9", "x/y"})
    expect_error(with_line(18, std::string("id = \"") + id + "\""), 18, "led[1].id",
                 "characters of [A-Za-z0-9_.:-], got '");
  expect_error(with_line(18, "id = \"" + std::string(33, 'L') + "\""), 18, "led[1].id", "1..32 characters");
  EXPECT_NO_THROW(vlp::parse_map(with_line(18, "id = \"" + std::string(32, 'L') + "\""), kFile));
  EXPECT_NO_THROW(vlp::parse_map(with_line(18, "id = \"lamp-2.north:3_b\""), kFile));
  for (const char* id : {"t", "heading_deg", "true_x_m", "true_anything", "sigma_A"})
    expect_error(with_line(18, std::string("id = \"") + id + "\""), 18, "led[1].id", "an RSS CSV column's name");
}

TEST(MapErrors, NonFiniteValues) {
  expect_error(with_line(13, "frequency_hz = nan"), 13, "led[0].frequency_hz", "must be finite");
  expect_error(with_line(22, "gain = inf"), 22, "led[1].gain", "must be finite");
  expect_error(with_line(4, "size_m = [6.0, -inf, 3.0]"), 4, "room.size_m[1]", "must be finite");
  expect_error(with_line(19, "position_m = [nan, 1.0, 2.9]"), 19, "led[1].position_m[0]",
               "must be finite");
}

TEST(MapErrors, NonPositiveValues) {
  expect_error(with_line(4, "size_m = [6.0, 4.0, 0.0]"), 4, "room.size_m[2]", "must be > 0");
  expect_error(with_line(7, "height_m = -1.0"), 7, "receiver.height_m", "must be > 0");
  expect_error(with_line(8, "lambertian_order = 0"), 8, "receiver.lambertian_order",
               "must be > 0");
  expect_error(with_line(14, "lambertian_order = -1.0"), 14, "led[0].lambertian_order",
               "must be > 0");
  expect_error(with_line(22, "gain = 0.0"), 22, "led[1].gain", "must be > 0");
  expect_error(with_line(27, "frequency_hz = -2120.0"), 27, "led[2].frequency_hz",
               "must be > 0");
}

TEST(MapErrors, RoomLargerThanAKilometre) {
  expect_error(with_line(4, "size_m = [1e5, 4.0, 3.0]"), 4, "room.size_m", "longer than 1000 m");
}

TEST(MapErrors, ArraysOfTheWrongLength) {
  expect_error(with_line(4, "size_m = [6.0, 4.0]"), 4, "room.size_m",
               "must have 3 elements, got 2");
  expect_error(with_line(26, "position_m = [3.0, 3.0, 2.9, 1.0]"), 26, "led[2].position_m",
               "must have 3 elements, got 4");
}

TEST(MapErrors, FewerThanOneLed) {
  expect_error(without_lines(10, 29), 1, "led", "missing required key");
  // Root keys go before the first table, so these land on line 3.
  expect_error("#\n\nled = []\n" + without_lines(10, 29), 3, "led",
               "needs at least one [[led]]");
  expect_error("#\n\nled = [1, 2]\n" + without_lines(10, 29), 3, "led",
               "must be an array of [[led]] tables, got an array");
  expect_error("#\n\nled = 4\n" + without_lines(10, 29), 3, "led",
               "must be an array of [[led]] tables, got an integer");
}

TEST(MapErrors, DuplicateIdNamesBothLines) {
  expect_error(with_line(25, "id = \"A\""), 25, "led[2].id", "first defined at line 11");
}

TEST(MapErrors, LedNotAboveTheReceiver) {
  expect_error(with_line(19, "position_m = [5.0, 1.0, 1.0]"), 19, "led[1].position_m",
               "not above the receiver height");
  expect_error(with_line(19, "position_m = [5.0, 1.0, 0.5]"), 19, "led[1].position_m",
               "not above the receiver height");
}

TEST(MapErrors, LedOutsideTheRoom) {
  expect_error(with_line(12, "position_m = [6.01, 1.0, 2.9]"), 12, "led[0].position_m",
               "outside the room");
  expect_error(with_line(12, "position_m = [1.0, -0.1, 2.9]"), 12, "led[0].position_m",
               "outside the room");
  expect_error(with_line(12, "position_m = [1.0, 1.0, 3.1]"), 12, "led[0].position_m",
               "outside the room");
}

TEST(MapErrors, ReceiverHeightOutsideTheRoom) {
  expect_error(with_line(7, "height_m = 3.0"), 7, "receiver.height_m",
               "must be below the room height");
  expect_error(with_line(7, "height_m = 0.0"), 7, "receiver.height_m", "must be > 0");
}

TEST(MapErrors, FundamentalsTooClose) {
  // B at 1530 Hz is 30 Hz from A: blamed on the later LED, naming the earlier one's line.
  expect_error(with_line(20, "frequency_hz = 1530.0"), 20, "led[1].frequency_hz",
               "LED 'A' at line 13");
  expect_error(with_line(20, "frequency_hz = 1530.0"), 20, "led[1].frequency_hz",
               "30 Hz apart");
}

TEST(MapErrors, FundamentalOnAnotherLedsHarmonic) {
  // C at 3010 Hz is 10 Hz from A's 2nd harmonic (3000 Hz).
  expect_error(with_line(27, "frequency_hz = 3010.0"), 27, "led[2].frequency_hz",
               "2nd harmonic of LED 'A'");
  // B at 750 Hz puts its own 2nd harmonic on A's fundamental.
  expect_error(with_line(20, "frequency_hz = 750.0"), 20, "led[1].frequency_hz",
               "the 2nd harmonic of LED 'B'");
}

TEST(MapErrors, HarmonicFoldedAboutTheSampleRate) {
  // 15 x 2100 = 31500 Hz aliases to 33000 - 31500 = 1500 Hz, A's fundamental.
  const std::string text = with_line(27, "frequency_hz = 2600.0", with_line(20, "frequency_hz = 2100.0"));
  expect_error(text, 20, "led[1].frequency_hz", "15th harmonic of LED 'B' (aliased to 1500 Hz)");
  vlp::MapRules rules;
  rules.harmonics = 14;  // the 15th harmonic is no longer considered
  EXPECT_NO_THROW(vlp::parse_map(text, kFile, rules));
}

TEST(MapErrors, OwnHarmonicFoldedOntoItsFundamental) {
  // At 30 kHz the 5th harmonic of 5 kHz (25 kHz) folds back onto 5 kHz itself.
  vlp::MapRules rules;
  rules.sample_rate_hz = 30000.0;
  expect_error(with_line(27, "frequency_hz = 5000.0"), 27, "led[2].frequency_hz",
               "5th harmonic of LED 'C' folds to 5000 Hz", rules);
}

TEST(MapErrors, FrequencyAtNyquistOrNearDc) {
  expect_error(with_line(27, "frequency_hz = 16500.0"), 27, "led[2].frequency_hz",
               "at or above the Nyquist frequency 16500 Hz");
  expect_error(with_line(27, "frequency_hz = 20000.0"), 27, "led[2].frequency_hz",
               "at or above the Nyquist frequency");
  expect_error(with_line(13, "frequency_hz = 30.0"), 13, "led[0].frequency_hz",
               "of DC (ambient light)");
  vlp::MapRules rules;
  rules.sample_rate_hz = 4000.0;
  rules.harmonics = 1;  // at 4 kHz A's own 7th harmonic folds onto A: isolate the Nyquist check
  expect_error(kBase, 27, "led[2].frequency_hz", "Nyquist frequency 2000 Hz", rules);
}

TEST(MapErrors, BadRulesAreRejected) {
  const auto bad = [](vlp::MapRules r, const std::string& key) {
    try {
      vlp::parse_map(kBase, kFile, r);
      ADD_FAILURE() << key;
    } catch (const vlp::ConfigError& e) {
      EXPECT_EQ(e.file(), "MapRules");
      EXPECT_EQ(e.key(), key);
    }
  };
  vlp::MapRules r;
  r.sample_rate_hz = 0.0;
  bad(r, "sample_rate_hz");
  r = {};
  r.sample_rate_hz = std::numeric_limits<double>::quiet_NaN();
  bad(r, "sample_rate_hz");
  r = {};
  r.min_separation_hz = -1.0;
  bad(r, "min_separation_hz");
  r = {};
  r.harmonics = 0;
  bad(r, "harmonics");
}

TEST(MapFind, FindsByIdOrNothing) {
  const vlp::RoomMap m = vlp::paper_darkroom();
  EXPECT_EQ(m.find("LED1"), 0u);
  EXPECT_EQ(m.find("LED5"), 4u);
  EXPECT_FALSE(m.find("LED6").has_value());
}

// [room] frame_id: the ROS 2 frame of the positions (vlp-ros2), "map" when absent.
TEST(MapFrameId, DefaultsToMapAndIsRead) {
  EXPECT_EQ(vlp::parse_map(kBase, kFile).frame_id, "map");
  EXPECT_EQ(vlp::paper_darkroom().frame_id, "map");
  EXPECT_EQ(vlp::parse_map(with_line(5, "frame_id = \"building_2/floor-3.lab\""), kFile).frame_id,
            "building_2/floor-3.lab");
}

TEST(MapFrameId, RejectsWhatTf2Rejects) {
  expect_error(with_line(5, "frame_id = \"\""), 5, "room.frame_id", "must not be empty");
  expect_error(with_line(5, "frame_id = 3"), 5, "room.frame_id", "must be a string");
  expect_error(with_line(5, "frame_id = \"/map\""), 5, "room.frame_id", "not starting with '/'");
  expect_error(with_line(5, "frame_id = \"my map\""), 5, "room.frame_id", "got 'my map'");
}

// The model error's shared components in [receiver] (line 9 is the empty line after it).
TEST(MapParse, SharedModelErrorIsReadAndWrittenBack) {
  const vlp::RoomMap none = vlp::parse_map(kBase, kFile);
  EXPECT_EQ(none.receiver.model_gain_error, 0.0);
  EXPECT_EQ(none.receiver.model_tilt_error, 0.0);
  const std::string text = with_line(9, "model_gain_error = 0.03\nmodel_tilt_error = 0.08");
  const vlp::RoomMap m = vlp::parse_map(text, kFile);
  EXPECT_EQ(m.receiver.model_gain_error, 0.03);
  EXPECT_EQ(m.receiver.model_tilt_error, 0.08);
  const vlp::RoomMap back = vlp::parse_map(vlp::format_map(m, "", {}), kFile);
  EXPECT_EQ(back.receiver.model_gain_error, 0.03);
  EXPECT_EQ(back.receiver.model_tilt_error, 0.08);
}

TEST(MapErrors, SharedModelErrorOutOfRange) {
  expect_error(with_line(9, "model_gain_error = -0.1"), 9, "receiver.model_gain_error", "must be in [0, 1)");
  expect_error(with_line(9, "model_tilt_error = 1.5"), 9, "receiver.model_tilt_error", "must be in [0, 1)");
  expect_error(with_line(9, "model_gain_error = nan"), 9, "receiver.model_gain_error", "must be finite");
  expect_error(with_line(9, "model_tilt_error = \"small\""), 9, "receiver.model_tilt_error", "");
}

}  // namespace
