// vlp-web: a live map of the pipeline in the browser. Subscribes to fix, track, noise and
// status (the DDS loop of the service skeleton), keeps every receiver's latest state
// and trail (web_state.hpp), and serves over HTTP (cpp-httplib, its own threads):
//   /         the page, static files of www_dir (index.html, app.js, uPlot vendored)
//   /events   server-sent events: "map" once, then "state" every update_period_ms
// At most max_clients event streams at once (503 beyond): each holds a server thread.
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <atomic>
#include <charconv>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>

#include "vlp/config_error.hpp"
#include "vlp/map.hpp"
#include "vlp/svc/receiver_config.hpp"
#include "vlp/svc/receivers.hpp"
#include "vlp/svc/service.hpp"
#include "web_state.hpp"
// Last: it includes <resolv.h>, whose macro _res breaks Eigen's headers (vlp/map.hpp).
#include <httplib.h>

namespace {

using vlp::ConfigError;
using vlp::svc::get_string;

struct Listen {
  std::string host;
  int port = 0;
};

// "host:port" or "[ipv6]:port"; nullopt when malformed.
std::optional<Listen> parse_listen(const std::string& s) {
  const auto colon = s.rfind(':');
  if (colon == std::string::npos || colon == 0) return std::nullopt;
  std::string host = s.substr(0, colon);
  if (host.front() == '[') {
    if (host.size() < 3 || host.back() != ']') return std::nullopt;
    host = host.substr(1, host.size() - 2);
  }
  const std::string port = s.substr(colon + 1);
  int p = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), p);
  if (ec != std::errc{} || end != port.data() + port.size() || p < 1 || p > 65535) return std::nullopt;
  return Listen{host, p};
}

// The installed page: <prefix>/share/vlp/www beside <prefix>/bin/vlp-web (also in the
// build tree, where build/share/vlp/www is vendored).
std::string default_www_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "/usr/share/vlp/www";
  return (exe.parent_path().parent_path() / "share" / "vlp" / "www").string();
}

struct WebConfig {
  std::string map_path;
  std::string listen = "127.0.0.1:8080";
  std::string www_dir;  // empty: default_www_dir()
  std::size_t max_clients = 8;
  double update_period_ms = 200.0;
  double stale_s = 1.0;
  std::size_t trail_points = 300;
  // receivers, max_receivers, receiver_expiry_s, probation_frames, new_receivers_per_s as
  // in the services (time_window_s: vlp-web keeps no per-frame clock, so unused).
  vlp::svc::ReceiverConfig rx;

  void validate() const {
    const char* s = "WebConfig";
    if (map_path.empty()) throw ConfigError(s, 0, "map", "is required");
    if (!parse_listen(listen)) throw ConfigError(s, 0, "listen", "must be HOST:PORT or [IPV6]:PORT, port 1-65535");
    if (max_clients < 1 || max_clients > 64) throw ConfigError(s, 0, "max_clients", "must be 1-64");
    if (!(update_period_ms >= 20.0 && update_period_ms <= 10000.0))
      throw ConfigError(s, 0, "update_period_ms", "must be 20-10000");
    if (!(stale_s > 0.0 && stale_s <= 3600.0)) throw ConfigError(s, 0, "stale_s", "must be > 0 and <= 3600");
    if (trail_points < 1 || trail_points > 10000) throw ConfigError(s, 0, "trail_points", "must be 1-10000");
    rx.validate();
    if (rx.max_receivers > 1024) throw ConfigError(s, 0, "max_receivers", "must be 1-1024");
    if (!www_dir.empty() && !std::filesystem::is_regular_file(std::filesystem::path(www_dir) / "index.html"))
      throw ConfigError(s, 0, "www_dir", "has no index.html: " + www_dir);
  }
};

template <std::size_t N>
std::string str(const char (&s)[N]) {
  return std::string(get_string(s));
}

// The DDS thread writes, the HTTP threads read: one mutex over the state.
class Hub {
 public:
  Hub(vlp::RoomMap map, vlp::web::WebLimits limits, vlp::svc::IdFilter allowed)
      : state_(std::move(map), limits, std::move(allowed)), map_event_(vlp::web::sse_event("map", state_.map_json())) {}

  template <class F>
  auto apply(F f) {
    std::lock_guard lk(mu_);
    return f(state_);
  }

  // The events a client with this cursor gets next; after the first call waits up to
  // period. Empty once stop() was called.
  std::string next(vlp::web::Cursor& cursor, bool first, std::chrono::milliseconds period) {
    std::unique_lock lk(mu_);
    if (!first) cv_.wait_for(lk, period, [&] { return stopping_; });
    if (stopping_) return {};
    std::string out = first ? map_event_ : std::string();
    out += vlp::web::sse_event("state", state_.update(vlp::svc::realtime_ns(), cursor));
    return out;
  }

  void stop() {
    {
      std::lock_guard lk(mu_);
      stopping_ = true;
    }
    cv_.notify_all();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  vlp::web::WebState state_;
  const std::string map_event_;
};

}  // namespace

int main(int argc, char** argv) {
  return vlp::svc::run_main(argc, argv, [](int ac, char** av) {
    vlp::svc::Service svc("vlp-web", "Live map of the receivers, their tracks and noise, over HTTP");
    WebConfig cfg;
    auto& o = svc.options();
    o.add("map", cfg.map_path, "room map TOML (the page draws its room and LEDs)");
    o.add("listen", cfg.listen, "HTTP address HOST:PORT ([IPV6]:PORT); keep it on localhost unless a proxy guards it");
    o.add("www_dir", cfg.www_dir, "the page's files (default: share/vlp/www beside bin/)");
    o.add("max_clients", cfg.max_clients, "event streams served at once (more get 503)");
    o.add("update_period_ms", cfg.update_period_ms, "interval of the state events");
    o.add("stale_s", cfg.stale_s, "a receiver without a fix this long is marked stale");
    o.add("trail_points", cfg.trail_points, "track positions kept per receiver for the trail");
    o.add("receivers", cfg.rx.receivers,
          "show only these receivers: exact ids (always shown) or fnmatch patterns (repeatable; default all)",
          "--receiver");
    o.add("max_receivers", cfg.rx.max_receivers, "receivers shown at most besides the configured ones (bounds memory)");
    o.add("receiver_expiry_s", cfg.rx.receiver_expiry_s, "a receiver silent this long is forgotten");
    o.add("probation_frames", cfg.rx.probation_frames,
          "good frames (an ok fix or track, once per RSS window) before a new receiver can no longer be "
          "displaced by another new id");
    o.add("new_receivers_per_s", cfg.rx.new_receivers_per_s, "new receiver ids admitted per second at most");
    svc.parse(ac, av);
    svc.validate(cfg);
    const std::string www = cfg.www_dir.empty() ? default_www_dir() : cfg.www_dir;
    if (!std::filesystem::is_regular_file(std::filesystem::path(www) / "index.html"))
      throw ConfigError(www, 0, "www_dir", "no index.html here (build vlp-web-www, or give --www-dir)");
    vlp::RoomMap map = vlp::parse_map(vlp::svc::read_config_file(cfg.map_path), cfg.map_path);
    spdlog::info("map {}: {} LEDs; page from {}", cfg.map_path, map.leds.size(), www);
    spdlog::info("receivers: {}", cfg.rx.filter().describe());
    Hub hub(std::move(map),
            {cfg.rx.max_receivers, cfg.trail_points, cfg.stale_s, cfg.rx.receiver_expiry_s, cfg.rx.probation_frames,
             cfg.rx.new_receivers_per_s},
            cfg.rx.filter());

    // Ids outside the documented set never reach the page (docs/topics.md), as at every
    // other service's door.
    const auto bad_id = [&](const std::string& id) { return !vlp::svc::checked_id(id, svc.drops()); };
    // Refusals counted by reason; an id the allow-list does not name is not ours.
    const auto refused = [&](const std::string& id) {
      const std::string why = hub.apply([](auto& st) { return std::string(st.refusal()); });
      if (why != "not_allowed") svc.drops().drop(why, fmt::format("{}: refused", id));
    };
    svc.subscribe<vlp_Fix>([&](const vlp_Fix& s, const dds_sample_info_t&) {
      vlp::web::FixIn f{str(s.receiver_id), s.x_m, s.y_m, s.hdop, str(s.status), s.source_time_ns};
      if (bad_id(f.receiver_id)) return;
      if (!hub.apply([&](auto& st) { return st.on_fix(f, vlp::svc::realtime_ns()); })) refused(f.receiver_id);
    });
    svc.subscribe<vlp_TrackState>([&](const vlp_TrackState& s, const dds_sample_info_t&) {
      vlp::web::TrackIn t{str(s.receiver_id), s.x_m, s.y_m, s.vx_mps, s.vy_mps, {}, str(s.status), s.source_time_ns};
      if (bad_id(t.receiver_id)) return;
      std::copy(std::begin(s.covariance), std::end(s.covariance), t.covariance.begin());
      if (!hub.apply([&](auto& st) { return st.on_track(t, vlp::svc::realtime_ns()); })) refused(t.receiver_id);
    });
    svc.subscribe<vlp_NoiseEstimate>([&](const vlp_NoiseEstimate& s, const dds_sample_info_t&) {
      vlp::web::NoiseIn n;
      n.receiver_id = str(s.receiver_id);
      if (bad_id(n.receiver_id)) return;
      n.led_id = str(s.led_id);
      n.sigma = s.sigma;
      n.N = s.N;
      n.rate_hz = s.rate_hz;
      n.sample_count = s.sample_count;
      n.fit_tau_lo_s = s.fit_tau_lo_s;
      n.fit_tau_hi_s = s.fit_tau_hi_s;
      for (std::uint32_t i = 0; i < s.curve._length && i < vlp_MAX_ALLAN_POINTS; ++i)
        n.curve.emplace_back(s.curve._buffer[i].tau_s, s.curve._buffer[i].oadev);
      n.ok = s.ok;
      n.message = str(s.message);
      if (!hub.apply([&](auto& st) { return st.on_noise(n, vlp::svc::realtime_ns()); }))
        refused(n.receiver_id + "/" + vlp::svc::printable(n.led_id));
    });
    svc.subscribe<vlp_AcquireStatus>([&](const vlp_AcquireStatus& s, const dds_sample_info_t&) {
      vlp::web::StatusIn st{str(s.receiver_id), s.connected, s.frames_ok, s.lost_frames};
      if (bad_id(st.receiver_id)) return;
      if (!hub.apply([&](auto& w) { return w.on_status(st, vlp::svc::realtime_ns()); })) refused(st.receiver_id);
    });

    svc.on_tick([&] { hub.apply([](auto& st) { return st.expire(vlp::svc::realtime_ns()); }); });

    httplib::Server http;
    // One thread per event stream, plus some for the static files.
    const std::size_t threads = cfg.max_clients + 4;
    http.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
    http.set_default_headers({{"X-Content-Type-Options", "nosniff"},
                              {"Content-Security-Policy", "default-src 'self'; img-src 'self' data:"},
                              {"Referrer-Policy", "no-referrer"}});
    http.set_payload_max_length(16 * 1024);
    // Not httplib's default SO_REUSEPORT, with which a second vlp-web could bind the same
    // port and take half the connections. A small send buffer (inherited by accepted
    // sockets) bounds how long a client that stops reading its event stream holds its
    // slot: until that and its receive buffer are full, then the write times out.
    http.set_socket_options([](socket_t sock) {
      const int yes = 1, send_buffer = 32 * 1024;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
      setsockopt(sock, SOL_SOCKET, SO_SNDBUF, &send_buffer, sizeof send_buffer);
    });
    // An idle keep-alive connection holds a pool thread: let it go soon.
    http.set_keep_alive_timeout(1);
    http.set_read_timeout(5);
    http.set_write_timeout(5);
    if (!http.set_mount_point("/", www)) throw ConfigError(www, 0, "www_dir", "not a directory");

    std::atomic<std::size_t> clients{0};
    const auto period = std::chrono::milliseconds(static_cast<long>(cfg.update_period_ms));
    http.Get("/events", [&](const httplib::Request&, httplib::Response& res) {
      std::size_t n = clients.load();
      do {
        if (n >= cfg.max_clients) {
          res.status = 503;
          res.set_header("Retry-After", "5");
          res.set_content("too many event streams (max_clients " + std::to_string(cfg.max_clients) + ")\n",
                          "text/plain");
          return;
        }
      } while (!clients.compare_exchange_weak(n, n + 1));
      vlp::svc::status_note("web clients", std::to_string(n + 1));
      res.set_header("Cache-Control", "no-store");
      auto cursor = std::make_shared<vlp::web::Cursor>();
      auto first = std::make_shared<bool>(true);
      res.set_chunked_content_provider(
          "text/event-stream",
          [&hub, cursor, first, period](std::size_t, httplib::DataSink& sink) {
            const std::string ev = hub.next(*cursor, *first, period);
            *first = false;
            if (ev.empty()) {
              sink.done();
              return true;
            }
            return sink.write(ev.data(), ev.size());  // false: the client went away
          },
          [&clients](bool) { vlp::svc::status_note("web clients", std::to_string(--clients)); });
    });

    const Listen at = *parse_listen(cfg.listen);
    if (!http.bind_to_port(at.host, at.port))
      throw std::runtime_error("cannot listen on " + cfg.listen + " (address in use or not local?)");
    spdlog::info("serving http://{}/ (at most {} event streams)", cfg.listen, cfg.max_clients);
    std::thread server([&] { http.listen_after_bind(); });
    struct Joiner {
      Hub& hub;
      httplib::Server& http;
      std::thread& t;
      ~Joiner() {
        hub.stop();
        http.stop();
        if (t.joinable()) t.join();
      }
    } joiner{hub, http, server};
    return svc.run();
  });
}
