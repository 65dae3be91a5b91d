// vlp::svc::Options: one declaration per setting for the command line and TOML; flags
// override the file; unknown keys and wrong types name file:line and key.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "vlp/config_error.hpp"
#include "vlp/svc/options.hpp"
#include "vlp/svc/topics.hpp"

namespace {

struct Settings {
  double rate_hz = 10.0;
  int depth = 3;
  std::size_t window = 100;
  std::uint32_t port = 7;
  bool verbose = false;
  std::string name = "a";
  std::vector<std::string> receivers;
  double nested = 1.0;
};

struct Fixture {
  CLI::App app{"test"};
  vlp::svc::Options opts{app};
  Settings s;
  Fixture() {
    opts.add("rate_hz", s.rate_hz, "");
    opts.add("depth", s.depth, "");
    opts.add("window", s.window, "");
    opts.add("port", s.port, "");
    opts.add("verbose", s.verbose, "");
    opts.add("name", s.name, "");
    opts.add("receiver", s.receivers, "");
    opts.add("demod.gain_db", s.nested, "");
  }
  void parse(std::vector<std::string> args) {
    std::reverse(args.begin(), args.end());  // CLI11 takes them last-first
    app.parse(args);
  }
};

// The ConfigError thrown by f, or a failure.
template <class F>
vlp::ConfigError error_of(F f) {
  try {
    f();
  } catch (const vlp::ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError";
  return vlp::ConfigError("", 0, "", "");
}

TEST(ServiceOptions, FlagNamesFollowKeys) {
  EXPECT_EQ(vlp::svc::Options::flag_name("rate_hz"), "--rate-hz");
  EXPECT_EQ(vlp::svc::Options::flag_name("demod.gain_db"), "--demod-gain-db");
}

TEST(ServiceOptions, CommandLineFillsEveryType) {
  Fixture f;
  f.parse({"--rate-hz", "25.5", "--depth", "-4", "--window", "3300", "--port", "9", "--verbose",
           "--name", "x", "--receiver", "r1", "--receiver", "r2", "--demod-gain-db", "2"});
  EXPECT_EQ(f.s.rate_hz, 25.5);
  EXPECT_EQ(f.s.depth, -4);
  EXPECT_EQ(f.s.window, 3300u);
  EXPECT_EQ(f.s.port, 9u);
  EXPECT_TRUE(f.s.verbose);
  EXPECT_EQ(f.s.name, "x");
  EXPECT_EQ(f.s.receivers, (std::vector<std::string>{"r1", "r2"}));
  EXPECT_EQ(f.s.nested, 2.0);
}

TEST(ServiceOptions, TomlFillsWhatTheCommandLineLeft) {
  Fixture f;
  f.parse({"--rate-hz", "20", "--no-verbose"});
  f.opts.load_toml(R"(rate_hz = 5.0
depth = 8
window = 4096
port = 11
verbose = true
name = "from-file"
receiver = ["a", "b"]
[demod]
gain_db = 3   # an integer is a fine number
)", "svc.toml");
  EXPECT_EQ(f.s.rate_hz, 20.0);  // the flag wins
  EXPECT_FALSE(f.s.verbose);     // so does its negation
  EXPECT_EQ(f.s.depth, 8);
  EXPECT_EQ(f.s.window, 4096u);
  EXPECT_EQ(f.s.port, 11u);
  EXPECT_EQ(f.s.name, "from-file");
  EXPECT_EQ(f.s.receivers, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(f.s.nested, 3.0);
}

TEST(ServiceOptions, DefaultsStayWithoutEither) {
  Fixture f;
  f.parse({});
  f.opts.load_toml("", "empty.toml");
  EXPECT_EQ(f.s.rate_hz, 10.0);
  EXPECT_EQ(f.s.name, "a");
  EXPECT_TRUE(f.s.receivers.empty());
}

TEST(ServiceOptions, UnknownKeyNamesFileLineAndKey) {
  Fixture f;
  f.parse({});
  auto e = error_of([&] { f.opts.load_toml("rate_hz = 1.0\n\nrate = 2.0\n", "svc.toml"); });
  EXPECT_EQ(e.file(), "svc.toml");
  EXPECT_EQ(e.line(), 3);
  EXPECT_EQ(e.key(), "rate");
  EXPECT_STREQ(e.what(), "svc.toml:3: 'rate': unknown key");
  e = error_of([&] { f.opts.load_toml("[demod]\ngain = 1\n", "svc.toml"); });
  EXPECT_EQ(e.key(), "demod.gain");
  EXPECT_EQ(e.line(), 2);
  e = error_of([&] { f.opts.load_toml("[other]\nx = 1\n", "svc.toml"); });
  EXPECT_EQ(e.key(), "other.x");
}

TEST(ServiceOptions, WrongTypesAndRangesNameTheKey) {
  struct Case {
    const char* toml;
    const char* key;
    const char* message;
  };
  const Case cases[] = {
      {"rate_hz = \"fast\"", "rate_hz", "must be a number"},
      {"rate_hz = nan", "rate_hz", "must be finite"},
      {"rate_hz = inf", "rate_hz", "must be finite"},
      {"depth = 1.5", "depth", "must be an integer"},
      {"depth = 3000000000", "depth", "out of range"},
      {"window = -1", "window", "out of range"},
      {"port = 5000000000", "port", "out of range"},
      {"verbose = 1", "verbose", "must be true or false"},
      {"name = 3", "name", "must be a string"},
      {"receiver = \"r1\"", "receiver", "must be an array of strings"},
      {"receiver = [\"r1\", 2]", "receiver", "must be a string"},
      {"demod = 4", "demod", "unknown key"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.toml);
    Fixture f;
    f.parse({});
    const auto e = error_of([&] { f.opts.load_toml(c.toml, "t.toml"); });
    EXPECT_EQ(e.key(), c.key);
    EXPECT_EQ(e.line(), 1);
    EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
  }
}

TEST(ServiceOptions, ValidationErrorsPointAtWhereTheValueCameFrom) {
  // A config struct's validate() names only itself; locate() re-addresses the error to
  // the TOML line or the flag that set the value.
  const vlp::ConfigError bad_rate("Settings", 0, "rate_hz", "must be finite and > 0");
  const vlp::ConfigError bad_depth("Settings", 0, "depth", "must be > 0");
  const vlp::ConfigError bad_name("Settings", 0, "name", "must not be empty");
  const vlp::ConfigError not_an_option("Settings", 0, "derived", "inconsistent");
  Fixture f;
  f.parse({"--depth", "-1"});
  f.opts.load_toml("name = \"a\"\n\nrate_hz = -3.0\ndepth = 4\n", "/etc/vlp/svc.toml");
  EXPECT_STREQ(f.opts.locate(bad_rate).what(), "/etc/vlp/svc.toml:3: 'rate_hz': must be finite and > 0");
  EXPECT_STREQ(f.opts.locate(bad_depth).what(), "command line: '--depth': must be > 0");
  EXPECT_EQ(f.opts.locate(bad_name).line(), 1);
  EXPECT_STREQ(f.opts.locate(not_an_option).what(), "Settings: 'derived': inconsistent");
  // A setting left at its default keeps the struct's name.
  Fixture g;
  g.parse({});
  EXPECT_STREQ(g.opts.locate(bad_rate).what(), "Settings: 'rate_hz': must be finite and > 0");
}

TEST(ServiceOptions, TomlSyntaxErrorHasTheLine) {
  Fixture f;
  f.parse({});
  const auto e = error_of([&] { f.opts.load_toml("rate_hz = 1\ndepth = = 2\n", "bad.toml"); });
  EXPECT_EQ(e.file(), "bad.toml");
  EXPECT_EQ(e.line(), 2);
}

TEST(ServiceOptions, MissingFileIsAConfigError) {
  Fixture f;
  f.parse({});
  const auto e = error_of([&] { f.opts.load_toml_file("/nonexistent/vlp.toml"); });
  EXPECT_EQ(e.file(), "/nonexistent/vlp.toml");
}

TEST(TopicStrings, BoundedCopiesTruncateAndTerminate) {
  char id[8];
  vlp::svc::set_string(id, "receiver-long-name");
  EXPECT_EQ(vlp::svc::get_string(id), "receive");
  vlp::svc::set_string(id, "rx1");
  EXPECT_EQ(vlp::svc::get_string(id), "rx1");
  vlp::svc::set_string(id, "");
  EXPECT_EQ(vlp::svc::get_string(id), "");
}

// Every topic name carries the IDL's TOPIC_VERSION: the versioning rule of idl/vlp.idl.
TEST(TopicNames, CarryTheTopicVersion) {
  const std::string v = "vlp/v" + std::to_string(vlp_TOPIC_VERSION) + "/";
  for (const char* name : {vlp::svc::TopicInfo<vlp_SampleBlock>::name,
                           vlp::svc::TopicInfo<vlp_AcquireStatus>::name,
                           vlp::svc::TopicInfo<vlp_RssFrame>::name,
                           vlp::svc::TopicInfo<vlp_NoiseEstimate>::name,
                           vlp::svc::TopicInfo<vlp_Fix>::name,
                           vlp::svc::TopicInfo<vlp_TrackState>::name,
                           vlp::svc::TopicInfo<vlp_Truth>::name,
                           vlp::svc::TopicInfo<vlp_Heading>::name})
    EXPECT_EQ(std::string(name).rfind(v, 0), 0u) << name;
}

}  // namespace
