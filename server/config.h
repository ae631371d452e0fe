// shiptwin-server's command line (docs/api.md "The server"): every flag is also read from
// the environment as SHIPTWIN_<NAME> (dashes -> underscores, booleans 1/0); precedence is
// flag > environment > default. Parsing is a pure function of the arguments and an environment
// lookup so that it is unit-tested without a process.
//
// Cross-flag rules: --read-key needs --api-key (a read key alone would leave writes open while
// closing reads); keys are at least 16 characters with no spaces or control characters; origins
// are `scheme://host[:port]` (or `*`); --allowed-hosts lists host names or IP addresses without
// ports (or `*`); --trusted-proxy lists IP addresses. Keys are never printed
// (EffectiveConfigText redacts them).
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
  std::string signalk_self;  // twin id Signal K calls `self`; "" = the demo twin ("demo")
  std::string state_dir;     // "" = off
  double snapshot_interval_s = 10;
  std::string api_key;  // secrets: never printed
  std::string read_key;
  std::string allowed_origins;             // comma-separated
  std::string cors_origins;                // comma-separated
  std::string allowed_hosts;               // comma-separated; "" = localhost + the bind address
  double rate_limit_rps = 0;               // 0 = off
  std::string trusted_proxy;               // comma-separated IP addresses
  int64_t max_connections = 1000;          // open TCP connections (HTTP + WebSocket); 503 beyond
  int64_t max_subscribers_per_twin = 256;  // stream subscriptions of one twin; 429 beyond
  double max_sim_load = 0;  // RK4 ticks/s, sum of time_scale x control_hz x weight; 0 = auto
  double forecast_cpu_budget_s = 10;  // one forecast's estimated CPU (422 beyond)
  double max_forecast_cpu_s = 20;     // all forecasts in flight (429 beyond)
  int job_threads = 1;                // polar job threads (SCHED_IDLE)
  int64_t max_jobs = 4;               // polar jobs queued or running (429 beyond)
  double max_job_cpu_s = 600;         // one polar job's estimated CPU (422 beyond)
  double stall_timeout_s = 10;        // a WebSocket client not keeping up this long: close 1008
  double request_timeout_s = 10;      // a request's head and body must arrive within this
  double idle_timeout_s = 30;         // an idle keep-alive HTTP connection is closed after this
  int64_t max_answer_bytes = int64_t{256} << 20;  // HTTP answers queued and unwritten; 503 beyond
  double history_s = 300;  // telemetry ring length per twin, simulated seconds
  double drain_delay_s = 0;
  double shutdown_timeout_s = 8;
  // NMEA 0183 over TCP (server/nmea_tcp.h): off unless nmea_port is given.
  int nmea_port = 0;      // 0 = off; 10110 is the convention
  std::string nmea_host;  // "" = 127.0.0.1 when keys are set, else --host
  std::string nmea_twin;  // "" = --signalk-self, else the demo twin "demo"
  double nmea_hz = 10;    // sentence sets per second per client
  int64_t nmea_max_clients = 64;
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

// --max-sim-load when it is 0 (auto): kAutoSimLoadPerThread ticks/s per simulation thread.
inline constexpr double kAutoSimLoadPerThread = 250000;
double EffectiveSimLoadLimit(const ServerConfig& config);

// Splits a comma-separated flag value into trimmed, non-empty items.
std::vector<std::string> SplitList(std::string_view text);

std::string_view ToString(LogLevel level);
std::string_view ToString(LogFormat format);

}  // namespace shiptwin::server
