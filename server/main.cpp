// shiptwin-server: hosts many live digital twins behind the REST + WebSocket API of
// docs/api.md. See server/server.h for the lifecycle and server/config.h for the flags.
#include <cstdlib>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "api/version.h"
#include "server/config.h"
#include "server/server.h"

int main(int argc, char** argv) {
  using namespace shiptwin::server;
  std::vector<std::string> args(argv + 1, argv + argc);
  const int cores = static_cast<int>(std::thread::hardware_concurrency());
  ConfigOutcome outcome = ParseServerConfig(
      args,
      [](const std::string& name) -> std::optional<std::string> {
        const char* v = std::getenv(name.c_str());
        if (!v) return std::nullopt;
        return std::string(v);
      },
      cores);
  if (auto* error = std::get_if<ConfigError>(&outcome)) {
    std::cerr << "shiptwin-server: " << error->message << "\n";
    return 2;
  }
  const ServerConfig& config = std::get<ServerConfig>(outcome);
  if (config.show_help) {
    std::cout << UsageText();
    return 0;
  }
  if (config.show_version) {
    std::cout << shiptwin::api::VersionJson().dump() << "\n";
    return 0;
  }
  if (!config.probe_url.empty()) return RunProbe(config.probe_url, std::cerr);
  return RunServer(config, std::cout);
}
