// vlp allan: overlapping Allan deviation of a recorded series and its white-noise
// coefficient (paper Table I, Eqs. 1-8); with a map, the NOISE.json of an RSS CSV.
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "command.hpp"
#include "io.hpp"
#include "vlp/allan.hpp"
#include "vlp/alsq.hpp"

namespace vlp::tool {
namespace {

struct AllanOptions {
  double rate_hz = 1.0;
  std::string taus = "octave";
  long long column = 0;  // signed: "-1" is an error, not 2^64 - 1
  bool json = false;
  std::string path;
  // With a map: the file is an RSS CSV, and every LED's sigma(tau0) over its still rows
  // goes into NOISE.json.
  std::string map_path;
  std::string noise_out;
  double still_s = std::numeric_limits<double>::infinity();
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// Cell `column` (0-based) of a comma-separated line, trimmed; nullopt when there is none.
std::optional<std::string> cell(const std::string& line, std::size_t column) {
  std::size_t start = 0;
  for (std::size_t c = 0; c < column; ++c) {
    start = line.find(',', start);
    if (start == std::string::npos) return std::nullopt;
    ++start;
  }
  return trim(line.substr(start, line.find(',', start) - start));
}

std::optional<double> parse_number(const std::string& s) {
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

// A header cell is a word: it starts with a letter or '_' ("value", "rss_LED1"), so that
// a malformed number ("1e-9x", "-") is an error, not a header.
bool is_word(const std::string& s) {
  return !s.empty() && (std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_');
}

std::vector<double> read_series(const std::string& path, std::size_t column) {
  const std::string name = path == "-" ? "<stdin>" : path;
  std::istringstream in(read_text(path));
  std::vector<double> y;
  std::string line;
  bool first = true;  // the first line that is neither blank nor a comment
  for (int lineno = 1; std::getline(in, line); ++lineno) {
    if (lineno == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // UTF-8 BOM
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const bool may_be_header = first;
    first = false;
    const std::string where = name + ":" + std::to_string(lineno);
    const auto text = cell(line, column);
    const auto v = text ? parse_number(*text) : std::nullopt;
    if (!v) {
      if (may_be_header && (!text || is_word(*text))) continue;  // a header (maybe shorter)
      if (!text) throw std::runtime_error(where + ": no column " + std::to_string(column));
      throw std::runtime_error(where + ": '" + *text + "' is not a number");
    }
    if (!std::isfinite(*v)) throw std::runtime_error(where + ": value must be finite");
    y.push_back(*v);
  }
  if (y.size() < 3)
    throw std::runtime_error(name + ": " + std::to_string(y.size()) +
                             " samples; at least 3 are needed (2 n < N_s, Eq. 1)");
  return y;
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::vector<std::size_t> parse_taus(const std::string& spec, std::size_t n, double rate_hz) {
  if (spec == "octave") return tau_multiples(n, TauSet::octave);
  if (spec == "decade") return tau_multiples(n, TauSet::decade);
  if (spec == "all") return tau_multiples(n, TauSet::all);
  std::vector<double> taus;
  std::istringstream in(spec);
  for (std::string item; std::getline(in, item, ',');) {
    const auto v = parse_number(trim(item));
    if (!v || !std::isfinite(*v) || *v <= 0.0)
      throw std::runtime_error("--taus: '" + trim(item) +
                               "' is not a positive number of seconds (or octave|decade|all)");
    taus.push_back(*v);
  }
  if (taus.empty()) throw std::runtime_error("--taus: empty list");
  auto ms = tau_multiples(n, taus, rate_hz);
  if (ms.empty())
    throw std::runtime_error("--taus: no tau fits " + std::to_string(n) + " samples at " +
                             number(rate_hz) + " Hz (the longest is " +
                             number(static_cast<double>((n - 1) / 2) / rate_hz) + " s)");
  return ms;
}

int run_allan(const AllanOptions& o) {
  if (!std::isfinite(o.rate_hz) || o.rate_hz <= 0.0)
    throw std::runtime_error("--rate: must be finite and > 0");
  if (o.column < 0) throw std::runtime_error("--column: must be >= 0 (0-based), got " + std::to_string(o.column));
  const auto y = read_series(o.path, static_cast<std::size_t>(o.column));
  const auto ms = parse_taus(o.taus, y.size(), o.rate_hz);
  const auto curve = overlapping_adev(y, o.rate_hz, ms);
  const auto fit = fit_white_noise(curve, o.rate_hz);

  if (o.json) {
    auto points = nlohmann::json::array();
    for (const auto& p : curve)
      points.push_back({{"tau_s", p.tau_s}, {"m", p.m}, {"oadev", p.oadev},
                        {"clusters", p.clusters}, {"error", p.error}});
    nlohmann::json white{{"ok", fit.ok}, {"N", nullptr}, {"sigma_tau0", nullptr},
                         {"fit_tau_s", nullptr}, {"points", fit.points}};
    if (fit.ok) {
      white["N"] = fit.N;
      white["sigma_tau0"] = fit.sigma_tau0;
      white["fit_tau_s"] = {fit.fit_tau_lo_s, fit.fit_tau_hi_s};
    } else {
      white["message"] = fit.message;
    }
    const nlohmann::json j{{"rate_hz", o.rate_hz}, {"n", y.size()}, {"points", points},
                           {"white_noise", white}};
    std::cout << j.dump() << "\n";
    return 0;
  }
  std::printf("%zu samples at %g Hz\n", y.size(), o.rate_hz);
  std::printf("%14s %10s %14s %10s %8s\n", "tau_s", "m", "oadev", "clusters", "error%");
  for (const auto& p : curve)
    std::printf("%14.6g %10zu %14.6g %10zu %8.3f\n", p.tau_s, p.m, p.oadev, p.clusters,
                100.0 * p.error);
  if (fit.ok)
    std::printf("white noise: N = %.6g (sigma at 1 s), sigma_tau0 = %.6g, fitted over %g..%g s "
                "(%zu points)\n",
                fit.N, fit.sigma_tau0, fit.fit_tau_lo_s, fit.fit_tau_hi_s, fit.points);
  else
    std::printf("white noise: not found: %s\n", fit.message.c_str());
  return 0;
}

// NOISE.json from an RSS CSV: each LED's overlapping Allan deviation at tau0 (Eq. 4 at
// n = 1: the white sigma of one reading, as `vlp eval field` takes it) over the rows of
// the first still_s seconds, where the receiver is held still.
int run_noise(const AllanOptions& o) {
  if (o.noise_out.empty()) throw std::runtime_error("--map: needs --noise-out NOISE.json (the file --noise reads)");
  if (!(o.still_s > 0.0)) throw std::runtime_error("--still-s: must be a number > 0");
  const RoomMap map = load_map(o.map_path);
  const RssTable table = read_rss_csv(o.path, map);
  for (const auto& w : table.warnings) std::cerr << "vlp allan: warning: " << w << "\n";
  if (table.rows.empty()) throw std::runtime_error(o.path + ": no rows");
  // The still rows: the leading ones within still_s of the first, in time order (Allan
  // variance pairs successive readings; a time that steps back is refused, not read).
  const double t0 = table.rows.front().t;
  std::size_t rows = 0;
  while (rows < table.rows.size() && table.rows[rows].t - t0 <= o.still_s) {
    if (rows > 0 && table.rows[rows].t < table.rows[rows - 1].t)
      throw std::runtime_error(o.path + ":" + std::to_string(table.rows[rows].line) +
                               ": the time steps back in the still rows");
    ++rows;
  }
  nlohmann::json noise = nlohmann::json::object(), report = nlohmann::json::array();
  for (std::size_t i = 0; i < map.leds.size(); ++i) {
    std::vector<double> y;
    for (std::size_t r = 0; r < rows; ++r)
      if (std::isfinite(table.rows[r].rss[i]) && table.rows[r].rss[i] > 0.0) y.push_back(table.rows[r].rss[i]);
    const double sigma = allan_sigma_tau0(y);
    const bool ok = usable_sigma(sigma);
    const std::string& id = map.leds[i].id;
    if (ok) noise[id] = sigma;
    else std::cerr << "vlp allan: warning: " << id << ": " << y.size() << " readings in the still rows, no sigma\n";
    report.push_back({{"led", id}, {"readings", y.size()}, {"sigma_tau0", ok ? nlohmann::json(sigma) : nlohmann::json()}});
  }
  if (noise.empty()) throw std::runtime_error(o.path + ": no LED has 3 readings in the first " + number(o.still_s) + " s");
  std::ofstream out(o.noise_out);
  out << noise.dump(2) << "\n";
  out.close();
  if (!out) throw std::runtime_error(o.noise_out + ": cannot write");
  if (o.json) {
    std::cout << nlohmann::json{{"rows", rows}, {"still_s", o.still_s}, {"leds", report}, {"noise_out", o.noise_out}}.dump()
              << "\n";
  } else {
    std::printf("%zu still rows (the first %g s)\n%-12s %9s %14s\n", rows, o.still_s, "LED", "readings", "sigma_tau0");
    for (const auto& r : report)
      std::printf("%-12s %9zu %14s\n", r["led"].get<std::string>().c_str(), r["readings"].get<std::size_t>(),
                  r["sigma_tau0"].is_null() ? "-" : number(r["sigma_tau0"].get<double>()).c_str());
  }
  return 0;
}

const Registrar reg{
    "allan", "Overlapping Allan deviation and white noise of a series (Table I, Eqs. 1-8)",
    [](CLI::App& app) {
      auto o = std::make_shared<AllanOptions>();
      app.add_option("--rate", o->rate_hz, "Sampling rate in Hz (default 1)");
      app.add_option("--taus", o->taus,
                     "octave (1, 2, 4, ... samples), decade (1, 2, 4, 10, 20, 40, ...), all, or "
                     "a list of taus in seconds T1,T2,... (each rounded to whole samples)");
      app.add_option("--column", o->column,
                     "0-based column of a comma-separated file (default 0); a first line whose "
                     "cell there is a word (starts with a letter) is skipped as a header, lines "
                     "starting with # as comments");
      app.add_flag("--json", o->json,
                   "One JSON object: rate_hz, n, points [{tau_s, m, oadev, clusters, error}], "
                   "white_noise {ok, N, sigma_tau0, fit_tau_s [lo, hi], points, message}");
      app.add_option("--map", o->map_path,
                     "Room map: the file is an RSS CSV (as vlp solve reads it), and each LED's white sigma "
                     "over the still rows goes into --noise-out");
      app.add_option("--noise-out", o->noise_out, "With --map: NOISE.json to write ({\"LED id\": sigma}, what --noise reads)");
      app.add_option("--still-s", o->still_s,
                     "With --map: the rows of the first S seconds, where the receiver is held still (default: all)");
      app.add_option("file", o->path, "One value per line (or CSV), or - for stdin")->required();
      return [o] { return o->map_path.empty() ? run_allan(*o) : run_noise(*o); };
    }};

}  // namespace
}  // namespace vlp::tool
