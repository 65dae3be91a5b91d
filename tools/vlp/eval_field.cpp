#include "eval_field.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <numbers>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "estimator_options.hpp"
#include "io.hpp"
#include "vlp/field.hpp"

namespace vlp::tool {
namespace {

namespace fs = std::filesystem;

// The room of OB_GINS_VLP's dataset/1203 as its README and code define it (x North, y
// East; the authors' nominal constants), used when the folder brings no room.toml. Same
// content as tests/data/ob-gins-vlp-1203/room.toml.
constexpr const char* kObGinsRoom = R"(
[room]
name = "ob-gins-vlp-1203"
size_m = [6.5, 4.0, 2.9]
[receiver]
height_m = 0.31
lambertian_order = 1.0
model_tilt_error = 0.1
[[led]]
id = "LED1"
position_m = [1.342, 0.351, 2.832]
lambertian_order = 0.7
gain = 260.3664
model_error = 0.1
[[led]]
id = "LED2"
position_m = [1.150, 3.560, 2.841]
lambertian_order = 0.9
gain = 292.3724
model_error = 0.1
[[led]]
id = "LED3"
position_m = [3.305, 1.711, 2.840]
lambertian_order = 0.9
gain = 203.2128
model_error = 0.1
[[led]]
id = "LED4"
position_m = [6.249, 3.500, 2.833]
lambertian_order = 1.0
gain = 247.6656
model_error = 0.1
[[led]]
id = "LED5"
position_m = [5.972, 0.352, 2.839]
lambertian_order = 1.0
gain = 229.1224
model_error = 0.1
)";

// Whitespace-separated numbers per line; blank and # lines skipped. lines: each row's
// line number in the file. finite: every cell must be (an IMU or truth file; a VLP
// row's time is checked by its reader, its RSS may be nan). The first column is time
// and must increase from row to row: the readers match and integrate by it.
std::vector<std::vector<double>> read_table(const fs::path& p, bool finite, std::vector<int>* lines = nullptr) {
  std::ifstream in(p);
  if (!in) throw std::runtime_error(p.string() + ": cannot open file");
  std::vector<std::vector<double>> rows;
  std::string line;
  int lineno = 0;
  const auto fail = [&](const std::string& message) {
    throw std::runtime_error(p.string() + ":" + std::to_string(lineno) + ": " + message);
  };
  const auto cell_text = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return std::string(buf);
  };
  while (std::getline(in, line)) {
    ++lineno;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    std::istringstream ss(line);
    std::vector<double> row;
    std::string cell;
    while (ss >> cell) {
      // As the RSS CSV reads a cell (stod called 1e-310, a subnormal, "not a number").
      double v = 0.0;
      const std::errc ec = parse_number(cell, v);
      if (ec == std::errc::result_out_of_range) fail("'" + cell + "' is beyond the range of a double");
      if (ec != std::errc()) fail("'" + cell + "' is not a number");
      if (finite && !std::isfinite(v)) fail("'" + cell + "' is not a finite number");
      row.push_back(v);
    }
    if (row.empty()) continue;
    if (!rows.empty() && std::isfinite(row[0]) && std::isfinite(rows.back()[0]) && !(row[0] > rows.back()[0]))
      fail("time " + cell_text(row[0]) + " does not follow the previous row's " + cell_text(rows.back()[0]));
    rows.push_back(std::move(row));
    if (lines) lines->push_back(lineno);
  }
  return rows;
}

// "what" of each run from the README's table rows: | `VLP_x.txt` | ... | what |
std::map<std::string, std::string> readme_descriptions(const fs::path& dir) {
  std::map<std::string, std::string> out;
  if (!fs::is_regular_file(dir / "README.md")) return out;  // a FIFO there would hang the read
  std::ifstream in(dir / "README.md");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("| `VLP_", 0) != 0) continue;
    const auto a = line.find('`') + 1, b = line.find('`', a);
    const auto last = line.find_last_of('|');
    const auto prev = line.find_last_of('|', last - 1);
    if (b == std::string::npos || prev == std::string::npos) continue;
    std::string what = line.substr(prev + 1, last - prev - 1);
    what.erase(0, what.find_first_not_of(' '));
    what.erase(what.find_last_not_of(' ') + 1);
    out[line.substr(a, b - a)] = what;
  }
  return out;
}

// The README: an IMU file holds t, three velocity and three angle increments per 200 Hz
// sample, the angles in degrees about the forward, right and down axes (OB_GINS's
// imu_type 3). The turn about the down axis is the heading change from North (x) towards
// East (y). Per row: the sum of the increments since the previous row, from the IMU file
// that spans the rows; empty when none does.
using ImuTable = std::vector<std::vector<double>>;

// The IMU file whose samples span the rows' times t (nullptr: none does).
const ImuTable* spanning_imu(const std::vector<ImuTable>& imus, const std::vector<double>& t) {
  if (t.empty()) return nullptr;
  for (const auto& imu : imus)
    if (!imu.empty() && imu.front().size() >= 7 && imu.front()[0] <= t.front() && imu.back()[0] >= t.back())
      return &imu;
  return nullptr;
}

std::vector<double> gyro_turns(const std::vector<ImuTable>& imus, const std::vector<double>& t) {
  const ImuTable* imu = spanning_imu(imus, t);
  if (!imu) return {};
  std::vector<double> turn(t.size(), 0.0);
  std::size_t k = 0;
  while (k < imu->size() && (*imu)[k][0] <= t.front()) ++k;
  for (std::size_t r = 1; r < t.size(); ++r)
    for (; k < imu->size() && (*imu)[k][0] <= t[r]; ++k)
      if ((*imu)[k].size() >= 7) turn[r] += (*imu)[k][6] * std::numbers::pi / 180.0;
  return turn;
}

// The runs' OB_GINS configs (*.yaml beside them, the README's table): per VLP file, the
// initial heading (`initatt`'s yaw) and the IMU's yaw on the carrier (`bodyangle`'s),
// in radians. Only these three keys are read, each a one-line value.
struct RunConfig {
  double initial_heading_rad = std::numeric_limits<double>::quiet_NaN();
  double imu_yaw_rad = std::numeric_limits<double>::quiet_NaN();
};
std::map<std::string, RunConfig> read_run_configs(const fs::path& dir) {
  std::map<std::string, RunConfig> out;
  const auto third = [](const std::string& line) {  // "key: [a, b, c]  # ..." -> c
    const auto open = line.find('['), close = line.find(']');
    if (open == std::string::npos || close == std::string::npos || close < open) return std::nan("");
    std::stringstream ss(line.substr(open + 1, close - open - 1));
    std::string a, b, c;
    if (!std::getline(ss, a, ',') || !std::getline(ss, b, ',') || !std::getline(ss, c, ',')) return std::nan("");
    try {
      return std::stod(c) * std::numbers::pi / 180.0;
    } catch (const std::exception&) {
      return std::nan("");
    }
  };
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().extension() != ".yaml") continue;
    std::ifstream in(e.path());
    std::string line, vlp;
    RunConfig rc;
    while (std::getline(in, line)) {
      const std::string key = line.substr(0, line.find(':'));
      if (key == "vlpfile") {
        const auto q1 = line.find('"'), q2 = line.rfind('"');
        if (q1 != std::string::npos && q2 > q1) vlp = fs::path(line.substr(q1 + 1, q2 - q1 - 1)).filename().string();
      } else if (key == "initatt") {
        rc.initial_heading_rad = third(line);
      } else if (key == "bodyangle") {
        rc.imu_yaw_rad = third(line);
      }
    }
    if (!vlp.empty()) out[vlp] = rc;
  }
  return out;
}

// Per row: the carrier's tilt slopes from the mean specific force over the second about
// the row (cart accelerations average out), the IMU's axes turned by its yaw on the
// carrier into the carrier's (forward, right); the normal leans against the force's
// horizontal part. Empty when no IMU file spans the rows.
std::vector<Eigen::Vector2d> accel_slopes(const std::vector<ImuTable>& imus, const std::vector<double>& t,
                                          double imu_yaw_rad) {
  const ImuTable* imu = spanning_imu(imus, t);
  if (!imu || !std::isfinite(imu_yaw_rad)) return {};
  const Eigen::Matrix2d Cbv = Eigen::Rotation2Dd(imu_yaw_rad).toRotationMatrix();
  std::vector<Eigen::Vector2d> out;
  std::size_t lo = 0;
  for (const double tr : t) {
    while (lo < imu->size() && (*imu)[lo][0] <= tr - 0.5) ++lo;
    Eigen::Vector3d f = Eigen::Vector3d::Zero();
    for (std::size_t k = lo; k < imu->size() && (*imu)[k][0] <= tr + 0.5; ++k)
      if ((*imu)[k].size() >= 7) f += Eigen::Vector3d((*imu)[k][1], (*imu)[k][2], (*imu)[k][3]);
    if (!(std::abs(f.z()) > 0.0)) return {};
    out.push_back(-(Cbv * f.head<2>()) / std::abs(f.z()));
  }
  return out;
}

std::vector<FieldRun> read_runs(const fs::path& dir, const RoomMap& map) {
  if (!fs::is_directory(dir)) throw std::runtime_error(dir.string() + ": not a directory");
  std::vector<fs::path> vlp_files, truth_files, imu_files;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (!e.is_regular_file() || e.path().extension() != ".txt") continue;
    if (name.rfind("VLP_", 0) == 0) vlp_files.push_back(e.path());
    if (name.rfind("ground_truth_", 0) == 0) truth_files.push_back(e.path());
    if (name.size() > 8 && name.compare(name.size() - 8, 8, "_imu.txt") == 0) imu_files.push_back(e.path());
  }
  std::vector<ImuTable> imus;
  for (const auto& f : imu_files) imus.push_back(read_table(f, true));
  const auto configs = read_run_configs(dir);
  std::sort(vlp_files.begin(), vlp_files.end());
  if (vlp_files.empty()) throw std::runtime_error(dir.string() + ": no VLP_*.txt runs");
  std::vector<std::vector<std::vector<double>>> truths;
  for (const auto& t : truth_files) truths.push_back(read_table(t, true));
  const auto descriptions = readme_descriptions(dir);
  const std::size_t n = map.leds.size();
  std::vector<FieldRun> runs;
  for (const auto& vf : vlp_files) {
    std::vector<int> lines;
    const auto rows = read_table(vf, false, &lines);
    if (rows.empty()) throw std::runtime_error(vf.string() + ": no rows");
    // The truth file that shares the most time stamps with this run.
    std::size_t best = truths.size(), best_common = 0;
    std::vector<std::map<long long, std::size_t>> index(truths.size());
    for (std::size_t j = 0; j < truths.size(); ++j) {
      for (std::size_t r = 0; r < truths[j].size(); ++r)
        if (truths[j][r].size() >= 4) index[j][std::llround(truths[j][r][0])] = r;
      std::size_t common = 0;
      for (const auto& row : rows) common += !row.empty() && index[j].count(std::llround(row[0]));
      if (common > best_common) best = j, best_common = common;
    }
    if (best == truths.size())
      throw std::runtime_error(vf.string() + ": no ground_truth_*.txt shares its time stamps");
    FieldRun run;
    run.name = vf.filename().string();
    const auto d = descriptions.find(run.name);
    run.description = d == descriptions.end() ? "" : d->second;
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const auto& row = rows[k];
      // Exactly: with more columns, another map's LEDs would be read as these.
      if (row.size() != 4 + 2 * n)
        throw std::runtime_error(vf.string() + ":" + std::to_string(lines[k]) + ": " + std::to_string(row.size()) +
                                 " columns, " + std::to_string(4 + 2 * n) + " expected (t, x, y, z, RSS and std of " +
                                 std::to_string(n) + " LEDs of the map)");
      if (!std::isfinite(row[0]))
        throw std::runtime_error(vf.string() + ":" + std::to_string(lines[k]) + ": the time is not finite");
      // A row the truth file lacks is kept, its truth NaN: the estimators run through it.
      const auto it = index[best].find(std::llround(row[0]));
      run.t_s.push_back(row[0]);
      Eigen::VectorXd rss(static_cast<Eigen::Index>(n));
      std::vector<bool> flags(n);
      for (std::size_t i = 0; i < n; ++i) {
        rss[static_cast<Eigen::Index>(i)] = row[4 + i] > 0.0 ? row[4 + i] : std::nan("");
        flags[i] = row[4 + n + i] >= 1.0;  // the README: a std of 1 or more is the authors' blockage flag
      }
      run.rss.push_back(rss);
      run.flagged.push_back(std::move(flags));
      if (it == index[best].end())
        run.truth_m.push_back(Eigen::Vector2d::Constant(std::nan("")));
      else
        run.truth_m.emplace_back(truths[best][it->second][1], truths[best][it->second][2]);
      run.reference_m.emplace_back(row[1], row[2]);
    }
    run.gyro_turn_rad = gyro_turns(imus, run.t_s);
    if (const auto c = configs.find(run.name); c != configs.end()) {
      run.accel_slopes = accel_slopes(imus, run.t_s, c->second.imu_yaw_rad);
      run.initial_heading_rad = c->second.initial_heading_rad;
    }
    runs.push_back(std::move(run));
  }
  return runs;
}

// The receiver's mounting on the cart, as calibrated (degrees about the carrier's axes).
nlohmann::json mount_deg(const FieldRunResult& r) {
  const auto m = r.calibration.carrier_tilt.find(0);
  if (!r.accel || m == r.calibration.carrier_tilt.end()) return nullptr;
  return {std::atan(m->second.x()) * 180.0 / std::numbers::pi, std::atan(m->second.y()) * 180.0 / std::numbers::pi};
}

// The receiver order calibrated on the other runs (--fit receiver), with its standard error.
nlohmann::json receiver_order(const FieldRunResult& r) {
  const Calibration& c = r.calibration;
  if (!std::isfinite(c.receiver_order)) return nullptr;
  return {{"value", c.receiver_order}, {"se", c.receiver_order_se}};
}

// Where the run's Allan sigma came from; without one (a static start too short) the
// Eq. 22 column is C_R I, the equal weights' fix.
std::string allan_note(const FieldRunResult& r) {
  std::size_t measured = 0;
  for (const double s : r.allan_sigma) measured += usable_sigma(s);
  const auto plural = [](std::size_t n, const char* what) {
    return std::to_string(n) + " " + what + (n == 1 ? "" : "s");
  };
  if (measured == 0)
    return "; no Allan sigma (its static start: " + plural(r.static_rows, "row") + "): the Eq. 22 fix is C_R I";
  std::string note = "; Allan sigma from the first " + plural(r.static_rows, "static row");
  const auto without = static_cast<std::size_t>(r.allan_sigma.size()) - measured;
  if (without > 0) note += " (" + plural(without, "LED") + " without: C_R)";
  return note;
}

std::string receiver_note(const FieldRunResult& r) {
  const Calibration& c = r.calibration;
  if (!std::isfinite(c.receiver_order)) return "";
  char buf[96];
  std::snprintf(buf, sizeof buf, " (receiver order %.2f +- %.2f)", c.receiver_order, c.receiver_order_se);
  return buf;
}

// statuses: the estimator reports one per row (the authors' solution does not).
nlohmann::json to_json(const FieldErrors& e, bool statuses = true) {
  return {{"rows", e.rows}, {"without_position", e.rows - e.positioned}, {"mean_m", e.mean_m}, {"rms_m", e.rms_m},
          {"p90_m", e.p90_m}, {"max_m", e.max_m}, {"outside_room", e.outside_room},
          {"ok", statuses ? nlohmann::json(e.ok) : nlohmann::json()},
          {"ok_far", statuses ? nlohmann::json(e.ok_far) : nlohmann::json()}, {"inside_95", e.inside_95}};
}

void print_row(const char* name, const FieldErrors& e, bool statuses = true) {
  std::printf("  %-32s %6.3f %6.3f %6.3f %6.3f %7zu %7zu", name, e.mean_m, e.rms_m, e.p90_m, e.max_m,
              e.rows - e.positioned, e.outside_room);
  if (statuses)
    std::printf(" %4zu %6zu", e.ok, e.ok_far);
  else
    std::printf(" %4s %6s", "-", "-");
  if (std::isfinite(e.inside_95)) std::printf(" %8.0f%%", 100.0 * e.inside_95);
  std::printf("\n");
}

void print_block(const char* title, const FieldErrors& ref, const FieldErrors& eq, const FieldErrors& al,
                 const FieldErrors& mo, const FieldErrors& tr, const BlockageScore& b) {
  std::printf("%s\n  %-32s %6s %6s %6s %6s %7s %7s %4s %6s %9s\n", title, "estimator", "mean", "rms", "p90", "max",
              "no_pos", "outside", "ok", "ok>0.5", "in_95%ell");
  print_row("authors' own solution", ref, false);
  print_row("ALSQ, equal weights (Eq. 15)", eq);
  print_row("ALSQ, R = diag(s^2 Allan) (Eq.22)", al);
  print_row("ALSQ, R with the model error", mo);
  print_row("tracker (EKF)", tr);
  if (b.flagged > 0)
    std::printf("  blockage: %zu of %zu flagged cells rejected (%.0f%%), %zu of %zu unflagged (%.1f%%)\n", b.detected,
                b.flagged, 100.0 * b.detected / b.flagged, b.false_alarms, b.unflagged,
                b.unflagged ? 100.0 * b.false_alarms / b.unflagged : 0.0);
}

// One line per row: the truth, the tracker (status, position, its standard deviations,
// tilt, the LEDs it rejected, why it is not ok) and the frame's fix, for plots and for
// looking into a run.
void write_rows(const std::string& path, const RoomMap& map, const std::vector<FieldRun>& runs, const FieldStudy& st) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << "run,t_s,true_x_m,true_y_m,track_status,track_x_m,track_y_m,track_sd_x_m,track_sd_y_m,track_error_m,"
         "tilt_x,tilt_y,fix_status,fix_x_m,fix_y_m,fix_error_m,rejected,flagged,fix_message,track_message\n";
  out.precision(10);
  const auto quoted = [](const std::string& v) {  // RFC 4180, for a file name with a comma or quote
    if (v.find_first_of(",\"\r\n") == std::string::npos) return v;
    std::string q = "\"";
    for (const char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  };
  const auto leds = [&](const auto& pick) {
    std::string s;
    for (std::size_t i = 0; i < map.leds.size(); ++i)
      if (pick(i)) s += (s.empty() ? "" : " ") + map.leds[i].id;
    return s;
  };
  for (std::size_t k = 0; k < st.runs.size() && k < runs.size(); ++k) {
    const FieldRun& run = runs[k];
    for (std::size_t r = 0; r < st.runs[k].outputs.size() && r < run.truth_m.size(); ++r) {
      const TrackerOutput& o = st.runs[k].outputs[r];
      const Eigen::Vector2d& truth = run.truth_m[r];
      const Eigen::Vector2d fix = o.fix.position_m.head<2>();
      const auto sd = [&](int axis) { return o.have_track ? std::sqrt(o.covariance(axis, axis)) : std::nan(""); };
      out << quoted(run.name) << ',' << run.t_s[r] << ',' << truth.x() << ',' << truth.y() << ','
          << to_string(o.step.status) << ',' << o.position_m.x() << ',' << o.position_m.y() << ',' << sd(0) << ','
          << sd(1) << ',' << (o.position_m - truth).norm() << ',' << o.tilt.x() << ',' << o.tilt.y() << ','
          << to_string(o.fix.status) << ',' << fix.x() << ',' << fix.y() << ','
          << (o.fix.has_position() ? (fix - truth).norm() : std::nan("")) << ','
          << leds([&](std::size_t i) { return std::find(o.rejected.begin(), o.rejected.end(), i) != o.rejected.end(); })
          << ','
          << leds([&](std::size_t i) {
               return r < run.flagged.size() && i < run.flagged[r].size() && run.flagged[r][i];
             })
          << ',' << quoted(o.fix.message) << ',' << quoted(o.step.message) << '\n';
    }
  }
  if (!out.flush()) throw std::runtime_error(path + ": write failed");
}

}  // namespace

int run_field(const FieldOptions& o) {
  const fs::path dir(o.dir);
  RoomMap map;
  std::string map_source;
  if (!o.map_path.empty()) {
    map = load_map(o.map_path);
    map_source = o.map_path;
  } else if (fs::exists(dir / "room.toml")) {
    map_source = (dir / "room.toml").string();
    map = load_map(map_source);
  } else {
    map = parse_map(kObGinsRoom, "the built-in OB_GINS_VLP 1203 room");
    map_source = "the built-in OB_GINS_VLP 1203 room (README constants)";
  }
  FieldConfig cfg;
  EstimatorOptions est;
  est.tilt = o.tilt;
  cfg.tracker.ekf.estimate_tilt = est.apply_tilt(map);
  cfg.calibration = parse_fit(o.fit);
  cfg.calibration.survey_tilt_sigma = o.survey_tilt_sigma;
  cfg.tracker.ekf.tilt_sigma = o.tilt_sigma;
  cfg.tracker.ekf.tilt_tau_s = o.tilt_tau_s;
  cfg.use_gyro = o.gyro;
  cfg.survey_carrier_tilt = o.survey_carrier;
  cfg.use_accel = o.accel;
  cfg.accel_tilt_sigma = o.accel_tilt_sigma;
  cfg.tracker.ekf.accel_noise_mps2 = o.accel_noise_mps2;
  cfg.tracker.ekf.estimate_gain = o.gain == "estimate";
  cfg.tracker.ekf.gain_sigma = o.gain_sigma;
  cfg.tracker.ekf.gain_tau_s = o.gain_tau_s;
  const std::vector<FieldRun> runs = read_runs(dir, map);
  std::stringstream names(o.calibrate_on);
  for (std::string name; std::getline(names, name, ',');) {
    if (std::none_of(runs.begin(), runs.end(), [&](const FieldRun& r) { return r.name == name; }))
      throw std::runtime_error("--calibrate-on: no run '" + name + "' in " + o.dir);
    cfg.calibrate_on.push_back(name);
  }
  const FieldStudy st = run_field_study(map, runs, cfg);
  if (!o.rows_path.empty()) write_rows(o.rows_path, map, runs, st);

  if (o.json) {
    nlohmann::json jr = nlohmann::json::array();
    for (const auto& r : st.runs)
      jr.push_back({{"run", r.name}, {"description", r.description}, {"calibrated_on", r.calibrated_on},
                    {"static_rows", r.static_rows}, {"rows_without_truth", r.rows_without_truth}, {"gyro", r.gyro}, {"accel", r.accel},
                    {"mount_tilt_deg", mount_deg(r)}, {"receiver_order", receiver_order(r)},
                    {"authors", to_json(r.reference, false)}, {"equal", to_json(r.equal)},
                    {"allan", to_json(r.allan)}, {"model_error", to_json(r.model)}, {"track", to_json(r.track)},
                    {"blockage", {{"flagged", r.blockage.flagged}, {"detected", r.blockage.detected},
                                  {"unflagged", r.blockage.unflagged}, {"false_alarms", r.blockage.false_alarms}}}});
    std::cout << nlohmann::json{{"map", map_source}, {"fit", o.fit}, {"tilt", o.tilt}, {"gain", o.gain}, {"runs", jr},
                                {"all", {{"authors", to_json(st.reference, false)}, {"equal", to_json(st.equal)},
                                         {"allan", to_json(st.allan)}, {"model_error", to_json(st.model)},
                                         {"track", to_json(st.track)}}}}
                     .dump()
              << "\n";
    return 0;
  }
  std::printf("field runs in %s; map %s; constants fitted (--fit %s, --survey-tilt %g) on %s; tilt %s; gain %s\n",
              o.dir.c_str(), map_source.c_str(), o.fit.c_str(), o.survey_tilt_sigma,
              o.calibrate_on.empty() ? "the other runs" : o.calibrate_on.c_str(), o.tilt.c_str(), o.gain.c_str());
  std::printf("horizontal error, m; no_pos: rows without a position; ok: rows reported ok; ok>0.5: reported ok,\n"
              "> 0.5 m from the truth; in_95%%ell: truth inside the 95%% error ellipse of the reported covariance\n");
  for (const auto& r : st.runs) {
    const std::string title = r.name + (r.description.empty() ? "" : " (" + r.description + ")") + ": " +
                              std::to_string(r.equal.rows) + " rows" +
                              (r.rows_without_truth == 0
                                   ? std::string(", ")
                                   : " with ground truth (" + std::to_string(r.rows_without_truth) +
                                         " more without: tracked, not scored), ") +
                              (r.calibrated_on.empty() ? "nominal constants (no other run to calibrate on)"
                                                       : "calibrated on " + r.calibrated_on) +
                              receiver_note(r) + allan_note(r) +
                              (r.accel  ? "; tilt from its accelerometer and gyro"
                               : r.gyro ? "; tilt turned with its gyro"
                                        : "");
    print_block(title.c_str(), r.reference, r.equal, r.allan, r.model, r.track, r.blockage);
  }
  print_block("all runs", st.reference, st.equal, st.allan, st.model, st.track, st.blockage);
  return 0;
}

}  // namespace vlp::tool
