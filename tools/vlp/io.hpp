#pragma once
// File and stdin helpers shared by the subcommands. All throw std::runtime_error with
// a one-line message naming the file (and line where there is one).
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "vlp/map.hpp"

namespace vlp::tool {

// Whole file, or all of stdin for "-"; a directory, a device or more than
// kMaxInputBytes is an error.
constexpr std::size_t kMaxInputBytes = std::size_t{1} << 30;
std::string read_text(const std::string& path);

// JSON text as a value; where: the file (and line) for the message. Anything that is not
// JSON, a number beyond a double, or nesting deeper than kMaxJsonDepth (copying such a
// value recursed off the stack) is an error.
constexpr int kMaxJsonDepth = 64;
nlohmann::json parse_json(const std::string& text, const std::string& where);

// The whole of s as a number (from_chars syntax, optional leading '+'):
// std::errc::invalid_argument when it is not one, result_out_of_range when it is one a
// double cannot hold (1e400; a subnormal such as 1e-310 is read).
std::errc parse_number(std::string_view s, double& v);

// rules.require_frequency for what simulates modulated light (vlp sim --raw).
RoomMap load_map(const std::string& path, const MapRules& rules = {});

// NOISE.json: {"LED1": 0.002, ...}, LED id to RSS sigma. Every id must be in the map
// and every sigma one R can hold (usable_sigma: finite, > 0, its square a normal double).
std::map<std::string, double> load_noise(const std::string& path, const RoomMap& map);
// Per map LED sigma from NOISE.json (NaN for LEDs it does not name); empty when path is
// empty, which the solvers read as R = C_R I (Eq. 15).
Eigen::VectorXd noise_vector(const std::string& path, const RoomMap& map);

// For a fix: the row's sigma_<LED id> columns over the file's sigma (--noise; empty:
// none), per map LED; an LED neither gives one takes the row's largest, as
// Tracker::white_sigma does for a track. The file's sigma as it is when the row gives none.
Eigen::VectorXd with_row_sigma(const Eigen::VectorXd& file_sigma, const std::vector<double>& row_sigma);

// RSS CSV, as README.md ("RSS CSV files") describes it: a header line, then one row per
// line. The separator is read from the header: comma if it has one, else tab if it has one
// (empty cells between tabs allowed), else runs of spaces and tabs; empty cells after the
// last column (separators at the end of a line) are dropped. `#` starts a comment to
// the end of the line; blank lines, a UTF-8 BOM and CRLF line ends are accepted.
// Columns: `t` first (seconds), then in any order an LED id of the map (its RSS),
// `true_*` (ground truth: true_x_m, true_y_m, true_z_m), `heading_deg` (the receiver's
// carrier's heading, from the map's +x towards +y: a gyro's or odometry's; kept with the
// true_* columns in `extra`) and `sigma_<LED id>` (that row's RSS standard deviation for
// that LED). Other columns, and sigma_ columns of LEDs not in
// the map, are ignored and named once in `warnings`. An empty or `nan` cell is an LED not
// seen (rss), a sigma not given (sigma) or a truth not known (extra): NaN. A map LED
// without a column is never seen.
// Errors name file:line: a malformed number, a row with the wrong number of cells, a
// repeated column, a non-finite t, a sigma <= 0 or infinite, no header or no LED column.
struct RssTable {
  std::vector<std::string> led_ids;      // LEDs with an RSS column, in column order
  std::vector<std::string> sigma_ids;    // LEDs with a sigma_<id> column, in column order
  std::vector<std::string> extra_names;  // true_* and heading_deg columns, in column order
  // What the caller should print once (the reader itself prints nothing): at most one,
  // "FILE:LINE: ignored ... columns ...: 'a', 'b'".
  std::vector<std::string> warnings;
  struct Row {
    int line = 0;               // line of the file, for messages
    double t = 0.0;             // finite
    std::vector<double> rss;    // per map LED, NaN when not seen
    std::vector<double> sigma;  // per map LED, NaN when not given; else finite and > 0
    std::vector<double> extra;  // per extra column, NaN when empty
  };
  std::vector<Row> rows;        // in file order
  bool has_sigma() const { return !sigma_ids.empty(); }
  std::optional<std::size_t> extra_index(const std::string& name) const {
    for (std::size_t i = 0; i < extra_names.size(); ++i)
      if (extra_names[i] == name) return i;
    return std::nullopt;
  }
};
// path "-" reads stdin.
RssTable read_rss_csv(const std::string& path, const RoomMap& map);

}  // namespace vlp::tool
