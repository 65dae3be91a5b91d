#include "vlp/svc/service.hpp"

#include <malloc.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <optional>
#include <system_error>
#include <thread>

#include "vlp/config_error.hpp"
#include "vlp/svc/files.hpp"
#include "vlp/svc/logging.hpp"
#include "vlp/svc/status.hpp"
#include "vlp/version.hpp"

namespace vlp::svc {

namespace {

constexpr std::array<const char*, 7> kLogLevels = {"trace", "debug", "info",    "warn",
                                                   "error", "critical", "off"};

[[noreturn]] void throw_errno(const char* what) {
  throw std::system_error(errno, std::generic_category(), what);
}

}  // namespace

void CommonConfig::validate() const {
  bool known = false;
  for (const char* l : kLogLevels) known = known || log_level == l;
  if (!known)
    throw ConfigError("CommonConfig", 0, "log_level",
                      "must be one of trace, debug, info, warn, error, critical, off; got '" +
                          log_level + "'");
  // Cyclone's default port mapping has room for domains 0..232.
  if (domain < -1 || domain > 232)
    throw ConfigError("CommonConfig", 0, "domain",
                      "must be -1 (from the configuration) or 0..232, got " +
                          std::to_string(domain));
}

// SIGTERM and SIGINT are blocked in every thread (DDS's threads, created later,
// inherit the mask) and read from a signalfd by one thread, which may then call
// anything, e.g. dds_set_guardcondition: nothing runs in signal-handler context.
class Service::SignalThread {
 public:
  SignalThread() {
    sigemptyset(&set_);
    sigaddset(&set_, SIGTERM);
    sigaddset(&set_, SIGINT);
    if (const int rc = pthread_sigmask(SIG_BLOCK, &set_, nullptr); rc != 0) {
      errno = rc;
      throw_errno("pthread_sigmask");
    }
    signal_fd_ = signalfd(-1, &set_, SFD_CLOEXEC);
    if (signal_fd_ < 0) throw_errno("signalfd");
    quit_fd_ = eventfd(0, EFD_CLOEXEC);
    if (quit_fd_ < 0) throw_errno("eventfd");
  }

  ~SignalThread() {
    if (thread_.joinable()) {
      const std::uint64_t one = 1;
      if (::write(quit_fd_, &one, sizeof one) == sizeof one) thread_.join();
      else thread_.detach();
    }
    ::close(quit_fd_);
    ::close(signal_fd_);
    // The signals stay blocked: unblocking would let a late SIGTERM kill the process
    // on its way out instead of letting it finish with its exit code.
  }

  void start(std::function<void(int)> on_signal) {
    if (thread_.joinable()) return;
    thread_ = std::thread([this, on_signal = std::move(on_signal)] {
      pollfd fds[2] = {{signal_fd_, POLLIN, 0}, {quit_fd_, POLLIN, 0}};
      for (;;) {
        if (::poll(fds, 2, -1) < 0) {
          if (errno == EINTR) continue;
          spdlog::error("signal thread: poll: {}", std::strerror(errno));
          return;
        }
        if (fds[1].revents != 0) return;
        signalfd_siginfo si{};
        if ((fds[0].revents & POLLIN) && ::read(signal_fd_, &si, sizeof si) == sizeof si)
          on_signal(static_cast<int>(si.ssi_signo));
      }
    });
  }

 private:
  sigset_t set_{};
  int signal_fd_ = -1;
  int quit_fd_ = -1;
  std::thread thread_;
};

Service::Service(std::string name, std::string description)
    : name_(std::move(name)),
      app_(std::move(description), name_),
      options_(app_),
      signals_(std::make_unique<SignalThread>()) {
  setup_logging(name_);
  app_.set_version_flag("--version", name_ + " " + vlp::version_string());
  app_.add_option("--config", common_.config_file,
                  "TOML file with any of these settings (keys as the long flags, '_' for '-'); "
                  "flags override it")
      ->check(CLI::ExistingFile);
  options_.add("log_level", common_.log_level, "trace, debug, info, warn, error, critical, off");
  options_.add("domain", common_.domain, "DDS domain id; -1: the one of $CYCLONEDDS_URI");
  // From here on: a service still reading its configuration (a FIFO, a slow mount) or
  // starting up is stopped by SIGTERM too, at once, as there is nothing to finish yet.
  signals_->start([this](int signo) {
    if (running_) {
      spdlog::info("received {}, stopping", strsignal(signo));
      stop();
      return;
    }
    spdlog::info("received {} before the service ran, exiting", strsignal(signo));
    spdlog::default_logger()->flush();
    std::_Exit(0);
  });
}

Service::~Service() {
  watches_.clear();
  owned_.clear();
  stop_.reset();
  participant_.reset();
  signals_.reset();
}

void Service::parse(int argc, char** argv) {
  try {
    app_.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version end with 0. Anything else wrong on the command line is a
    // configuration error like a bad file: exit 2, which the units do not restart.
    throw ExitRequest{app_.exit(e) == 0 ? 0 : 2};
  }
  // The first line of every log: which build is running.
  spdlog::info("{} {}", name_, vlp::version_string());
  if (!common_.config_file.empty()) options_.load_toml_file(common_.config_file);
  validate(common_);
  spdlog::set_level(spdlog::level::from_str(common_.log_level));
}

Participant& Service::participant() {
  if (!participant_)
    participant_ = std::make_unique<Participant>(
        common_.domain < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(common_.domain));
  return *participant_;
}

void Service::on_readable(dds_entity_t reader, std::function<void()> handler) {
  watches_.push_back({ReadCondition(reader), std::move(handler), {}});
}

void Service::stop() {
  stop_requested_ = true;
  if (stop_) stop_->trigger();
}

int Service::run() {
  Participant& p = participant();
  stop_ = std::make_unique<GuardCondition>(p);
  WaitSet ws(p);
  ws.attach(stop_->get(), 0);  // tag 0: stop; tag i + 1: watches_[i]
  for (std::size_t i = 0; i < watches_.size(); ++i)
    ws.attach(watches_[i].condition.get(), static_cast<dds_attach_t>(i + 1));
  running_ = true;

  if (!notifier_.notify("READY=1")) spdlog::warn("sd_notify READY=1 failed: {}", std::strerror(errno));
  notifier_.notify("STATUS=running, nothing received yet");
  spdlog::info("running ({} readers{})", watches_.size(),
               notifier_.watchdog_interval() ? ", watchdog on" : "");
  using clock = std::chrono::steady_clock;
  const auto watchdog = notifier_.watchdog_interval();
  auto next_ping = clock::now() + watchdog.value_or(std::chrono::microseconds(0));
  // STATUS= only when someone listens (NOTIFY_SOCKET); otherwise no timer at all.
  std::optional<clock::time_point> next_status;
  if (notifier_.enabled()) next_status = clock::now() + status_period_;
  StatusBoard::process().line(0);  // rates from here
  std::optional<clock::time_point> next_tick;
  if (!ticks_.empty()) next_tick = clock::now() + std::chrono::seconds(1);
  while (!stop_requested_) {
    std::optional<clock::time_point> deadline = next_status;
    if (watchdog && (!deadline || next_ping < *deadline)) deadline = next_ping;
    if (next_tick && (!deadline || *next_tick < *deadline)) deadline = next_tick;
    std::chrono::nanoseconds timeout(-1);
    if (deadline)
      timeout = std::max(std::chrono::nanoseconds(0),
                         std::chrono::duration_cast<std::chrono::nanoseconds>(*deadline - clock::now()));
    for (const dds_attach_t tag : ws.wait(timeout)) {
      if (tag == 0) {
        stop_->take();
        continue;
      }
      Watch& w = watches_[static_cast<std::size_t>(tag - 1)];
      w.handler();
      if (!w.renew) continue;
      const dds_entity_t old_condition = w.condition.get();
      if (const dds_entity_t reader = w.renew()) {  // the old condition went with the old reader
        dds_waitset_detach(ws.get(), old_condition);
        w.condition = ReadCondition(reader);
        ws.attach(w.condition.get(), tag);
      }
    }
    const auto now = clock::now();
    if (watchdog && now >= next_ping) {
      if (!notifier_.notify("WATCHDOG=1")) spdlog::warn("sd_notify WATCHDOG=1 failed");
      next_ping = now + *watchdog;
    }
    if (next_tick && now >= *next_tick) {
      for (auto& t : ticks_) t();
      next_tick = now + std::chrono::seconds(1);
    }
    if (next_status && now >= *next_status) {
      notifier_.notify("STATUS=" + StatusBoard::process().line(drops_.total()));
      next_status = now + status_period_;
    }
  }
  notifier_.notify("STOPPING=1");
  drops_.log_summary();
  spdlog::info("stopped");
  return 0;
}

void bound_heap_growth() {
  // Under receiver-id churn Cyclone DDS allocates and frees every reader's instance
  // tables and samples at thousands per second. glibc's default raises its mmap threshold
  // each time a large mmapped block is freed, after which such blocks come from the heap
  // and fragment it, and every thread gets an arena of its own: in-use memory stays flat
  // while the process's footprint creeps (tools/soak: vlp-track +10 % in 3 min). A fixed
  // threshold keeps large blocks mmapped (returned to the system when freed); two arenas
  // are enough for a service's few busy threads.
  ::mallopt(M_MMAP_THRESHOLD, 64 * 1024);
  ::mallopt(M_ARENA_MAX, 2);
}

void release_freed_heap() { ::malloc_trim(0); }

int run_main(int argc, char** argv, const std::function<int(int, char**)>& body) {
  bound_heap_growth();
  try {
    return body(argc, argv);
  } catch (const ExitRequest& e) {
    return e.code;
  } catch (const ConfigError& e) {
    spdlog::critical("configuration: {}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    return 1;
  } catch (...) {
    spdlog::critical("unknown exception");
    return 1;
  }
}

std::string read_config_file(const std::string& path) { return read_bounded_file(path); }

std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace vlp::svc
