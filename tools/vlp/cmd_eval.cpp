// vlp eval: the paper's simulation study (Section V.A, Tables IV-VII, Fig. 7, and the
// dynamic test) beside the published figures and the Cramér-Rao bound, the CRLB check
// on rooms that are not the paper's, and the tracker against its fixes on walks.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "command.hpp"
#include "eval_field.hpp"
#include "io.hpp"
#include "vlp/eval.hpp"
#include "eval_plots.hpp"

namespace vlp::tool {
namespace {

struct EvalOptions {
  int trials = 60;
  std::uint64_t seed = 1;
  bool json = false;
  int rooms = 8;
  int points = 7;
  std::string plots;  // paper: write the figures into this directory
};

nlohmann::json to_json(const ErrorStats& s) {
  return {{"mean_m", s.mean_m}, {"rms_m", s.rms_m}, {"p50_m", s.p50_m}, {"p90_m", s.p90_m},
          {"count", s.count}, {"failures", s.failures}};
}

double improvement(double before, double after) { return 100.0 * (before - after) / before; }

void print_row(const char* name, const ErrorStats& s, const ErrorStats* paper) {
  std::printf("  %-22s %7.3f %7.3f %7.3f %7.3f", name, s.mean_m, s.rms_m, s.p50_m, s.p90_m);
  if (paper) std::printf("   | %7.3f %7.3f %7.3f %7.3f", paper->mean_m, paper->rms_m, paper->p50_m, paper->p90_m);
  if (s.failures) std::printf("   (%zu failed fixes)", s.failures);
  std::printf("\n");
}

void print_improvement(const ErrorStats& b, const ErrorStats& a, const ErrorStats& pb, const ErrorStats& pa) {
  std::printf("  %-22s %6.1f%% %6.1f%% %6.1f%% %6.1f%%   | %6.1f%% %6.1f%% %6.1f%% %6.1f%%\n", "improvement",
              improvement(b.mean_m, a.mean_m), improvement(b.rms_m, a.rms_m), improvement(b.p50_m, a.p50_m),
              improvement(b.p90_m, a.p90_m), improvement(pb.mean_m, pa.mean_m), improvement(pb.rms_m, pa.rms_m),
              improvement(pb.p50_m, pa.p50_m), improvement(pb.p90_m, pa.p90_m));
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) ma += a[i] / n, mb += b[i] / n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

int run_paper(const EvalOptions& o) {
  if (o.trials < 2) throw std::runtime_error("--trials must be at least 2");
  const RoomMap map = paper_darkroom();
  const auto locations = grid25(map);
  nlohmann::json out{{"seed", o.seed}, {"trials", o.trials}, {"locations", locations.size()}};
  auto scenarios = nlohmann::json::array();
  std::uint64_t seed = o.seed;
  for (const auto& sc : paper_scenarios()) {
    StaticStudyConfig cfg;
    cfg.noise = sc.noise;
    cfg.trials = o.trials;
    cfg.baselines = sc.name == "colored";
    const StaticStudy st = run_static_study(map, locations, cfg, seed++);
    const double ratio = st.after.rms_m / st.crlb_rmse_m;
    nlohmann::json js{{"crlb_ratio_rms", st.crlb_ratio_rms}, {"crlb_ratio_max", st.crlb_ratio_max},{"name", sc.name}, {"table", sc.table}, {"before", to_json(st.before)},
                      {"after", to_json(st.after)}, {"paper_before", to_json(sc.paper_before)},
                      {"paper_after", to_json(sc.paper_after)}, {"crlb_rmse_m", st.crlb_rmse_m},
                      {"after_rms_over_crlb", ratio}};
    if (cfg.baselines) {
      js["moving_average"] = to_json(st.moving_average);
      js["wavelet"] = to_json(st.wavelet);
      js["paper_moving_average"] = to_json(sc.paper_moving_average);
      js["paper_wavelet"] = to_json(sc.paper_wavelet);
    }
    std::vector<double> hdop, mpe_b, mpe_a;
    auto locs = nlohmann::json::array();
    for (const auto& l : st.locations) {
      hdop.push_back(l.hdop_after);
      mpe_b.push_back(l.before.mean_m);
      mpe_a.push_back(l.after.mean_m);
      locs.push_back({{"x_m", l.truth_m.x()}, {"y_m", l.truth_m.y()}, {"hdop_before", l.hdop_before},
                      {"hdop_after", l.hdop_after}, {"mpe_before_m", l.before.mean_m},
                      {"mpe_after_m", l.after.mean_m}, {"crlb_rmse_m", l.crlb_rmse_m}});
    }
    js["fig7"] = {{"locations", locs}, {"corr_hdop_mpe_before", pearson(hdop, mpe_b)},
                  {"corr_hdop_mpe_after", pearson(hdop, mpe_a)}};
    scenarios.push_back(js);

    if (o.json) continue;
    std::printf("\nTable %s (%s): %zu locations x %d fixes          ours                          | paper\n",
                sc.table.c_str(), sc.name.c_str(), locations.size(), o.trials);
    std::printf("  %-22s %7s %7s %7s %7s   | %7s %7s %7s %7s\n", "system", "mean", "rms", "50%", "90%", "mean",
                "rms", "50%", "90%");
    print_row("before (R = I)", st.before, &sc.paper_before);
    if (cfg.baselines) {
      print_row("average filter", st.moving_average, &sc.paper_moving_average);
      print_row("wavelet", st.wavelet, &sc.paper_wavelet);
    }
    print_row("after (R from Allan)", st.after, &sc.paper_after);
    print_improvement(st.before, st.after, sc.paper_before, sc.paper_after);
    std::printf("  CRLB RMSE %.4f m; after-de-noising RMSE / CRLB = %.3f overall; per location %.3f (quadratic mean), %.3f (max)\n",
                st.crlb_rmse_m, ratio, st.crlb_ratio_rms, st.crlb_ratio_max);
    if (sc.name == "normal") {
      std::printf("\nFig. 7 (normal case): HDOP and mean positioning error (MPE) per location\n");
      std::printf("  %3s %5s %5s %8s %8s %9s %9s %9s\n", "loc", "x", "y", "HDOP b", "HDOP a", "MPE b", "MPE a", "CRLB");
      for (std::size_t i = 0; i < st.locations.size(); ++i) {
        const auto& l = st.locations[i];
        std::printf("  %3zu %5.2f %5.2f %8.2f %8.2f %9.4f %9.4f %9.4f\n", i + 1, l.truth_m.x(), l.truth_m.y(),
                    l.hdop_before, l.hdop_after, l.before.mean_m, l.after.mean_m, l.crlb_rmse_m);
      }
      std::printf("  correlation of HDOP with MPE: %.2f before, %.2f after de-noising\n", pearson(hdop, mpe_b),
                  pearson(hdop, mpe_a));
    }
  }
  out["scenarios"] = scenarios;

  DynamicStudyConfig dyn;
  dyn.noise = paper_dynamic_noise();
  const DynamicStudy d = run_dynamic_study(map, Trajectory::paper_triangle(), dyn, seed++);
  out["dynamic"] = {{"r_identity", to_json(d.r_identity)}, {"r_equal", to_json(d.r_equal)},
                    {"r_allan", to_json(d.r_allan)},
                    {"paper_mean_identity_m", kPaperDynamicMeanIdentity_m},
                    {"paper_mean_allan_m", kPaperDynamicMeanAllan_m}};
  if (!o.plots.empty()) write_paper_plots(o.plots, out, o.seed, o.trials);
  if (o.json) {
    std::cout << out.dump() << "\n";
    return 0;
  }
  std::printf("\nDynamic test (Section V.B.b): triangle at 1 m/s, receiver at %.3f m, EKF, %d laps\n",
              dyn.receiver_height_m, dyn.runs);
  std::printf("  %-22s %7s %7s %7s %7s   | paper mean\n", "system", "mean", "rms", "50%", "90%");
  ErrorStats pi, pa;
  pi.mean_m = kPaperDynamicMeanIdentity_m;
  pa.mean_m = kPaperDynamicMeanAllan_m;
  std::printf("  %-22s %7.3f %7.3f %7.3f %7.3f   | %7.3f\n", "EKF, R = I", d.r_identity.mean_m, d.r_identity.rms_m,
              d.r_identity.p50_m, d.r_identity.p90_m, pi.mean_m);
  std::printf("  %-22s %7.3f %7.3f %7.3f %7.3f   |\n", "EKF, R = mean(s^2) I", d.r_equal.mean_m, d.r_equal.rms_m,
              d.r_equal.p50_m, d.r_equal.p90_m);
  std::printf("  %-22s %7.3f %7.3f %7.3f %7.3f   | %7.3f\n", "EKF, R from Allan", d.r_allan.mean_m, d.r_allan.rms_m,
              d.r_allan.p50_m, d.r_allan.p90_m, pa.mean_m);
  std::printf("  %-22s %6.1f%% over R = I, %.1f%% over equal weights | %6.1f%%\n", "improvement",
              improvement(d.r_identity.mean_m, d.r_allan.mean_m), improvement(d.r_equal.mean_m, d.r_allan.mean_m),
              improvement(pi.mean_m, pa.mean_m));
  return 0;
}

int run_rooms(const EvalOptions& o) {
  if (o.rooms < 1 || o.points < 2 || o.trials < 2)
    throw std::runtime_error("--rooms >= 1, --points >= 2 and --trials >= 2 are required");
  auto rows = nlohmann::json::array();
  if (!o.json)
    std::printf("%-18s %5s %12s %10s %10s %8s %8s %8s %8s\n", "room", "LEDs", "size_m", "RMSE_m", "CRLB_m", "ratio",
                "loc_rms", "loc_max", "failed");
  for (int r = 0; r < o.rooms; ++r) {
    const int n_leds = 4 + (r * 12) / std::max(1, o.rooms - 1);  // 4 .. 16 LEDs
    const RandomRoom room = random_room(n_leds, o.seed + static_cast<std::uint64_t>(r));
    StaticStudyConfig cfg;
    cfg.noise = room.noise;
    cfg.trials = o.trials;
    const StaticStudy st = run_static_study(room.map, evaluation_points(room.map, o.points), cfg, o.seed + 1000 + r);
    const double ratio = st.after.rms_m / st.crlb_rmse_m;
    rows.push_back({{"room", room.map.name}, {"leds", n_leds}, {"size_m", {room.map.size_m.x(), room.map.size_m.y()}},
                    {"rmse_m", st.after.rms_m}, {"crlb_rmse_m", st.crlb_rmse_m}, {"ratio", ratio},
                    {"crlb_ratio_rms", st.crlb_ratio_rms}, {"crlb_ratio_max", st.crlb_ratio_max},
                    {"failures", st.after.failures}});
    if (!o.json)
      std::printf("%-18s %5d %5.1fx%-5.1f %10.4f %10.4f %8.3f %8.3f %8.3f %8zu\n", room.map.name.c_str(), n_leds,
                  room.map.size_m.x(), room.map.size_m.y(), st.after.rms_m, st.crlb_rmse_m, ratio,
                  st.crlb_ratio_rms, st.crlb_ratio_max, st.after.failures);
  }
  if (o.json) std::cout << nlohmann::json{{"rooms", rows}}.dump() << "\n";
  return 0;
}

struct TrackOptions {
  std::vector<std::string> paths{"triangle", "smooth_walk", "stop_and_go"};
  std::vector<std::string> r{"allan", "scaled"};
  std::vector<double> rates{1.0, 2.0, 5.0, 10.0, 20.0, 50.0};
  std::vector<double> gaps{0.0};
  double gap_at_s = TrackStudyConfig{}.gap_from_s;
  int seeds = TrackStudyConfig{}.seeds;
  int laps = 0;  // 0: enough for 100 frames, and a lap after the gap
  std::uint64_t seed = 1;
  bool json = false;
};

TrackPath track_path_named(const std::string& name) {
  for (const TrackPath p : {TrackPath::triangle, TrackPath::smooth_walk, TrackPath::stop_and_go})
    if (to_string(p) == name) return p;
  throw std::runtime_error("--paths: unknown path '" + name + "'");
}

// "93.5%", or "-" for NaN, right-aligned in 7 characters.
std::string percent(double fraction) {
  char buf[16];
  if (std::isnan(fraction)) std::snprintf(buf, sizeof buf, "%7s", "-");
  else std::snprintf(buf, sizeof buf, "%6.1f%%", 100.0 * fraction);
  return buf;
}

int run_track(const TrackOptions& o) {
  // Before the table starts: CLI11's ranges let NaN through.
  for (const double r : o.rates)
    if (!std::isfinite(r)) throw std::runtime_error("--rates: every rate must be a number in [0.1, 1000] Hz");
  for (const double g : o.gaps)
    if (!std::isfinite(g)) throw std::runtime_error("--gaps: every gap must be a number of seconds >= 0");
  if (!std::isfinite(o.gap_at_s)) throw std::runtime_error("--gap-at: must be a number of seconds >= 0");
  const RoomMap map = paper_darkroom();
  auto rows = nlohmann::json::array();
  if (!o.json)
    std::printf("%-12s %-6s %6s %6s %4s %7s %9s %9s %7s %8s %6s %7s %6s %7s %7s\n", "path", "R", "rate", "gap_s",
                "laps", "frames", "track_m", "fix_m", "ratio", "worst_ok", "ok>0.5", "outside", "resets", "in_95%",
                "fix_95%");
  for (const std::string& name : o.paths) {
    const TrackPath path = track_path_named(name);
    for (const std::string& r : o.r)
      for (const double rate : o.rates)
        for (const double gap : o.gaps) {
          TrackStudyConfig c;
          c.path = path;
          c.allan_r = r != "scaled";
          if (r == "model") c.tracker.noise.kind = NoiseModelKind::model_error;
          c.rate_hz = rate;
          c.seeds = o.seeds;
          c.gap_from_s = o.gap_at_s;
          c.gap_s = gap;
          const double lap = track_path_lap_s(path);
          c.laps = o.laps > 0 ? o.laps
                              : static_cast<int>(std::max({1.0, std::ceil(100.0 / (rate * lap)),
                                                           std::ceil((o.gap_at_s + gap) / lap) + 1.0}));
          // The same seeds for every row: the rows differ by their settings, not their noise.
          const TrackStudy st = run_track_study(map, c, o.seed);
          rows.push_back({{"path", name}, {"r", r}, {"rate_hz", rate}, {"gap_s", gap}, {"laps", c.laps},
                          {"seeds", c.seeds}, {"frames", st.frames}, {"tracked", st.tracked},
                          {"fixes_ok", st.fixes_ok}, {"track_mean_m", st.track_mean_m},
                          {"fix_mean_m", st.fix_mean_m}, {"ratio", st.ratio}, {"worst_ok_m", st.worst_ok_m},
                          {"ok_far", st.ok_far}, {"outside", st.outside}, {"resets", st.resets},
                          {"inside_95", st.inside_95}, {"fix_inside_95", st.fix_inside_95}});
          if (!o.json)
            std::printf("%-12s %-6s %6.1f %6.1f %4d %7zu %9.4f %9.4f %7.3f %8.3f %6zu %7zu %6zu %6.1f%% %s\n",
                        name.c_str(), r.c_str(), rate, gap, c.laps, st.frames, st.track_mean_m, st.fix_mean_m,
                        st.ratio, st.worst_ok_m, st.ok_far, st.outside, st.resets, 100.0 * st.inside_95,
                        percent(st.fix_inside_95).c_str());
          std::fflush(stdout);
        }
  }
  if (o.json) std::cout << nlohmann::json{{"seed", o.seed}, {"seeds", o.seeds}, {"rows", rows}}.dump() << "\n";
  return 0;
}

const Registrar reg{"eval", "Reproduce the paper's studies and check against the CRLB", [](CLI::App& app) {
  auto o = std::make_shared<EvalOptions>();
  app.require_subcommand(1);
  auto* paper = app.add_subcommand("paper", "Section V.A: Tables IV-VII, Fig. 7 and the dynamic test");
  paper->add_option("--trials", o->trials, "Fixes per location (the paper: 60)");
  paper->add_option("--seed", o->seed, "Random seed");
  paper->add_flag("--json", o->json, "One JSON object");
  paper->add_option("--plots", o->plots, "Also write Fig. 7, the CDFs of Tables IV-VII and the dynamic trajectory (SVG) here");
  auto* rooms = app.add_subcommand("rooms", "Weighted RMSE against the CRLB on random rooms of 4-16 LEDs");
  rooms->add_option("--rooms", o->rooms, "Number of rooms");
  rooms->add_option("--points", o->points, "Evaluation points per side (edges 5 cm from the walls)");
  rooms->add_option("--trials", o->trials, "Fixes per point");
  rooms->add_option("--seed", o->seed, "Random seed");
  rooms->add_flag("--json", o->json, "One JSON object");
  auto f = std::make_shared<FieldOptions>();
  auto* field = app.add_subcommand("field", "Recorded field runs with ground truth (an OB_GINS_VLP-style folder)");
  field->add_option("dir", f->dir, "Folder of VLP_*.txt and ground_truth_*.txt runs (its README.md gives the layout)")
      ->required();
  field->add_option("--map", f->map_path, "Room map (default: DIR/room.toml, else the built-in OB_GINS_VLP 1203 room)");
  field->add_option("--fit", f->fit,
                    "Constants calibrated on the other runs: gain, order, position, axis, receiver "
                    "(default gain,receiver)");
  field->add_option("--calibrate-on", f->calibrate_on,
                    "Calibrate every run on these runs only (VLP file names, comma separated; default: each on "
                    "all others)");
  field->add_option("--tilt", f->tilt, "The tracker's receiver tilt: estimate (default), level or ROLL,PITCH");
  field->add_option("--gain", f->gain, "The tracker's common gain of all LEDs: estimate (default) or fixed")
      ->check(CLI::IsMember({"fixed", "estimate"}));
  field->add_option("--gain-sigma", f->gain_sigma, "Tracker: stationary sigma of the common gain's logarithm");
  field->add_option("--gain-tau", f->gain_tau_s, "Tracker: correlation time of the common gain, s");
  field->add_option("--survey-tilt", f->survey_tilt_sigma,
                    "Prior sigma (slope) of each calibration row's receiver tilt, estimated with the LEDs; 0: level "
                    "(default)");
  field->add_option("--tilt-sigma", f->tilt_sigma, "Tracker: stationary sigma (slope) of the receiver tilt");
  field->add_option("--tilt-tau", f->tilt_tau_s, "Tracker: correlation time of the receiver tilt, s");
  field->add_flag("--gyro,!--no-gyro", f->gyro,
                  "Turn the tracker's tilt with each run's gyro (its *_imu.txt; default when there is one)");
  field->add_flag("--accel", f->accel,
                  "With the gyro: the tilt from each run's accelerometer and start heading (its *.yaml), plus the "
                  "receiver's mounting calibrated on the other runs");
  field->add_option("--accel-tilt-sigma", f->accel_tilt_sigma, "Tracker: sigma (slope) of each row's tilt from the accelerometer");
  field->add_flag("--survey-carrier", f->survey_carrier,
                  "With the gyro: calibrate each run's receiver tilt as one tilt fixed to its cart, turning with it");
  field->add_option("--accel-noise", f->accel_noise_mps2, "Tracker: white acceleration, m/s^2/sqrt(Hz)");
  field->add_flag("--json", f->json, "One JSON object");
  field->add_option("--rows", f->rows_path, "Also write every row of every run, the truth beside the tracker and its fix, as CSV here");
  auto t = std::make_shared<TrackOptions>();
  auto* track = app.add_subcommand("track", "The tracker against its per-frame fixes on simulated walks: rates, R, gaps");
  track->add_option("--paths", t->paths, "Paths, comma separated: triangle (the paper's dynamic test), smooth_walk, stop_and_go")
      ->delimiter(',')
      ->check(CLI::IsMember({"triangle", "smooth_walk", "stop_and_go"}));
  track->add_option("--r", t->r,
                    "R, comma separated: allan (Allan sigma of a static recording, Eq. 22), scaled (C_R I, Eq. 15, "
                    "scaled by the fixes), model (Allan sigma and the model error, vlp-track's default)")
      ->delimiter(',')
      ->check(CLI::IsMember({"allan", "scaled", "model"}));
  track->add_option("--rates", t->rates, "RSS rates, Hz, comma separated")->delimiter(',')->check(CLI::Range(0.1, 1000.0));
  track->add_option("--gaps", t->gaps, "Gaps, s, comma separated (0: none): frames lost from --gap-at on")
      ->delimiter(',')
      ->check(CLI::Range(0.0, 86400.0));
  track->add_option("--gap-at", t->gap_at_s, "Where each gap starts, s")->check(CLI::Range(0.0, 86400.0));
  track->add_option("--seeds", t->seeds, "Runs per row, each with its own noise")->check(CLI::Range(1, 100000));
  track->add_option("--laps", t->laps, "Laps per run (default: enough for 100 frames, and a lap after the gap)")
      ->check(CLI::Range(0, 100000));
  track->add_option("--seed", t->seed, "Random seed of the first run");
  track->add_flag("--json", t->json, "One JSON object");
  return [o, f, t, paper, field, track] {
    if (track->parsed()) return run_track(*t);
    if (field->parsed()) return run_field(*f);
    return paper->parsed() ? run_paper(*o) : run_rooms(*o);
  };
}};

}  // namespace
}  // namespace vlp::tool
