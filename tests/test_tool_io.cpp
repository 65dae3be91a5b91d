// The vlp tool's RSS CSV reader (tools/vlp/io.hpp): the files the field writes.
#include "io.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <unistd.h>

namespace {

using ::testing::HasSubstr;
using vlp::tool::read_rss_csv;
using vlp::tool::RssTable;

// Three LEDs A, B, C; frequency_hz left out (not needed to read RSS).
vlp::RoomMap test_map() {
  return vlp::parse_map(
      "[room]\nname = \"t\"\nsize_m = [6.0, 4.0, 3.0]\n"
      "[receiver]\nheight_m = 1.0\nlambertian_order = 1.0\n"
      "[[led]]\nid = \"A\"\nposition_m = [1.0, 1.0, 2.9]\nlambertian_order = 1.0\ngain = 1.0\n"
      "[[led]]\nid = \"B\"\nposition_m = [5.0, 1.0, 2.9]\nlambertian_order = 1.0\ngain = 1.0\n"
      "[[led]]\nid = \"C\"\nposition_m = [3.0, 3.0, 2.9]\nlambertian_order = 1.0\ngain = 1.0\n",
      "test.toml");
}

class RssCsv : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("vlp-test-tool-io-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Writes text (bytes as given) to a file and returns its path.
  std::string file(const std::string& text, const std::string& name = "rss.csv") {
    const auto p = (dir_ / name).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  RssTable read(const std::string& text) { return read_rss_csv(file(text), map_); }
  // The error of reading text: its message, which must name file:line.
  std::string error(const std::string& text, int line) {
    const std::string p = file(text);
    try {
      read_rss_csv(p, map_);
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      EXPECT_THAT(what, HasSubstr(p + ":" + std::to_string(line) + ": "));
      return what;
    }
    ADD_FAILURE() << "accepted: " << text;
    return {};
  }

  std::filesystem::path dir_;
  vlp::RoomMap map_ = test_map();
};

// The same two rows, however separated: row 1 sees A and C, row 2 all three.
void expect_two_rows(const RssTable& t) {
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0].t, 0.5);
  EXPECT_EQ(t.rows[0].rss[0], 0.25);
  EXPECT_TRUE(std::isnan(t.rows[0].rss[1]));
  EXPECT_EQ(t.rows[0].rss[2], 1e-3);
  EXPECT_EQ(t.rows[1].t, 1.5);
  EXPECT_EQ(t.rows[1].rss[0], 0.5);
  EXPECT_EQ(t.rows[1].rss[1], 2.0);
  EXPECT_EQ(t.rows[1].rss[2], 3.0);
  EXPECT_TRUE(t.warnings.empty()) << t.warnings[0];
}

TEST_F(RssCsv, CommaSeparated) { expect_two_rows(read("t,A,B,C\n0.5,0.25,,1e-3\n1.5,0.5,2,3\n")); }

TEST_F(RssCsv, TabSeparated) {
  // "header must start with 't'" before: the whole tab-separated line was one cell.
  const RssTable t = read("t\tA\tB\tC\n0.5\t0.25\t\t1e-3\n1.5\t0.5\t2\t3\n");
  expect_two_rows(t);
  EXPECT_EQ(t.rows[0].line, 2);
}

TEST_F(RssCsv, TabSeparatedEmptyLastCell) {
  // A tab at the end is a separator: C not seen.
  const RssTable t = read("t\tA\tB\tC\n0.5\t0.25\t1\t\n");
  ASSERT_EQ(t.rows.size(), 1u);
  EXPECT_EQ(t.rows[0].rss[1], 1.0);
  EXPECT_TRUE(std::isnan(t.rows[0].rss[2]));
}

TEST_F(RssCsv, WhitespaceSeparated) {
  // Aligned columns: runs of spaces (and tabs mixed with them); nan for not seen.
  expect_two_rows(read("  t     A      B    C\n  0.5  0.25   nan  1e-3\n1.5 \t 0.5  2   3   \n"));
  // Spaces and tabs mixed between the names: whitespace too.
  expect_two_rows(read("t  A\tB  C\n0.5 0.25 NaN 1e-3\n1.5\t0.5\t2\t3\n"));
  // Tab-separated names padded with spaces stay tab-separated, and so do the rows.
  expect_two_rows(read("t \tA \tB \tC\n0.5 \t 0.25\t \t1e-3\n1.5\t0.5\t2\t3\n"));
}

TEST_F(RssCsv, CommentsBlankLinesCrlfAndBom) {
  const RssTable t = read(
      "\xEF\xBB\xBF# recorded 2022-12-03, receiver at 0.31 m\r\n"
      "\r\n"
      "# columns:\n"
      "t,A,B,C   # RSS in V\r\n"
      "   \t \n"
      "0.5,0.25,,1e-3\r\n"
      "# a comment between rows\n"
      "1.5,0.5,2,3 # last row, no line end");
  expect_two_rows(t);
  EXPECT_EQ(t.rows[0].line, 6);
  EXPECT_EQ(t.rows[1].line, 8);
}

TEST_F(RssCsv, BomBeforeATabHeader) {
  expect_two_rows(read("\xEF\xBB\xBFt\tA\tB\tC\n0.5\t0.25\t\t1e-3\n1.5\t0.5\t2\t3\n"));
}

TEST_F(RssCsv, UnknownColumnsIgnoredWithOneWarningNamingThemAll) {
  const std::string p = file(
      "# header on line 2\n"
      "t,author_x,A,B,C,true_x_m,flag,sigma_Z,true_y_m,flag\n"
      "0.5,not a number,0.25,,1e-3,1.0,?,x,2.0,\n"
      "1.5,,0.5,2,3,,ok,,,1\n");
  const RssTable t = read_rss_csv(p, map_);
  ASSERT_EQ(t.warnings.size(), 1u);
  const std::string& w = t.warnings[0];
  EXPECT_THAT(w, HasSubstr(p + ":2: "));
  EXPECT_THAT(w, HasSubstr("ignored 3 columns"));
  EXPECT_THAT(w, HasSubstr("'author_x', 'flag', 'sigma_Z'"));  // each named once
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0].rss[0], 0.25);
  EXPECT_EQ(t.rows[1].rss[2], 3.0);
  ASSERT_EQ(t.extra_names, (std::vector<std::string>{"true_x_m", "true_y_m"}));
  EXPECT_EQ(t.extra_index("true_y_m"), 1u);
  EXPECT_FALSE(t.extra_index("true_z_m"));
  EXPECT_EQ(t.rows[0].extra[0], 1.0);
  EXPECT_EQ(t.rows[0].extra[1], 2.0);
  EXPECT_TRUE(std::isnan(t.rows[1].extra[0]));
  EXPECT_FALSE(t.has_sigma());
}

TEST_F(RssCsv, MapLedWithoutAColumnIsNeverSeen) {
  const RssTable t = read("t,C,A\n0,3,1\n");
  EXPECT_EQ(t.led_ids, (std::vector<std::string>{"C", "A"}));
  ASSERT_EQ(t.rows.size(), 1u);
  ASSERT_EQ(t.rows[0].rss.size(), 3u);  // per map LED, in map order
  EXPECT_EQ(t.rows[0].rss[0], 1.0);
  EXPECT_TRUE(std::isnan(t.rows[0].rss[1]));
  EXPECT_EQ(t.rows[0].rss[2], 3.0);
}

TEST_F(RssCsv, PerRowSigmaColumns) {
  const RssTable t = read(
      "t\tA\tB\tC\tsigma_C\tsigma_A\n"
      "0\t1\t2\t3\t0.01\t0.1\n"
      "1\t1\t2\t3\t\t999\n"
      "2\t1\t2\t3\tnan\t+2.5e-3\n");
  EXPECT_TRUE(t.has_sigma());
  EXPECT_EQ(t.sigma_ids, (std::vector<std::string>{"C", "A"}));
  ASSERT_EQ(t.rows.size(), 3u);
  for (const auto& r : t.rows) {
    ASSERT_EQ(r.sigma.size(), 3u);
    EXPECT_TRUE(std::isnan(r.sigma[1]));  // B has no sigma column
  }
  EXPECT_EQ(t.rows[0].sigma[0], 0.1);
  EXPECT_EQ(t.rows[0].sigma[2], 0.01);
  EXPECT_EQ(t.rows[1].sigma[0], 999.0);
  EXPECT_TRUE(std::isnan(t.rows[1].sigma[2]));  // empty: not given
  EXPECT_TRUE(std::isnan(t.rows[2].sigma[2]));
  EXPECT_EQ(t.rows[2].sigma[0], 2.5e-3);
  EXPECT_TRUE(t.warnings.empty());
}

TEST_F(RssCsv, WithoutSigmaColumnsEverySigmaIsNotGiven) {
  const RssTable t = read("t,A\n0,1\n");
  ASSERT_EQ(t.rows[0].sigma.size(), 3u);
  for (double s : t.rows[0].sigma) EXPECT_TRUE(std::isnan(s));
}

TEST_F(RssCsv, InvalidSigmaNamesFileLineAndColumn) {
  EXPECT_THAT(error("t,A,sigma_A\n0,1,0.1\n1,1,0\n", 3), HasSubstr("'sigma_A' must be finite and > 0, got '0'"));
  EXPECT_THAT(error("t,A,sigma_A\n0,1,-0.1\n", 2), HasSubstr("'sigma_A' must be finite and > 0"));
  EXPECT_THAT(error("t,A,sigma_A\n0,1,inf\n", 2), HasSubstr("'sigma_A' must be finite and > 0, got 'inf'"));
  EXPECT_THAT(error("t,A,sigma_A\n0,1,small\n", 2), HasSubstr("'small' is not a number"));
  // Finite and > 0, but its square is 0 or inf: the solvers would have dropped it unsaid.
  EXPECT_THAT(error("t,A,sigma_A\n0,1,1e-200\n", 2), HasSubstr("'sigma_A' '1e-200' is beyond what R can hold"));
  EXPECT_THAT(error("t,A,sigma_A\n0,1,1e200\n", 2), HasSubstr("'sigma_A' '1e200' is beyond what R can hold"));
}

TEST_F(RssCsv, CarriageReturnInsideALineIsRefused) {
  // CR-only line ends, with and without a comment on the header (which cut the rest).
  EXPECT_THAT(error("t,A\r0,1\r1,2\r", 1), HasSubstr("a carriage return inside a line"));
  EXPECT_THAT(error("t,A # V\r0,1\r1,2\r", 1), HasSubstr("a carriage return inside a line"));
  EXPECT_THAT(error("# log\nt,A\n0,1\r1,2\n", 3), HasSubstr("a carriage return inside a line"));
  EXPECT_EQ(read("t,A # V\r\n0,1\r\n1,2\r\n").rows.size(), 2u);  // CRLF stays fine
}

TEST_F(RssCsv, TrailingSeparatorsAreNotCells) {
  // Writers that end every value with a separator: header and rows alike, or rows only.
  expect_two_rows(read("t,A,B,C,\n0.5,0.25,,1e-3,\n1.5,0.5,2,3,\n"));
  expect_two_rows(read("t\tA\tB\tC\n0.5\t0.25\t\t1e-3\t\n1.5\t0.5\t2\t3\t\t\n"));
}

TEST_F(RssCsv, ErrorsNameFileAndLine) {
  EXPECT_THAT(error("t,A,B\n0,0.1,abc\n", 2), HasSubstr("'abc' is not a number"));
  EXPECT_THAT(error("# c\nt\tA\tB\n\n0\t0.1\n", 4), HasSubstr("expected 3 cells, found 2"));
  EXPECT_THAT(error("t A B\n0 0.1 0.2 0.3\n", 2), HasSubstr("expected 3 cells, found 4"));
  EXPECT_THAT(error("t,A,B,A\n", 1), HasSubstr("column 'A' repeated"));
  EXPECT_THAT(error("t,sigma_A,A,sigma_A\n", 1), HasSubstr("column 'sigma_A' repeated"));
  EXPECT_THAT(error("t,A,true_x_m,true_x_m\n", 1), HasSubstr("column 'true_x_m' repeated"));
  EXPECT_THAT(error("t,A,t\n", 1), HasSubstr("column 't' repeated"));
  EXPECT_THAT(error("\n# x\ntime,A\n", 3), HasSubstr("header must start with 't', found 'time'"));
  EXPECT_THAT(error("t,X,Y\n", 1), HasSubstr("no LED columns"));
  EXPECT_THAT(error("t,A\n,1\n", 2), HasSubstr("time 't' must be a finite number"));
  EXPECT_THAT(error("t,A\ninf,1\n", 2), HasSubstr("time 't' must be a finite number"));
  // A long or binary cell is cut short in the message.
  const std::string junk(500, '\x01');
  const std::string what = error("t,A\n0," + junk + "\n", 2);
  EXPECT_LT(what.size(), 200u);
  EXPECT_THAT(what, HasSubstr("'\\x01\\x01"));  // shown, not sent raw
  EXPECT_THROW(read("# only a comment\n\n"), std::runtime_error);
  EXPECT_THROW(read(""), std::runtime_error);
}

TEST_F(RssCsv, NonFiniteRssIsKeptForTheSolverToJudge) {
  const RssTable t = read("t,A,B,C\n0,inf,-1,nan\n");
  EXPECT_TRUE(std::isinf(t.rows[0].rss[0]));
  EXPECT_EQ(t.rows[0].rss[1], -1.0);
  EXPECT_TRUE(std::isnan(t.rows[0].rss[2]));
}

TEST_F(RssCsv, HeaderOnlyIsAnEmptyTable) {
  const RssTable t = read("t\tA\n");
  EXPECT_TRUE(t.rows.empty());
  EXPECT_EQ(t.led_ids, std::vector<std::string>{"A"});
}

// A real field recording (OB_GINS_VLP 1203, run 185802), converted: tab separated with a
// header and # comments, the authors' own solution in ignored columns, per-row sigma.
TEST(RssCsvField, ObGinsRunReads) {
  const std::string dir = std::string(VLP_SOURCE_DIR) + "/tests/data/ob-gins-vlp-1203/";
  const vlp::RoomMap map = vlp::tool::load_map(dir + "room.toml");
  const RssTable t = read_rss_csv(dir + "field-185802.tsv", map);
  ASSERT_EQ(t.rows.size(), 62u);
  ASSERT_EQ(t.warnings.size(), 1u);
  EXPECT_THAT(t.warnings[0], HasSubstr("'author_x_m', 'author_y_m', 'author_z_m'"));
  EXPECT_EQ(t.led_ids, (std::vector<std::string>{"LED1", "LED2", "LED3", "LED4", "LED5"}));
  EXPECT_TRUE(t.has_sigma());
  EXPECT_EQ(t.rows[0].t, 1670065087.0);
  EXPECT_EQ(t.rows[0].rss[0], 27.308);
  EXPECT_EQ(t.rows[0].rss[4], 2.850);
  EXPECT_EQ(t.rows[0].sigma[2], 0.1);
  ASSERT_TRUE(t.extra_index("true_x_m") && t.extra_index("true_y_m"));
  for (const auto& r : t.rows) {
    EXPECT_TRUE(std::isfinite(r.extra[*t.extra_index("true_x_m")])) << r.line;
    for (double v : r.rss) EXPECT_GT(v, 0.0) << r.line;
  }
}

}  // namespace
