// vlp-mcu-sim: a simulated receiver MCU on a pseudo-terminal. It streams the serial
// protocol of docs/serial-protocol.md in real time (HELLO, SAMPLES, STATUS) with ADC
// samples of vlp::SampleSimulator for a receiver moving along a path (or, with --replay,
// the bytes of a vlp-acquire --capture with their timing), publishes the
// receiver's true position on the DDS truth topic, and injects counted faults for tests.
// stdout: the slave path as the first line, one JSON line with the counters at exit.
#include <signal.h>
#include <sys/signalfd.h>
#include <poll.h>
#include <time.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>

#include "mcu_sim.hpp"
#include "pty.hpp"
#include "vlp/svc/dds.hpp"
#include "vlp/svc/logging.hpp"
#include "vlp/version.hpp"
#include "vlp/svc/serial_capture.hpp"
#include "vlp/svc/service.hpp"

namespace {

using vlp::ConfigError;
using namespace vlp::mcusim;

struct SimOptions {
  std::string map_path;  // empty: vlp::paper_darkroom()
  std::string id = "rx1";
  std::string link;
  std::string path = "static";
  std::string at;  // empty: room centre
  std::string waypoints;
  double speed_mps = 1.0;
  double dwell_s = 0.0;
  vlp::SampleSimConfig sample = default_sample_config();
  std::uint32_t samples_per_frame = 330;
  int adc_bits = 12;
  double hello_interval_s = 1.0;  // "roughly every second" (docs/serial-protocol.md 4.1)
  double status_interval_s = 1.0;
  double truth_rate_hz = 20.0;
  std::uint64_t seed = 1;
  FaultConfig faults;
  std::uint32_t mcu_drop_every = 0;  // the MCU itself drops every Nth SAMPLES frame (TX full)
  double reopen_after_s = 0.0;
  double unplug_s = 1.0;
  double duration_s = 0.0;
  double linger_s = 0.5;
  int domain = -1;
  std::string replay_path;  // not empty: play this capture back instead of simulating
};

void require(bool ok, const char* key, const std::string& message) {
  if (!ok) throw ConfigError("vlp-mcu-sim", 0, key, message);
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path, 0, "", "cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::int64_t clock_ns(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until(std::int64_t mono_ns) {
  timespec ts{static_cast<time_t>(mono_ns / 1'000'000'000), static_cast<long>(mono_ns % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// SIGTERM and SIGINT, blocked in every thread (DDS's included), read from a signalfd.
class Signals {
 public:
  Signals() {
    sigemptyset(&set_);
    sigaddset(&set_, SIGTERM);
    sigaddset(&set_, SIGINT);
    pthread_sigmask(SIG_BLOCK, &set_, nullptr);
    fd_ = signalfd(-1, &set_, SFD_NONBLOCK | SFD_CLOEXEC);
    if (fd_ < 0) throw std::system_error(errno, std::generic_category(), "signalfd");
  }
  ~Signals() { ::close(fd_); }
  // Waits up to timeout_ms (0: just looks); true once a signal has arrived.
  bool wait(int timeout_ms) {
    if (stop_) return true;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) > 0) {
      signalfd_siginfo si{};
      if (::read(fd_, &si, sizeof si) == sizeof si) {
        spdlog::info("received {}, stopping", strsignal(static_cast<int>(si.ssi_signo)));
        stop_ = true;
      }
    }
    return stop_;
  }
  // Sleeps seconds unless a signal comes first; true when one did.
  bool sleep_s(double seconds) {
    const std::int64_t end = clock_ns(CLOCK_MONOTONIC) + static_cast<std::int64_t>(seconds * 1e9);
    for (;;) {
      const std::int64_t left = end - clock_ns(CLOCK_MONOTONIC);
      if (left <= 0) return wait(0);
      if (wait(static_cast<int>(std::min<std::int64_t>(left / 1'000'000 + 1, 100)))) return true;
    }
  }

 private:
  sigset_t set_{};
  int fd_ = -1;
  bool stop_ = false;
};

// Drops on the MCU side of the link: frames never made, whose samples STATUS counts.
struct McuCounters {
  std::uint64_t dropped_frames = 0;
  std::uint64_t dropped_samples = 0;
  // SAMPLES frames sent to an attached host right after dropped ones: the timestamp gaps
  // its decoder sees (vlp-acquire's time_gaps, when there are no link faults).
  std::uint64_t gaps = 0;
  std::uint64_t boot_hellos_sent = 0;  // HELLO with BOOT written to an attached host
  // Of dropped_samples, those in the first STATUS of a connection that missed the boot
  // HELLO: the host takes that STATUS as its baseline and never learns of them (exact
  // when no link fault hits that STATUS).
  std::uint64_t dropped_samples_unseen = 0;
};

nlohmann::json report(const LinkCounters& c, const McuCounters& m, std::uint64_t reopen_count,
                      std::uint64_t samples_generated, std::uint64_t clipped, double units) {
  return {{"frames_sent", c.frames_sent},
          {"bytes_written", c.bytes_written},
          {"mcu_dropped_frames", m.dropped_frames},
          {"mcu_dropped_samples", m.dropped_samples},
          {"mcu_gaps", m.gaps},
          {"mcu_dropped_samples_unseen", m.dropped_samples_unseen},
          {"boot_hellos_sent", m.boot_hellos_sent},
          {"hello_sent", c.hello_sent},
          {"samples_sent", c.samples_sent},
          {"status_sent", c.status_sent},
          {"frames_dropped", c.frames_dropped},
          {"garbage_bytes", c.garbage_bytes},
          {"garbage_runs", c.garbage_runs},
          {"garbage_discarded_bytes", c.garbage_discarded_bytes},
          {"corrupted_frames", c.corrupted_frames},
          {"corrupted_bytes", c.corrupted_bytes},
          {"truncated_frames", c.truncated_frames},
          {"truncated_bytes", c.truncated_bytes},
          {"resyncs", c.resyncs},
          {"overflow_bytes", c.overflow_bytes},
          {"overflow_writes", c.overflow_writes},
          {"unattached_frames", c.unattached_frames},
          {"reopen_count", reopen_count},
          {"samples_generated", samples_generated},
          {"clipped_samples", clipped},
          {"rss_units_per_count", units}};
}

// --replay FILE: a capture of vlp-acquire (--capture) played back on the pty with its
// timing: each read's bytes go out at the time they were read relative to the first,
// counted from when a host opens the pty (bytes written to a pty nobody has open would
// reach the next host stale). A CLOSED record hangs the pty up after linger_s; the
// OPENED record after it replugs it (with --link, which the host reopens), the wait
// for the host shifting the rest of the timing.
int replay(const SimOptions& o) {
  require(std::isfinite(o.linger_s) && o.linger_s >= 0.0, "linger_s", "must be >= 0");
  std::unique_ptr<vlp::svc::CaptureReader> capture;
  try {
    capture = std::make_unique<vlp::svc::CaptureReader>(o.replay_path);
  } catch (const vlp::svc::CaptureError& e) {
    throw ConfigError("vlp-mcu-sim", 0, "replay", e.what());
  }
  Signals signals;
  auto pty = std::make_unique<Pty>(o.link);
  std::printf("%s\n", pty->slave_path().c_str());
  std::fflush(stdout);
  spdlog::info("replaying {} on {}{}", o.replay_path, pty->slave_path(),
               o.link.empty() ? "" : " (link " + o.link + ")");
  std::uint64_t records = 0, bytes_written = 0, bytes_unattached = 0, reopens = 0;
  // Waits for a host to open the pty; returns how long that took (ns), or nullopt on a signal.
  const auto wait_attached = [&]() -> std::optional<std::int64_t> {
    const std::int64_t from = clock_ns(CLOCK_MONOTONIC);
    while (!pty->attached())
      if (signals.wait(10)) return std::nullopt;
    return clock_ns(CLOCK_MONOTONIC) - from;
  };
  bool stopped = !wait_attached();
  std::optional<std::int64_t> t0;
  std::int64_t mono0 = clock_ns(CLOCK_MONOTONIC);
  bool unplugged = false;
  while (!stopped) {
    const auto r = capture->next();
    if (!r) break;
    ++records;
    if (!t0) t0 = r->host_time_ns;
    const std::int64_t due = mono0 + std::max<std::int64_t>(0, r->host_time_ns - *t0);
    const std::int64_t left = due - clock_ns(CLOCK_MONOTONIC);
    if (left > 0 && signals.sleep_s(static_cast<double>(left) * 1e-9)) break;
    using Kind = vlp::svc::CaptureRecord::Kind;
    if (r->kind == Kind::data && !unplugged) {
      std::span<const std::uint8_t> rest(reinterpret_cast<const std::uint8_t*>(r->bytes.data()), r->bytes.size());
      while (!rest.empty()) {
        const std::size_t n = pty->write_some(rest);
        bytes_written += n;
        rest = rest.subspan(n);
        if (n > 0) continue;
        if (!pty->attached()) {  // the host went away: what it did not read is lost
          bytes_unattached += rest.size();
          break;
        }
        if (signals.wait(1)) {  // the pty is full: the host reads it soon
          stopped = true;
          break;
        }
      }
    } else if (r->kind == Kind::closed && !o.link.empty() && !unplugged) {
      signals.sleep_s(o.linger_s);
      pty.reset();
      unplugged = true;
      spdlog::info("unplugged (as captured)");
    } else if (r->kind == Kind::opened && unplugged) {
      pty = std::make_unique<Pty>(o.link);
      unplugged = false;
      ++reopens;
      spdlog::info("replugged: {}", pty->slave_path());
      const auto waited = wait_attached();
      if (!waited) break;
      mono0 += *waited;
    }
  }
  if (capture->truncated()) spdlog::warn("{}: the last record is cut off (ignored)", o.replay_path);
  if (pty) {
    sleep_until(clock_ns(CLOCK_MONOTONIC) + std::llround(o.linger_s * 1e9));
    pty.reset();
  }
  spdlog::info("replayed {} records, {} bytes written, {} reopens", records, bytes_written, reopens);
  nlohmann::json report = {{"records", records}, {"bytes_written", bytes_written},
                           {"bytes_unattached", bytes_unattached}, {"reopen_count", reopens},
                           {"truncated", capture->truncated()}};
  std::printf("%s\n", report.dump().c_str());
  std::fflush(stdout);
  return 0;
}

int run(const SimOptions& o) {
  if (!o.replay_path.empty()) return replay(o);
  require(!o.id.empty() && o.id.size() <= vlp::wire::max_text_bytes &&
              std::all_of(o.id.begin(), o.id.end(), [](char ch) { return ch >= 0x20 && ch <= 0x7E; }),
          "id", "must be 1.." + std::to_string(vlp::wire::max_text_bytes) + " printable ASCII characters");
  require(std::isfinite(o.sample.sample_rate_hz) && o.sample.sample_rate_hz > 0.0, "sample_rate_hz", "must be > 0");
  require(o.samples_per_frame >= 1 && o.samples_per_frame <= vlp::wire::max_samples_per_frame,
          "samples_per_frame", "must be 1.." + std::to_string(vlp::wire::max_samples_per_frame));
  require(o.adc_bits >= 1 && o.adc_bits <= 16, "adc_bits", "must be 1..16");
  require(std::isfinite(o.hello_interval_s) && o.hello_interval_s > 0.0, "hello_interval_s", "must be > 0");
  require(std::isfinite(o.status_interval_s) && o.status_interval_s > 0.0, "status_interval_s", "must be > 0");
  require(std::isfinite(o.truth_rate_hz) && o.truth_rate_hz >= 0.0, "truth_rate_hz", "must be >= 0");
  require(std::isfinite(o.reopen_after_s) && o.reopen_after_s >= 0.0, "reopen_after", "must be >= 0");
  require(std::isfinite(o.unplug_s) && o.unplug_s >= 0.0, "unplug_s", "must be >= 0");
  require(std::isfinite(o.duration_s) && o.duration_s >= 0.0, "duration", "must be >= 0");
  require(std::isfinite(o.linger_s) && o.linger_s >= 0.0, "linger_s", "must be >= 0");
  require(o.domain >= -1 && o.domain <= 232, "domain", "must be -1 or 0..232");
  require(o.reopen_after_s == 0.0 || !o.link.empty(), "reopen_after",
          "needs --link: the host finds the new pty through it");

  vlp::MapRules rules;
  rules.sample_rate_hz = o.sample.sample_rate_hz;
  rules.require_frequency = true;  // it modulates each LED at its frequency
  const vlp::RoomMap map =
      o.map_path.empty() ? vlp::paper_darkroom() : vlp::parse_map(read_file(o.map_path), o.map_path, rules);
  const auto inside = [&](const Eigen::Vector2d& p) {
    return p.x() >= 0.0 && p.y() >= 0.0 && p.x() <= map.size_m.x() && p.y() <= map.size_m.y();
  };
  std::optional<ReceiverPath> path;
  try {
    if (o.path == "static") {
      const Eigen::Vector2d xy =
          o.at.empty() ? Eigen::Vector2d(map.size_m.x() / 2, map.size_m.y() / 2) : parse_point(o.at);
      require(inside(xy), "at", "is outside the room");
      path.emplace(xy);
    } else if (o.path == "triangle" || o.path == "waypoints") {
      require(o.path == "triangle" || !o.waypoints.empty(), "waypoints", "is required by --path waypoints");
      auto v = o.path == "triangle" ? paper_triangle_vertices() : parse_points(o.waypoints);
      for (const auto& p : v) require(inside(p), "waypoints", "a waypoint is outside the room");
      path.emplace(std::move(v), o.speed_mps, o.dwell_s);
    } else {
      require(false, "path", "must be static, triangle or waypoints");
    }
  } catch (const std::invalid_argument& e) {
    throw ConfigError("vlp-mcu-sim", 0, "path", e.what());
  }

  vlp::SampleSimulator sim(map, o.sample, o.seed);  // validates o.sample
  // Quantized with the float the HELLO carries, so that count * units is exact on the host.
  const double units = static_cast<float>(choose_units_per_count(map, o.sample, o.adc_bits));
  const auto full_scale = static_cast<std::uint16_t>((1u << o.adc_bits) - 1u);
  const double rate = o.sample.sample_rate_hz;
  const std::uint32_t spf = o.samples_per_frame;
  const auto ns_for = [rate](std::uint64_t n) { return std::llround(static_cast<double>(n) * 1e9 / rate); };
  const auto us_for = [rate](std::uint64_t n) {
    return static_cast<std::uint64_t>(std::llround(static_cast<double>(n) * 1e6 / rate));
  };

  Signals signals;  // before DDS creates its threads, so that they inherit the mask
  std::unique_ptr<vlp::svc::Participant> participant;
  std::unique_ptr<vlp::svc::Writer<vlp_Truth>> truth;
  if (o.truth_rate_hz > 0.0) {
    participant = std::make_unique<vlp::svc::Participant>(
        o.domain < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(o.domain));
    truth = std::make_unique<vlp::svc::Writer<vlp_Truth>>(*participant);
  }

  auto pty = std::make_unique<Pty>(o.link);
  std::printf("%s\n", pty->slave_path().c_str());
  std::fflush(stdout);
  spdlog::info("{} on {}{}: {} Hz, {} samples/frame, {} bits, {:.6g} RSS units/count", o.id,
               pty->slave_path(), o.link.empty() ? "" : " (link " + o.link + ")", rate, spf,
               o.adc_bits, units);

  LinkWriter link(o.faults, o.seed ^ 0x9E3779B97F4A7C15ull);
  const auto sink = [&](std::span<const std::uint8_t> b) { return pty->write_some(b); };
  const std::int64_t start_ns = clock_ns(CLOCK_MONOTONIC);
  const std::int64_t realtime_minus_mono = clock_ns(CLOCK_REALTIME) - start_ns;
  std::int64_t boot_ns = start_ns;  // MCU power-on; the MCU clock counts samples from it
  std::uint64_t n = 0;              // samples since boot
  std::uint64_t samples_total = 0, clipped = 0, reopen_count = 0, samples_frames = 0;
  std::uint32_t seq = 0;
  McuCounters mcu;
  std::uint32_t dropped_since_boot = 0;  // STATUS dropped_samples (wraps)
  // n after the last SAMPLES the host got, this boot (host_got_samples)
  bool host_got_samples = false;
  std::uint64_t host_next_n = 0;
  bool host_has_baseline = false;  // the host saw this boot's BOOT HELLO or a STATUS
  bool boot = true, hello_due = true, was_attached = false;
  const auto interval_us = [](double s) { return static_cast<std::uint64_t>(std::llround(s * 1e6)); };
  std::uint64_t next_hello_us = 0, next_status_us = interval_us(o.status_interval_s);
  std::int64_t next_truth_ns = start_ns;
  std::vector<float> values(spf);
  vlp::SamplesFrame samples;
  samples.samples.resize(spf);
  const auto status_frame = [&](bool attached) {
    vlp::StatusFrame st;
    st.sequence = seq++;
    st.uptime_us = us_for(n);
    st.dropped_samples = dropped_since_boot;
    st.supply_mv = 3300;
    st.temperature_centi_c = 2500;
    if (attached && !host_has_baseline) mcu.dropped_samples_unseen += dropped_since_boot;
    host_has_baseline = host_has_baseline || attached;
    return st;
  };
  const auto reboot = [&] {
    boot_ns = clock_ns(CLOCK_MONOTONIC);
    n = 0;
    seq = 0;
    dropped_since_boot = 0;
    host_got_samples = false;
    host_has_baseline = false;
    boot = hello_due = true;
    next_status_us = interval_us(o.status_interval_s);
  };

  while (!signals.wait(0)) {
    const std::int64_t frame_end_ns = boot_ns + ns_for(n + spf);
    if (o.duration_s > 0.0 && frame_end_ns - start_ns > std::llround(o.duration_s * 1e9)) break;
    if (o.reopen_after_s > 0.0 && reopen_count == 0 &&
        frame_end_ns - start_ns > std::llround(o.reopen_after_s * 1e9)) {
      // USB unplug and replug: the port vanishes, the MCU loses power and reboots.
      pty.reset();
      link.host_detached();
      was_attached = false;
      spdlog::info("unplugged for {} s", o.unplug_s);
      if (signals.sleep_s(o.unplug_s)) break;
      pty = std::make_unique<Pty>(o.link);
      ++reopen_count;
      spdlog::info("replugged: {}", pty->slave_path());
      reboot();
      continue;
    }
    sleep_until(frame_end_ns);

    // The receiver's position at the frame's first sample, held for the frame (10 ms).
    const std::int64_t first_ns = boot_ns + ns_for(n);
    const Eigen::Vector2d xy = path->at(static_cast<double>(first_ns - start_ns) * 1e-9);
    vlp::Placement place;
    place.position_m = {xy.x(), xy.y(), map.receiver.height_m};
    sim.set_placement(place);
    sim.generate(values);
    for (std::uint32_t i = 0; i < spf; ++i) {
      samples.samples[i] = quantize(values[i], units, o.adc_bits);
      if (samples.samples[i] == 0 || samples.samples[i] == full_scale) ++clipped;
    }
    samples_total += spf;

    const bool attached = pty->attached();
    if (attached != was_attached) {
      spdlog::info(attached ? "host attached" : "host detached");
      if (attached) {
        link.host_attached();
        hello_due = true;  // a host that just opened the port learns the calibration at once
      } else {
        link.host_detached();
        host_got_samples = false;
        host_has_baseline = false;
      }
      was_attached = attached;
    }
    const auto emit = [&](const vlp::Frame& f, bool faultable) {
      if (attached) link.send(f, faultable, sink);
      else link.skip_unattached();
    };
    const std::uint64_t now_us = us_for(n);
    if (hello_due || now_us >= next_hello_us) {
      vlp::HelloFrame h;
      h.sequence = seq++;
      h.boot = boot;
      h.adc_bits = static_cast<std::uint8_t>(o.adc_bits);
      h.sample_rate_hz = static_cast<float>(rate);
      h.rss_units_per_count = static_cast<float>(units);
      h.hardware_id = o.id;
      h.firmware_version = "vlp-mcu-sim 1";
      emit(h, false);
      if (attached && boot) {
        ++mcu.boot_hellos_sent;
        host_has_baseline = true;  // counters are 0 at reset
      }
      boot = hello_due = false;
      next_hello_us = now_us + interval_us(o.hello_interval_s);
    }
    if (o.mcu_drop_every != 0 && ++samples_frames % o.mcu_drop_every == 0) {
      ++mcu.dropped_frames;  // no sequence number: the loss shows in the next timestamp
      mcu.dropped_samples += spf;
      dropped_since_boot += spf;
    } else {
      samples.sequence = seq++;
      samples.first_sample_time_us = now_us;
      emit(samples, true);
      if (attached) {
        if (host_got_samples && host_next_n != n) ++mcu.gaps;
        host_got_samples = true;
        host_next_n = n + spf;
      }
    }
    n += spf;
    if (us_for(n) >= next_status_us) {
      emit(status_frame(attached), true);
      next_status_us += interval_us(o.status_interval_s);
    }
    while (truth && next_truth_ns <= frame_end_ns) {
      const Eigen::Vector2d p = path->at(static_cast<double>(next_truth_ns - start_ns) * 1e-9);
      vlp_Truth t{};
      vlp::svc::set_string(t.receiver_id, o.id);
      t.time_ns = next_truth_ns + realtime_minus_mono;
      t.x_m = p.x();
      t.y_m = p.y();
      t.z_m = map.receiver.height_m;
      truth->write(t);
      next_truth_ns += std::llround(1e9 / o.truth_rate_hz);
    }
  }

  // A last intact frame shows the host every gap the faults left; then time for the
  // host to read everything before the hang-up (a pty drops unread bytes when closed).
  if (pty->attached()) link.send(status_frame(true), false, sink);
  sleep_until(clock_ns(CLOCK_MONOTONIC) + std::llround(o.linger_s * 1e9));  // also after a signal
  pty.reset();
  const LinkCounters& c = link.counters();
  spdlog::info("sent {} frames ({} samples), dropped {}, corrupted {}, truncated {}, {} garbage bytes, "
               "{} overflow bytes, {} reopens",
               c.frames_sent, c.samples_sent, c.frames_dropped, c.corrupted_frames, c.truncated_frames,
               c.garbage_bytes, c.overflow_bytes, reopen_count);
  std::printf("%s\n", report(c, mcu, reopen_count, samples_total, clipped, units).dump().c_str());
  std::fflush(stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  vlp::svc::setup_logging("vlp-mcu-sim");
  vlp::svc::bound_heap_growth();  // it runs beside the services for as long (tools/soak)

  SimOptions o;
  CLI::App app("Simulated VLP receiver MCU: streams the serial protocol on a pseudo-terminal", "vlp-mcu-sim");
  app.add_option("--map", o.map_path, "room map TOML (default: the paper's darkroom)")->check(CLI::ExistingFile);
  app.add_option("--id", o.id, "hardware id sent in HELLO and receiver id of the truth topic");
  app.add_option("--link", o.link, "make this path a symlink to the pty slave");
  app.add_option("--path", o.path, "receiver path: static, triangle or waypoints");
  app.add_option("--at", o.at, "static position X,Y in metres (default: room centre)");
  app.add_option("--waypoints", o.waypoints, "X,Y;X,Y;... visited in a loop (--path waypoints)");
  app.add_option("--speed", o.speed_mps, "speed along triangle / waypoints, m/s");
  app.add_option("--dwell", o.dwell_s, "pause at each vertex, s");
  app.add_option("--sample-rate-hz", o.sample.sample_rate_hz, "ADC sample rate");
  app.add_option("--samples-per-frame", o.samples_per_frame, "samples per SAMPLES frame (1..512)");
  app.add_option("--adc-bits", o.adc_bits, "ADC resolution");
  app.add_option("--duty", o.sample.duty, "PWM duty cycle of the LEDs");
  app.add_option("--harmonics", o.sample.harmonics, "PWM harmonics simulated");
  app.add_option("--ambient", o.sample.ambient, "ambient light, RSS units");
  app.add_option("--thermal-sigma", o.sample.thermal_sigma, "thermal noise per sample, RSS units");
  app.add_option("--shot-coefficient", o.sample.shot_coefficient,
                 "shot noise: per-sample variance += k * signal");
  app.add_option("--flicker-sigma", o.sample.led_flicker_sigma, "relative LED intensity drift");
  app.add_option("--flicker-tau-s", o.sample.led_flicker_tau_s, "correlation time of that drift");
  app.add_option("--seed", o.seed, "random seed (samples and faults)");
  app.add_option("--hello-interval-s", o.hello_interval_s, "HELLO repeat interval");
  app.add_option("--status-interval-s", o.status_interval_s, "STATUS interval");
  app.add_option("--truth-rate-hz", o.truth_rate_hz, "truth topic rate; 0: no DDS at all");
  app.add_option("--domain", o.domain, "DDS domain id; -1: the one of $CYCLONEDDS_URI");
  app.add_option("--drop-every", o.faults.drop_every, "never write every Nth SAMPLES/STATUS frame");
  app.add_option("--garbage-every", o.faults.garbage_every, "random bytes before every Nth frame");
  app.add_option("--corrupt-every", o.faults.corrupt_every, "flip a bit in every Nth frame");
  app.add_option("--truncate-every", o.faults.truncate_every, "write only part of every Nth frame");
  app.add_option("--mcu-drop-every", o.mcu_drop_every,
                 "the MCU drops every Nth SAMPLES frame itself (STATUS dropped_samples, a timestamp gap)");
  app.add_option("--reopen-after", o.reopen_after_s, "unplug and replug the pty after S seconds (once)");
  app.add_option("--unplug-s", o.unplug_s, "how long it stays unplugged");
  app.add_option("--duration", o.duration_s, "stop after S seconds (0: run until SIGTERM)");
  app.add_option("--linger-s", o.linger_s, "wait before closing at exit, for the host to read");
  app.set_version_flag("--version", std::string("vlp-mcu-sim ") + vlp::version_string());
  app.add_option("--replay", o.replay_path,
                 "play back a capture of vlp-acquire --capture FILE instead of simulating "
                 "(uses only --link and --linger-s)")
      ->check(CLI::ExistingFile);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  spdlog::info("vlp-mcu-sim {}", vlp::version_string());
  try {
    return run(o);
  } catch (const ConfigError& e) {
    spdlog::critical("configuration: {}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    return 1;
  }
}
