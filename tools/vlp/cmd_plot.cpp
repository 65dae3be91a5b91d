// vlp plot: figures from the tool's own outputs, drawn by matplotlib (plot.hpp):
//   allan     `vlp allan --json` results, log-log, each with its white-noise fit N / sqrt(tau)
//   track     trajectories from `vlp track --json` / `vlp solve --json`, in the map's room
//   cdf       empirical CDFs of the error_m of `vlp solve|track --json` (or one number a line)
//   hdop-map  HDOP (Eq. 27, ALSQ at the noiseless RSS) or the CRLB RMSE over the room
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "command.hpp"
#include "io.hpp"
#include "plot.hpp"
#include "vlp/alsq.hpp"
#include "vlp/crlb.hpp"
#include "vlp/lambertian.hpp"

namespace vlp::tool {
namespace {

using nlohmann::json;

struct PlotOptions {
  std::vector<std::string> files, labels;
  std::string output, title, map_path, truth_path, quantity = "hdop";
  int grid = 40;
  double sigma = 1e-3;
};

std::string name_of(const std::string& path) { return path == "-" ? "<stdin>" : path; }

std::string label(const PlotOptions& o, std::size_t i) {
  if (i < o.labels.size()) return o.labels[i];
  return std::filesystem::path(o.files[i]).stem().string();
}

// One JSON value per non-blank line, with its line number.
std::vector<std::pair<int, json>> json_lines(const std::string& path) {
  std::istringstream in(read_text(path));
  std::vector<std::pair<int, json>> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n)
    if (line.find_first_not_of(" \t\r") != std::string::npos)
      out.emplace_back(n, parse_json(line, name_of(path) + ":" + std::to_string(n)));
  return out;
}

bool finite_number(const json& j) { return j.is_number() && std::isfinite(j.get<double>()); }

json base(const PlotOptions& o, const char* kind) {
  check_plot_output(o.output);
  return {{"kind", kind}, {"output", o.output}, {"title", o.title}};
}

int plot_allan(const PlotOptions& o) {
  json spec = base(o, "allan");
  json series = json::array();
  for (std::size_t i = 0; i < o.files.size(); ++i) {
    const std::string where = name_of(o.files[i]);
    const json a = parse_json(read_text(o.files[i]), where);
    if (!a.is_object() || !a.contains("points") || !a["points"].is_array())
      throw std::runtime_error(where + ": not the output of `vlp allan --json` (no \"points\")");
    json tau = json::array(), adev = json::array();
    for (const auto& p : a["points"]) {
      if (!p.is_object() || !finite_number(p.value("tau_s", json())) || !finite_number(p.value("oadev", json())))
        throw std::runtime_error(where + ": a point without numeric tau_s and oadev");
      if (p["tau_s"].get<double>() > 0 && p["oadev"].get<double>() > 0) {
        tau.push_back(p["tau_s"]);
        adev.push_back(p["oadev"]);
      }
    }
    if (tau.empty()) throw std::runtime_error(where + ": no point with tau_s > 0 and oadev > 0");
    json s{{"label", label(o, i)}, {"tau_s", tau}, {"adev", adev}, {"fit", nullptr}};
    const json w = a.value("white_noise", json::object());
    if (w.value("ok", false) && finite_number(w.value("N", json())) && w.contains("fit_tau_s") &&
        w["fit_tau_s"].is_array() && w["fit_tau_s"].size() == 2)
      s["fit"] = {{"N", w["N"]}, {"tau_lo_s", w["fit_tau_s"][0]}, {"tau_hi_s", w["fit_tau_s"][1]}};
    series.push_back(s);
  }
  spec["series"] = series;
  run_plot(spec);
  return 0;
}

int plot_track(const PlotOptions& o) {
  json spec = base(o, "track");
  std::optional<RoomMap> map;
  if (!o.map_path.empty()) map = load_map(o.map_path);
  if (map) spec["room"] = plot_room(*map);
  json series = json::array();
  for (std::size_t i = 0; i < o.files.size(); ++i) {
    json x = json::array(), y = json::array();
    for (const auto& [line, row] : json_lines(o.files[i])) {
      if (!row.is_object())
        throw std::runtime_error(name_of(o.files[i]) + ":" + std::to_string(line) + ": not a JSON object");
      // Rows without a position (a track not yet initialised) are gaps, not errors.
      if (finite_number(row.value("x_m", json())) && finite_number(row.value("y_m", json()))) {
        x.push_back(row["x_m"]);
        y.push_back(row["y_m"]);
      }
    }
    if (x.empty())
      throw std::runtime_error(name_of(o.files[i]) + ": no positions (x_m, y_m): not `vlp track|solve --json` output?");
    series.push_back({{"label", label(o, i)}, {"x_m", x}, {"y_m", y}});
  }
  spec["series"] = series;
  if (!o.truth_path.empty()) {
    if (!map) throw std::runtime_error("--truth needs --map (to read the RSS CSV)");
    const RssTable t = read_rss_csv(o.truth_path, *map);
    const auto ix = t.extra_index("true_x_m"), iy = t.extra_index("true_y_m");
    if (!ix || !iy) throw std::runtime_error(o.truth_path + ": no true_x_m and true_y_m columns");
    json x = json::array(), y = json::array();
    for (const auto& r : t.rows)
      if (std::isfinite(r.extra[*ix]) && std::isfinite(r.extra[*iy])) {
        x.push_back(r.extra[*ix]);
        y.push_back(r.extra[*iy]);
      }
    spec["truth"] = {{"x_m", x}, {"y_m", y}};
  }
  run_plot(spec);
  return 0;
}

int plot_cdf(const PlotOptions& o) {
  json spec = base(o, "cdf");
  json series = json::array();
  for (std::size_t i = 0; i < o.files.size(); ++i) {
    json errors = json::array();
    for (const auto& [line, row] : json_lines(o.files[i])) {
      const json e = row.is_object() ? row.value("error_m", json()) : row;
      if (e.is_null()) continue;  // a row without truth, or a failed fix
      if (!finite_number(e) || e.get<double>() < 0)
        throw std::runtime_error(name_of(o.files[i]) + ":" + std::to_string(line) +
                                 ": error_m must be a number >= 0");
      errors.push_back(e);
    }
    if (errors.empty())
      throw std::runtime_error(name_of(o.files[i]) +
                               ": no errors (error_m comes from `vlp solve|track --json` on a CSV with "
                               "true_x_m,true_y_m)");
    series.push_back({{"label", label(o, i)}, {"errors_m", errors}});
  }
  spec["series"] = series;
  run_plot(spec);
  return 0;
}

int plot_hdop_map(const PlotOptions& o) {
  if (o.grid < 2 || o.grid > 200) throw std::runtime_error("--grid must be 2-200");
  if (!(std::isfinite(o.sigma) && o.sigma > 0)) throw std::runtime_error("--sigma must be finite and > 0");
  json spec = base(o, "hdop-map");
  const RoomMap map = load_map(o.map_path);
  spec["room"] = plot_room(map);
  spec["nx"] = spec["ny"] = o.grid;
  json values = json::array();
  if (o.quantity == "hdop") {
    // HDOP of an ALSQ fix at the noiseless RSS of each cell centre: the geometry alone.
    const PositionSolver solver(map);
    const double z = map.receiver.height_m;
    for (int j = 0; j < o.grid; ++j)
      for (int i = 0; i < o.grid; ++i) {
        const Eigen::Vector3d r((i + 0.5) * map.size_m.x() / o.grid, (j + 0.5) * map.size_m.y() / o.grid, z);
        Eigen::VectorXd p(static_cast<Eigen::Index>(map.leds.size()));
        for (std::size_t k = 0; k < map.leds.size(); ++k)
          p[static_cast<Eigen::Index>(k)] = rss(map.leds[k], map.receiver.lambertian_order, r, map.receiver.normal);
        const Fix f = solver.solve(p, {}, r);
        values.push_back(f.ok() && std::isfinite(f.hdop) ? json(f.hdop) : json(nullptr));
      }
    spec["quantity"] = "HDOP (Eq. 27)";
    spec["log"] = true;
  } else {
    RssNoiseModel noise;
    noise.variance.assign(map.leds.size(), o.sigma * o.sigma);
    for (const double v : crlb_map(map, noise, o.grid, o.grid))
      values.push_back(std::isfinite(v) ? json(v) : json(nullptr));
    char q[64];
    std::snprintf(q, sizeof q, "CRLB RMSE [m] at RSS sigma %g", o.sigma);
    spec["quantity"] = q;
    spec["log"] = true;
  }
  spec["values"] = values;
  run_plot(spec);
  return 0;
}

const Registrar reg{
    "plot", "Figures (SVG or PNG, matplotlib): allan, track, cdf, hdop-map", [](CLI::App& app) {
      auto o = std::make_shared<PlotOptions>();
      app.require_subcommand(1);
      const auto common = [&](CLI::App* s, bool files) {
        s->add_option("-o,--output", o->output, "FILE.svg or FILE.png")->required();
        s->add_option("--title", o->title, "Title above the plot");
        if (files) {
          s->add_option("--label", o->labels, "Legend label of each input in order (default: file names)");
          s->add_option("files", o->files, "Input files, - for stdin")->required();
        }
      };
      auto* allan = app.add_subcommand("allan", "Allan deviation curves of `vlp allan --json` with their white-noise fits");
      common(allan, true);
      auto* track = app.add_subcommand("track", "Trajectories of `vlp track --json` or `vlp solve --json` output");
      common(track, true);
      track->add_option("--map", o->map_path, "Room map TOML: walls and LEDs");
      track->add_option("--truth", o->truth_path, "RSS CSV with true_x_m,true_y_m (needs --map)");
      auto* cdf = app.add_subcommand("cdf", "Error CDFs from error_m of `vlp solve|track --json` (or one number a line)");
      common(cdf, true);
      auto* hmap = app.add_subcommand("hdop-map", "HDOP or the CRLB RMSE over the room of a map");
      common(hmap, false);
      hmap->add_option("--map", o->map_path, "Room map TOML")->required();
      hmap->add_option("--quantity", o->quantity, "hdop (Eq. 27) or crlb")
          ->check(CLI::IsMember({"hdop", "crlb"}))
          ->capture_default_str();
      hmap->add_option("--grid", o->grid, "Cells per side")->capture_default_str();
      hmap->add_option("--sigma", o->sigma, "RSS noise sigma of every LED, for crlb")->capture_default_str();
      return [o, allan, track, cdf] {
        if (allan->parsed()) return plot_allan(*o);
        if (track->parsed()) return plot_track(*o);
        if (cdf->parsed()) return plot_cdf(*o);
        return plot_hdop_map(*o);
      };
    }};

}  // namespace
}  // namespace vlp::tool
