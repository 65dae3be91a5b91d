#include "io.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <unordered_set>

#include "vlp/alsq.hpp"

namespace vlp::tool {

std::string read_text(const std::string& path) {
  if (path == "-") {
    return {std::istreambuf_iterator<char>(std::cin), std::istreambuf_iterator<char>()};
  }
  // A directory or a device (/dev/zero) is refused before reading; pipes are read.
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (!ec && std::filesystem::is_directory(st)) throw std::runtime_error(path + ": is a directory");
  if (!ec && !std::filesystem::is_regular_file(st) && !std::filesystem::is_fifo(st))
    throw std::runtime_error(path + ": not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open file");
  std::string out;
  char buf[65536];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    out.append(buf, static_cast<std::size_t>(in.gcount()));
    if (out.size() > kMaxInputBytes)
      throw std::runtime_error(path + ": larger than " + std::to_string(kMaxInputBytes) + " bytes");
  }
  return out;
}

Eigen::VectorXd with_row_sigma(const Eigen::VectorXd& file_sigma, const std::vector<double>& row_sigma) {
  bool any = false;
  for (const double s : row_sigma) any |= std::isfinite(s);
  if (!any) return file_sigma;
  Eigen::VectorXd out = file_sigma.size() == static_cast<Eigen::Index>(row_sigma.size())
                            ? file_sigma
                            : Eigen::VectorXd::Constant(static_cast<Eigen::Index>(row_sigma.size()), std::nan(""));
  for (std::size_t i = 0; i < row_sigma.size(); ++i)
    if (std::isfinite(row_sigma[i])) out[static_cast<Eigen::Index>(i)] = row_sigma[i];
  // An LED neither gives a sigma takes the row's largest, as the tracker does
  // (Tracker::white_sigma): C_R beside measured sigmas would weigh it as noise.
  double largest = 0.0;
  for (const double v : out)
    if (std::isfinite(v)) largest = std::max(largest, v);
  for (double& v : out)
    if (!std::isfinite(v)) v = largest;
  return out;
}

RoomMap load_map(const std::string& path, const MapRules& rules) {
  return parse_map(read_text(path), path, rules);
}

nlohmann::json parse_json(const std::string& text, const std::string& where) {
  const nlohmann::json::parser_callback_t depth_limit = [&](int depth, nlohmann::json::parse_event_t,
                                                            nlohmann::json&) {
    if (depth > kMaxJsonDepth)
      throw std::runtime_error(where + ": not valid JSON: nested deeper than " + std::to_string(kMaxJsonDepth));
    return true;
  };
  try {
    return nlohmann::json::parse(text, depth_limit);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for 1e400
    throw std::runtime_error(where + ": not valid JSON: " + e.what());
  }
}

std::map<std::string, double> load_noise(const std::string& path, const RoomMap& map) {
  const nlohmann::json j = parse_json(read_text(path), path);
  if (!j.is_object()) throw std::runtime_error(path + ": expected an object {\"LED id\": sigma}");
  std::map<std::string, double> out;
  for (const auto& [id, value] : j.items()) {
    if (!map.find(id)) throw std::runtime_error(path + ": '" + id + "' is not an LED of the map");
    if (!value.is_number())
      throw std::runtime_error(path + ": '" + id + "': sigma must be a number");
    const double s = value.get<double>();
    if (!std::isfinite(s) || s <= 0.0)
      throw std::runtime_error(path + ": '" + id + "': sigma must be finite and > 0");
    // The solvers would leave such a sigma out, unsaid: 1e-200 squared is 0, 1e200 inf.
    if (!usable_sigma(s))
      throw std::runtime_error(path + ": '" + id + "': sigma " + value.dump() +
                               " is beyond what R can hold (its square is not a normal double)");
    out[id] = s;
  }
  return out;
}

Eigen::VectorXd noise_vector(const std::string& path, const RoomMap& map) {
  if (path.empty()) return {};
  const auto noise = load_noise(path, map);
  Eigen::VectorXd sigma = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(map.leds.size()), std::nan(""));
  for (const auto& [id, s] : noise) sigma[static_cast<Eigen::Index>(*map.find(id))] = s;
  return sigma;
}

namespace {

enum class Separator { comma, tab, whitespace };

bool is_blank(char c) { return c == ' ' || c == '\t'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_blank(s.back())) s.remove_suffix(1);
  return s;
}

// Cells of one line (comment and line end already cut) into `cells`, reused across
// lines so that a 100k-row file costs no allocation per cell.
void split(std::string_view line, Separator sep, std::vector<std::string_view>& cells) {
  cells.clear();
  if (sep == Separator::whitespace) {
    std::size_t i = 0;
    while (true) {
      while (i < line.size() && is_blank(line[i])) ++i;
      if (i == line.size()) return;
      const std::size_t b = i;
      while (i < line.size() && !is_blank(line[i])) ++i;
      cells.push_back(line.substr(b, i - b));
    }
  }
  const char c = sep == Separator::comma ? ',' : '\t';
  std::size_t b = 0;
  while (true) {
    const std::size_t e = line.find(c, b);
    cells.push_back(trim(line.substr(b, e == std::string_view::npos ? std::string_view::npos : e - b)));
    if (e == std::string_view::npos) return;
    b = e + 1;
  }
}

// Comma if the header has one; else tab if it has one and its tab-separated names hold
// no spaces (names aligned with spaces and tabs are whitespace-separated); else spaces.
Separator detect_separator(std::string_view header) {
  if (header.find(',') != std::string_view::npos) return Separator::comma;
  if (header.find('\t') == std::string_view::npos) return Separator::whitespace;
  std::vector<std::string_view> names;
  split(header, Separator::tab, names);
  for (auto n : names)
    if (n.find(' ') != std::string_view::npos) return Separator::whitespace;
  return Separator::tab;
}

// Empty or nan is "not seen" / "not given" (NaN); inf is kept for the caller to judge.
std::errc parse_cell(std::string_view s, double& v) {
  if (s.empty() || s == "nan" || s == "NaN" || s == "NAN") {
    v = std::nan("");
    return {};
  }
  return parse_number(s, v);
}

}  // namespace

std::errc parse_number(std::string_view s, double& v) {
  if (s.size() > 1 && s[0] == '+' && s[1] != '-') s.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ptr != s.data() + s.size()) return std::errc::invalid_argument;
  return ec;
}

RssTable read_rss_csv(const std::string& path, const RoomMap& map) {
  const std::string text = read_text(path);
  std::string_view rest = text;
  if (rest.substr(0, 3) == "\xEF\xBB\xBF") rest.remove_prefix(3);  // UTF-8 byte order mark

  RssTable table;
  int lineno = 0;
  const auto where = [&] { return path + ":" + std::to_string(lineno); };
  const auto fail = [&](const std::string& message) { throw std::runtime_error(where() + ": " + message); };
  const auto cell = [&](std::string_view s) {
    double v = 0.0;
    const std::errc ec = parse_cell(s, v);
    if (ec == std::errc::result_out_of_range) fail(vlp::quoted(s) + " is beyond the range of a double");
    if (ec != std::errc()) fail(vlp::quoted(s) + " is not a number");
    return v;
  };

  // Per CSV column, what it holds and where it goes.
  enum class Kind { time, rss, sigma, extra, ignored };
  struct Column {
    Kind kind = Kind::ignored;
    std::size_t index = 0;  // map LED (rss, sigma) or extra column
  };
  std::vector<Column> columns;
  Separator sep = Separator::comma;
  std::vector<std::string_view> cells;
  const std::size_t n_leds = map.leds.size();

  while (!rest.empty()) {
    const std::size_t nl = rest.find('\n');
    std::string_view line = rest.substr(0, nl);
    rest.remove_prefix(nl == std::string_view::npos ? rest.size() : nl + 1);
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    // CR-only line ends read as one header line and no rows, without a word (checked
    // before the comment is cut: a header's comment took the whole file with it).
    if (line.find('\r') != std::string_view::npos) fail("a carriage return inside a line: use LF or CRLF line ends");
    // A comment goes with the blanks before it; a tab at the end of a line is a separator.
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
      while (!line.empty() && is_blank(line.back())) line.remove_suffix(1);
    }
    if (trim(line).empty()) continue;

    if (columns.empty()) {
      sep = detect_separator(trim(line));
      split(line, sep, cells);
      while (cells.size() > 1 && cells.back().empty()) cells.pop_back();  // trailing separators
      if (cells[0] != "t")
        fail("header must start with 't', found " + vlp::quoted(cells[0]) +
             " (separator: comma, else tab, else spaces, read from this line)");
      columns.resize(cells.size());
      columns[0].kind = Kind::time;
      std::vector<std::string> ignored;
      // Sets, not a scan of the columns before: a 40000-column header took 83 s.
      std::unordered_set<std::string_view> used{cells[0]}, ignored_seen;
      for (std::size_t c = 1; c < cells.size(); ++c) {
        const std::string name(cells[c]);
        if (used.count(cells[c])) fail("column '" + name + "' repeated");
        Column& col = columns[c];
        if (auto i = map.find(name)) {
          col = {Kind::rss, *i};
          table.led_ids.push_back(name);
        } else if (name.rfind("true_", 0) == 0 || name == "heading_deg") {
          col = {Kind::extra, table.extra_names.size()};
          table.extra_names.push_back(name);
        } else if (auto j = name.rfind("sigma_", 0) == 0 ? map.find(name.substr(6)) : std::nullopt) {
          col = {Kind::sigma, *j};
          table.sigma_ids.push_back(name.substr(6));
        } else {
          const std::string label = name.empty() ? "(no name, column " + std::to_string(c + 1) + ")" : name;
          if (name.empty() || ignored_seen.insert(cells[c]).second) ignored.push_back(label);
        }
        if (col.kind != Kind::ignored) used.insert(cells[c]);
      }
      if (table.led_ids.empty()) {
        std::string ids;
        for (const auto& led : map.leds) ids += (ids.empty() ? "" : ", ") + led.id;
        fail("no LED columns: no column is named after an LED of the map (" + ids + ")");
      }
      if (!ignored.empty()) {
        std::string list;
        for (const auto& n : ignored) list += (list.empty() ? "'" : ", '") + n + "'";
        table.warnings.push_back(where() + ": ignored " + std::to_string(ignored.size()) +
                                 (ignored.size() == 1 ? " column" : " columns") +
                                 " (neither t, an LED of the map, true_*, heading_deg nor sigma_<LED id>): " + list);
      }
      continue;
    }

    split(line, sep, cells);
    while (cells.size() > columns.size() && cells.back().empty()) cells.pop_back();  // trailing separators
    if (cells.size() != columns.size())
      fail("expected " + std::to_string(columns.size()) + " cells, found " + std::to_string(cells.size()));
    RssTable::Row row;
    row.line = lineno;
    row.rss.assign(n_leds, std::nan(""));
    row.sigma.assign(n_leds, std::nan(""));
    row.extra.assign(table.extra_names.size(), std::nan(""));
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const Column& col = columns[c];
      switch (col.kind) {
        case Kind::time:
          row.t = cell(cells[c]);
          if (!std::isfinite(row.t)) fail("time 't' must be a finite number");
          break;
        case Kind::rss: row.rss[col.index] = cell(cells[c]); break;
        case Kind::extra: row.extra[col.index] = cell(cells[c]); break;
        case Kind::sigma: {
          const double v = cell(cells[c]);
          if (!std::isnan(v) && !(std::isfinite(v) && v > 0.0))
            fail("'sigma_" + map.leds[col.index].id + "' must be finite and > 0, got " + vlp::quoted(cells[c]));
          // The solvers would leave it out, unsaid (as load_noise says of NOISE.json).
          if (!std::isnan(v) && !usable_sigma(v))
            fail("'sigma_" + map.leds[col.index].id + "' " + vlp::quoted(cells[c]) +
                 " is beyond what R can hold (its square is not a normal double)");
          row.sigma[col.index] = v;
          break;
        }
        case Kind::ignored: break;
      }
    }
    table.rows.push_back(std::move(row));
  }
  if (columns.empty()) throw std::runtime_error(path + ": empty file, expected a header 't,<led id>,...'");
  return table;
}

}  // namespace vlp::tool
