// vlp calibrate: each LED's constants fitted from a survey (calibrate.hpp), written as a
// calibrated map whose model_error the noise model of every other subcommand and
// vlp-track uses. Several survey files are several recordings: the model error is then
// cross-validated file by file, the error the map makes on a recording it was not fitted on.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "command.hpp"
#include "estimator_options.hpp"
#include "io.hpp"
#include "vlp/alsq.hpp"
#include "vlp/calibrate.hpp"
#include "vlp/config_error.hpp"

namespace vlp::tool {
namespace {

struct CalibrateOptions {
  std::string map_path, out_path, fit = "gain", tilt = "map";
  std::vector<std::string> survey_paths;
  int folds = 5;
  bool json = false;
};

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string percent(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f%%", 100.0 * v);
  return buf;
}

int run_calibrate(const CalibrateOptions& o) {
  RoomMap map = load_map(o.map_path);
  EstimatorOptions tilt;
  tilt.tilt = o.tilt;
  if (tilt.apply_tilt(map)) throw std::runtime_error("--tilt estimate is not for a survey: give the receiver's known tilt");
  CalibrationConfig cfg = parse_fit(o.fit);
  cfg.folds = o.folds;
  std::vector<SurveyRow> survey;
  std::string surveys;  // the files, for the map's header
  for (std::size_t f = 0; f < o.survey_paths.size(); ++f) {
    const std::string& path = o.survey_paths[f];
    surveys += (surveys.empty() ? "" : ", ") + path;
    const RssTable table = read_rss_csv(path, map);
    for (const auto& w : table.warnings) std::cerr << "vlp calibrate: warning: " << w << "\n";
    const auto tx = table.extra_index("true_x_m"), ty = table.extra_index("true_y_m");
    const auto tz = table.extra_index("true_z_m");
    if (!tx || !ty) throw std::runtime_error(path + ": a survey needs true_x_m and true_y_m columns");
    std::size_t untrue = 0;
    int first_untrue = 0;
    for (const auto& row : table.rows) {
      SurveyRow s;
      s.position_m = {row.extra[*tx], row.extra[*ty],
                      tz && std::isfinite(row.extra[*tz]) ? row.extra[*tz] : map.receiver.height_m};
      if (!s.position_m.allFinite()) {  // a row without its truth is no survey point
        if (untrue++ == 0) first_untrue = row.line;
        continue;
      }
      // Truth outside the room is in another frame, or wrong: it would fit nonsense.
      const Eigen::Vector3d& q = s.position_m;
      const double m = AlsqConfig{}.outside_room_margin_m;
      if (!(q.x() >= -m && q.y() >= -m && q.x() <= map.size_m.x() + m && q.y() <= map.size_m.y() + m &&
            q.z() >= 0.0 && q.z() <= map.size_m.z()))
        throw std::runtime_error(path + ":" + std::to_string(row.line) + ": truth (" + number(q.x()) + ", " +
                                 number(q.y()) + ", " + number(q.z()) + ") m is outside the map's room (x, y in [0, " +
                                 number(map.size_m.x()) + "] x [0, " + number(map.size_m.y()) + "] within " +
                                 number(m) + " m, z in [0, " + number(map.size_m.z()) + "])");
      s.rss = Eigen::Map<const Eigen::VectorXd>(row.rss.data(), static_cast<Eigen::Index>(row.rss.size()));
      s.normal = map.receiver.normal;
      s.recording = static_cast<int>(f);
      survey.push_back(std::move(s));
    }
    if (untrue > 0)
      std::cerr << "vlp calibrate: warning: " << path << ":" << first_untrue << ": " << untrue << " of "
                << table.rows.size() << " rows without true_x_m and true_y_m left out of the survey (the first here)\n";
  }
  if (survey.empty()) throw std::runtime_error(surveys + ": no row with true_x_m and true_y_m, nothing to calibrate on");
  const Calibration cal = calibrate(map, survey, cfg);

  std::vector<std::string> notes;
  for (const LedFit& f : cal.leds) {
    std::ostringstream n;
    if (!f.fitted) {
      n << "not calibrated: " << f.message;
    } else {
      n << "calibrated (--fit " << o.fit << ") from " << f.readings << " readings, " << f.rejected
        << " rejected: gain " << f.gain << " +- " << f.gain_se;
      if (cfg.fit_order) n << ", order " << f.order << " +- " << f.order_se;
      if (cfg.fit_position)
        n << ", x " << f.position_xy.x() << " +- " << f.position_se.x() << ", y " << f.position_xy.y() << " +- "
          << f.position_se.y() << " m";
      if (cfg.fit_axis) n << ", axis slopes " << f.axis_slope.transpose() << " +- " << f.axis_se.transpose();
      n << "; residual RMS " << percent(f.residual_rms) << ", cross-validated own error " << percent(f.model_error)
        << " (model_error)";
    }
    notes.push_back(n.str());
  }
  std::string receiver_note;
  if (cfg.fit_receiver_order && std::isfinite(cal.receiver_order)) {
    std::ostringstream n;
    n << "\nReceiver order " << cal.receiver_order << " +- " << cal.receiver_order_se
      << " (fitted, shared by all LEDs).";
    receiver_note = n.str();
  }
  const std::string shared = "Model error shared by the LEDs (cross-validated): common gain " +
                             percent(cal.model_gain_error) + " (model_gain_error), receiver tilt slope " +
                             std::to_string(cal.model_tilt_error) + " (model_tilt_error); " + cal.model_error_message + ".";
  receiver_note += "\n" + shared;
  const std::string header = "Calibrated by `vlp calibrate --fit " + o.fit + "` from " + surveys + " (" +
                             std::to_string(survey.size()) + " survey rows), starting from " + o.map_path + ".\n" +
                             cal.message + "." + receiver_note;
  const std::string text = format_map(cal.map, header, notes);
  try {
    parse_map(text, o.out_path);  // what we write must read back
  } catch (const ConfigError& e) {
    throw std::runtime_error(std::string("the calibrated map would not read back, not written: ") + e.what());
  }
  {
    std::ofstream out(o.out_path);
    if (!(out << text)) throw std::runtime_error(o.out_path + ": cannot write");
  }

  if (o.json) {
    nlohmann::json leds = nlohmann::json::array();
    for (const LedFit& f : cal.leds) {
      nlohmann::json j{{"id", f.id}, {"fitted", f.fitted}, {"readings", f.readings}, {"rejected", f.rejected},
                       {"message", f.message}};
      if (f.fitted) {
        j["gain"] = {{"value", f.gain}, {"se", f.gain_se}};
        if (cfg.fit_order) j["order"] = {{"value", f.order}, {"se", f.order_se}};
        if (cfg.fit_position)
          j["position_m"] = {{"value", {f.position_xy.x(), f.position_xy.y()}}, {"se", {f.position_se.x(), f.position_se.y()}}};
        if (cfg.fit_axis) j["axis_slope"] = {{"value", {f.axis_slope.x(), f.axis_slope.y()}}, {"se", {f.axis_se.x(), f.axis_se.y()}}};
        j["residual_rms"] = f.residual_rms;
        j["model_error"] = f.model_error;
      }
      leds.push_back(j);
    }
    nlohmann::json j{{"ok", cal.ok}, {"message", cal.message}, {"survey_rows", survey.size()},
                     {"out", o.out_path}, {"leds", leds}};
    j["model_gain_error"] = cal.model_gain_error;
    j["model_tilt_error"] = cal.model_tilt_error;
    j["model_error_message"] = cal.model_error_message;
    if (cfg.fit_receiver_order) {
      const auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
      j["receiver_order"] = {{"value", num(cal.receiver_order)}, {"se", num(cal.receiver_order_se)}};
    }
    std::cout << j.dump() << "\n";
  } else {
    std::printf("%s -> %s: %s\n", surveys.c_str(), o.out_path.c_str(), cal.message.c_str());
    if (cfg.fit_receiver_order && std::isfinite(cal.receiver_order))
      std::printf("receiver order %.4g +- %.2g (shared by all LEDs)\n", cal.receiver_order, cal.receiver_order_se);
    std::printf("%s\n", shared.c_str());
    std::printf("%-8s %5s %5s %12s %9s %8s %8s  %s\n", "led", "rows", "rej", "gain", "gain_se", "resid", "model_e", "other");
    for (const LedFit& f : cal.leds) {
      if (!f.fitted) {
        std::printf("%-8s %5zu %5s  %s\n", f.id.c_str(), f.readings, "-", f.message.c_str());
        continue;
      }
      std::ostringstream other;
      if (cfg.fit_order) other << "order " << f.order << "+-" << f.order_se << " ";
      if (cfg.fit_position) other << "xy " << f.position_xy.transpose() << " +-" << f.position_se.transpose() << " ";
      if (cfg.fit_axis) other << "axis " << f.axis_slope.transpose();
      std::printf("%-8s %5zu %5zu %12.6g %9.3g %8s %8s  %s\n", f.id.c_str(), f.readings, f.rejected, f.gain, f.gain_se,
                  percent(f.residual_rms).c_str(), percent(f.model_error).c_str(), other.str().c_str());
    }
  }
  return cal.ok ? 0 : 1;
}

const Registrar reg{"calibrate", "Fit each LED's constants from a survey with ground truth; write a calibrated map",
                    [](CLI::App& app) {
  auto o = std::make_shared<CalibrateOptions>();
  app.add_option("--map", o->map_path, "Room map TOML with the nominal constants")->required();
  app.add_option("--out", o->out_path, "Calibrated map to write")->required();
  app.add_option("--fit", o->fit,
                 "Constants to fit, comma separated: gain, order, position, axis, receiver (the receiver's order, "
                 "shared by all LEDs) (default gain)");
  app.add_option("--folds", o->folds, "Cross-validation blocks for the model error (default 5)")->check(CLI::Range(2, 100));
  app.add_option("--tilt", o->tilt, "The survey receiver's orientation: map, level or ROLL,PITCH degrees");
  app.add_flag("--json", o->json, "One JSON object: per LED each constant with its standard error");
  app.add_option("survey_csv", o->survey_paths,
                 "Survey: RSS CSVs whose rows carry true_x_m, true_y_m (and optionally true_z_m); several files "
                 "are several recordings, the model error then cross-validated file by file")
      ->required();
  return [o] { return run_calibrate(*o); };
}};

}  // namespace
}  // namespace vlp::tool
