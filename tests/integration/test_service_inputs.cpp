// What a service does with the files it is given and with SIGTERM before it runs (issue
// 9 point 6): a directory, a device or an oversized file as --map or --config is refused
// at once (exit 2) with a message that says what it is; SIGTERM while the service waits
// for its --config (a FIFO nobody writes) ends it at once with exit code 0. No DDS.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "process.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using vlp::testing::Process;

std::string bin(const std::string& name) { return std::string(VLP_BIN_DIR) + "/" + name; }
std::string map_path() { return std::string(VLP_SOURCE_DIR) + "/deploy/maps/paper-darkroom.toml"; }

class TempDir {
 public:
  TempDir() : path_(fs::temp_directory_path() / ("vlp-inputs-" + std::to_string(::getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  std::string str() const { return path_.string(); }

 private:
  fs::path path_;
};

// Runs argv; expects exit 2 within 5 s and the log to contain `message`.
void expect_config_error(const std::vector<std::string>& argv, const std::string& message, const std::string& log) {
  Process p(argv, {}, log);
  const auto st = p.wait(5s);
  ASSERT_TRUE(st.has_value()) << argv[0] << " still runs after 5 s:\n" << p.log();
  EXPECT_TRUE(WIFEXITED(*st) && WEXITSTATUS(*st) == 2) << p.log();
  EXPECT_NE(p.log().find(message), std::string::npos) << p.log();
}

TEST(ServiceInputs, MapThatIsADeviceDirectoryOrHugeIsRefused) {
  TempDir dir;
  expect_config_error({bin("vlp-demod"), "--map", "/dev/zero"}, "/dev/zero: not a regular file", dir / "a.log");
  expect_config_error({bin("vlp-track"), "--map", dir.str()}, dir.str() + ": is a directory", dir / "b.log");
  {
    std::ofstream big(dir / "big.toml");
    big << "# padding\n";
    const std::string line(1023, '#');
    for (int i = 0; i < 17 * 1024; ++i) big << line << '\n';  // 17 MiB of comments
  }
  expect_config_error({bin("vlp-track"), "--map", dir / "big.toml"}, "larger than 16777216 bytes", dir / "c.log");
}

TEST(ServiceInputs, TrackGainSettingIsValidated) {
  TempDir dir;
  expect_config_error({bin("vlp-track"), "--map", map_path(), "--gain", "sometimes"}, "must be fixed or estimate",
                      dir / "a.log");
}

TEST(ServiceInputs, TrackOkSigmaIsValidated) {
  TempDir dir;
  expect_config_error({bin("vlp-track"), "--map", map_path(), "--max-ok-sigma-m", "0"},
                      "'--max-ok-sigma-m': must be positive", dir / "a.log");
}

TEST(ServiceInputs, TrackTiltSigmaIsValidated) {
  TempDir dir;
  expect_config_error({bin("vlp-track"), "--map", map_path(), "--tilt", "estimate", "--tilt-sigma", "0"},
                      "'--tilt-sigma': must be a slope in [1e-6, 1]", dir / "a.log");
}

TEST(ServiceInputs, ConfigThatIsADeviceIsRefused) {
  TempDir dir;
  expect_config_error({bin("vlp-allan"), "--state-dir", dir / "state", "--config", "/dev/zero"},
                      "/dev/zero: not a regular file", dir / "a.log");
}

TEST(ServiceInputs, SigtermWhileReadingTheConfigEndsTheService) {
  TempDir dir;
  const std::string fifo = dir / "config.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  Process p({bin("vlp-track"), "--map", map_path(), "--config", fifo}, {}, dir / "track.log");
  std::this_thread::sleep_for(500ms);  // blocked opening the FIFO
  ASSERT_FALSE(p.wait(0ms).has_value()) << p.log();
  p.signal(SIGTERM);
  const auto st = p.wait(3s);
  ASSERT_TRUE(st.has_value()) << "SIGTERM ignored while reading the config:\n" << p.log();
  EXPECT_TRUE(WIFEXITED(*st) && WEXITSTATUS(*st) == 0) << p.log();
  EXPECT_NE(p.log().find("before the service ran"), std::string::npos) << p.log();
}

}  // namespace
