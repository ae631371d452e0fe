// shiptwin-server's command line (api-contract.md "Command lines"): every flag is also read from
// the environment as SHIPTWIN_<NAME> (dashes -> underscores, booleans 1/0); precedence is
// flag > environment > default. Parsing is a pure function of the arguments and an environment
// lookup so that it is unit-tested without a process.
//
// Flags whose behaviour belongs to the reliability issue (--state-dir, --snapshot-interval-s,
// --api-key, --read-key, --allowed-origins, --cors-origins, --rate-limit-rps, --trusted-proxy)
// are parsed, validated and printed (keys redacted) now; --max-twins is enforced now (429).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace shiptwin::server {

enum class LogFormat { kText, kJson };
enum class LogLevel { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3 };

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;  // 0 = any free port (the chosen one is printed)
  std::string static_dir = "web_static";
  int sim_threads = 0;  // 0 until resolved: hardware cores
  int io_threads = 1;
  int64_t max_twins = 10000;
  bool no_demo = false;
  std::string state_dir;  // "" = off
  double snapshot_interval_s = 10;
  std::string api_key;  // secrets: never printed
  std::string read_key;
  std::string allowed_origins;  // comma-separated
  std::string cors_origins;     // comma-separated
  double rate_limit_rps = 0;    // 0 = off
  std::string trusted_proxy;
  double history_s = 300;  // telemetry ring length per twin, simulated seconds
  double drain_delay_s = 0;
  double shutdown_timeout_s = 8;
  LogLevel log_level = LogLevel::kInfo;
  LogFormat log_format = LogFormat::kText;
  std::string probe_url;      // --probe URL: fetch and exit (container health checks)
  bool show_version = false;  // --version
  bool show_help = false;     // --help
};

// What the process should do after parsing.
struct ConfigError {
  std::string message;  // names the flag or variable
};
using ConfigOutcome = std::variant<ServerConfig, ConfigError>;

// Environment lookup: returns the value of a variable or nullopt. Production passes getenv.
using EnvLookup = std::function<std::optional<std::string>(const std::string& name)>;

// args excludes argv[0]. Accepts `--flag value` and `--flag=value`; booleans take no value on the
// command line (`--no-demo`). sim_threads is resolved to `hardware_cores` when not given.
ConfigOutcome ParseServerConfig(const std::vector<std::string>& args, const EnvLookup& env,
                                int hardware_cores);

// The effective configuration, one `name = value` line per flag, secrets redacted.
std::string EffectiveConfigText(const ServerConfig& config);

// Usage text for --help.
std::string UsageText();

// Flags accepted now whose behaviour is built by the reliability issue, that are set in `config`
// (for a start-up warning that they are not enforced yet).
std::vector<std::string> NotYetEnforcedFlags(const ServerConfig& config);

std::string_view ToString(LogLevel level);
std::string_view ToString(LogFormat format);

}  // namespace shiptwin::server
