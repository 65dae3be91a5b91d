#pragma once
// The skeleton every vlp service is built on. A service's main is
//
//   int main(int argc, char** argv) {
//     return vlp::svc::run_main(argc, argv, [](int ac, char** av) {
//       vlp::svc::Service svc("vlp-foo", "what it does");   // first: blocks SIGTERM/SIGINT
//       FooConfig cfg;                                        // in-class defaults
//       svc.options().add("rate_hz", cfg.rate_hz, "...");     // flag --rate-hz, TOML rate_hz
//       svc.parse(ac, av);                                    // CLI, then --config FILE.toml
//       svc.validate(cfg);                                    // errors name file:line or flag
//       vlp::svc::Writer<vlp_Fix> out(svc.participant());
//       svc.subscribe<vlp_RssFrame>([&](const vlp_RssFrame& f, const dds_sample_info_t&) {...});
//       return svc.run();                                     // until SIGTERM/SIGINT
//     });
//   }
//
// run() waits on one DDS waitset: a read condition per subscribed reader (handlers run on
// the calling thread, one at a time) and a guard condition that a signal thread
// triggers on SIGTERM/SIGINT (before run(), from the constructor on, they end the process
// at once with exit code 0). The waitset timeout serves only systemd: READY=1 when the
// loop starts, WATCHDOG=1 every $WATCHDOG_USEC/2 while it turns, STATUS= with the rates,
// receivers and drops (status.hpp) every status period, STOPPING=1 when it ends.
// Every service has --version; the first log line names the version too. A handler that throws ends run() with that exception, which
// run_main logs (exit 1). Bad input is not an exception: count it with drops().
#include <dds/dds.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdint>
#include <functional>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "vlp/svc/dds.hpp"
#include "vlp/svc/drops.hpp"
#include "vlp/svc/notify.hpp"
#include "vlp/svc/options.hpp"

namespace vlp::svc {

// Allocator settings for a long-running process that sees id churn (service.cpp says
// why); run_main calls it first, `vlp monitor` too.
void bound_heap_growth();

// Gives the pages of freed heap memory back to the system (glibc keeps them otherwise):
// after a reader's renewal has freed its whole cache.
void release_freed_heap();

// Settings every service has.
struct CommonConfig {
  std::string config_file;         // --config: TOML with the service's settings
  std::string log_level = "info";  // trace, debug, info, warn, error, critical, off
  int domain = -1;                 // DDS domain id; -1: the one of $CYCLONEDDS_URI
  void validate() const;           // throws ConfigError("CommonConfig", key)
};

// Thrown by Service::parse: exit with this code (0 after --help or --version, 2 after a
// command-line error).
struct ExitRequest {
  int code;
};

class Service {
 public:
  Service(std::string name, std::string description);
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  CLI::App& cli() { return app_; }
  Options& options() { return options_; }
  const CommonConfig& common() const { return common_; }
  const std::string& name() const { return name_; }

  // Parses the command line, then the --config file (flags win), and sets up logging.
  // Throws ExitRequest (help, usage errors) or vlp::ConfigError.
  void parse(int argc, char** argv);

  // cfg.validate(), its ConfigError naming the file:line or flag the bad value came from.
  template <class Config>
  void validate(const Config& cfg) const {
    try {
      cfg.validate();
    } catch (const ConfigError& e) {
      throw options_.locate(e);
    }
  }

  // Created on first use, on the configured domain.
  Participant& participant();

  // Calls handler each time reader has samples; the handler must take them all.
  void on_readable(dds_entity_t reader, std::function<void()> handler);

  // Creates a reader of T (owned by the service) whose samples go to
  // on_sample(const T&, const dds_sample_info_t&).
  // Renews the reader when its instance budget is spent (dds.hpp), counted as a drop.
  template <class T, class F>
  Reader<T>& subscribe(F on_sample) {
    auto reader = std::make_shared<Reader<T>>(participant());
    Reader<T>* r = reader.get();
    owned_.push_back(std::move(reader));
    on_readable(r->get(), [r, on_sample]() mutable { r->take_each(on_sample); });
    watches_.back().renew = [this, r]() -> dds_entity_t {
      if (!r->renewal_due()) return 0;
      r->renew();
      release_freed_heap();
      drops_.drop("reader_renewed", std::string(TopicInfo<T>::name) + ": more than " +
                                        std::to_string(kReaderInstanceBudget) +
                                        " instances (receiver ids); reader renewed");
      return r->get();
    };
    return *r;
  }

  // Calls handler about once a second from run()'s loop (expiry of receiver state).
  void on_tick(std::function<void()> handler) { ticks_.push_back(std::move(handler)); }

  // Runs the loop until a signal or stop(); returns the exit code (0).
  int run();
  // Ends run() after the current handler (thread-safe).
  void stop();

  DropCounter& drops() { return drops_; }

 private:
  class SignalThread;

  std::string name_;
  CLI::App app_;
  Options options_;
  CommonConfig common_;
  std::unique_ptr<SignalThread> signals_;  // first: blocks the signals before any thread
  Notifier notifier_;
  DropCounter drops_;
  std::unique_ptr<Participant> participant_;
  std::unique_ptr<GuardCondition> stop_;
  std::atomic<bool> stop_requested_{false};
  std::atomic<bool> running_{false};  // run() has its stop condition: SIGTERM stops, not exits
  static constexpr std::chrono::seconds status_period_{5};  // STATUS= under systemd
  std::vector<std::shared_ptr<void>> owned_;
  struct Watch {
    ReadCondition condition;
    std::function<void()> handler;
    // After the handler: the new reader when it renewed itself (0: none), whose condition
    // replaces this one.
    std::function<dds_entity_t()> renew;
  };
  std::vector<Watch> watches_;
  std::vector<std::function<void()>> ticks_;
};

// Runs body and turns every way out into an exit code: ExitRequest its code (2 for
// command-line errors), vlp::ConfigError 2, any other exception 1 (logged, with the
// exception's message).
int run_main(int argc, char** argv, const std::function<int(int, char**)>& body);

// CLOCK_REALTIME in nanoseconds since the Unix epoch.
std::int64_t realtime_ns();

// The whole of a file named in the configuration (a map, say), bounded (files.hpp);
// ConfigError if unreadable, a directory, a device or too large.
std::string read_config_file(const std::string& path);

}  // namespace vlp::svc
