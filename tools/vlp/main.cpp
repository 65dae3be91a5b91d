#include <exception>
#include <iostream>
#include <memory>

#include "command.hpp"
#include "vlp/svc/service.hpp"
#include "vlp/version.hpp"

namespace vlp::tool {
std::vector<Command>& commands() {
  static std::vector<Command> all;
  return all;
}
}  // namespace vlp::tool

int main(int argc, char** argv) {
  vlp::svc::bound_heap_growth();  // vlp monitor and vlp record run as long as the services
  CLI::App app{"vlp: visible light positioning with Allan-variance noise measurement"};
  // Handled as soon as it is parsed: before the check that a subcommand was given.
  app.set_version_flag("--version", std::string("vlp ") + vlp::version_string())->trigger_on_parse();
  app.require_subcommand(1);
  std::vector<std::pair<CLI::App*, vlp::tool::Runner>> runners;
  for (const auto& cmd : vlp::tool::commands()) {
    CLI::App* sub = app.add_subcommand(cmd.name, cmd.help);
    runners.emplace_back(sub, cmd.setup(*sub));
  }
  CLI11_PARSE(app, argc, argv);
  for (auto& [sub, run] : runners) {
    if (!sub->parsed()) continue;
    try {
      return run();
    } catch (const std::exception& e) {
      std::cerr << "vlp " << sub->get_name() << ": " << e.what() << "\n";
      return 1;
    }
  }
  return 1;
}
