#include "server/config.h"

#include <arpa/inet.h>
#include <netinet/in.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <sstream>

#include "api/twin_codec.h"
#include "server/http_policy.h"

namespace shiptwin::server {
namespace {

enum class Kind { kString, kInt, kNumber, kBool, kLogLevel, kLogFormat };

// One row per flag: name (without dashes), kind, range for numbers, the member it sets, and
// whether it is a secret (redacted when printed).
struct Flag {
  std::string_view name;
  Kind kind;
  double min;
  double max;
  bool min_exclusive;
  std::function<void(ServerConfig&, const std::string&, double)> set;
  std::function<std::string(const ServerConfig&)> show;
  std::string_view help;
  bool secret = false;
  bool in_env = true;  // --probe / --version / --help are command-line only
};

std::string Num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

const std::vector<Flag>& Flags() {
  constexpr double kBig = 1e15;
  static const std::vector<Flag> flags = {
      {"host", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.host = s; },
       [](const ServerConfig& c) { return c.host; }, "address to listen on (127.0.0.1)"},
      {"port", Kind::kInt, 0, 65535, false,
       [](ServerConfig& c, const std::string&, double v) { c.port = static_cast<int>(v); },
       [](const ServerConfig& c) { return std::to_string(c.port); },
       "TCP port (8080; 0 = any free port)"},
      {"static-dir", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.static_dir = s; },
       [](const ServerConfig& c) { return c.static_dir; },
       "folder of the assembled dashboard served at / (web_static)"},
      {"sim-threads", Kind::kInt, 1, 256, false,
       [](ServerConfig& c, const std::string&, double v) { c.sim_threads = static_cast<int>(v); },
       [](const ServerConfig& c) { return std::to_string(c.sim_threads); },
       "simulation worker threads (hardware cores)"},
      {"io-threads", Kind::kInt, 1, 64, false,
       [](ServerConfig& c, const std::string&, double v) { c.io_threads = static_cast<int>(v); },
       [](const ServerConfig& c) { return std::to_string(c.io_threads); },
       "network I/O threads (1)"},
      {"max-twins", Kind::kInt, 0, kBig, false,
       [](ServerConfig& c, const std::string&, double v) { c.max_twins = static_cast<int64_t>(v); },
       [](const ServerConfig& c) { return std::to_string(c.max_twins); },
       "most twins hosted at once; creating more answers 429 (10000)"},
      {"no-demo", Kind::kBool, 0, 0, false,
       [](ServerConfig& c, const std::string&, double v) { c.no_demo = v != 0; },
       [](const ServerConfig& c) { return std::string(c.no_demo ? "true" : "false"); },
       "do not create the demo twin"},
      {"signalk-self", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.signalk_self = s; },
       [](const ServerConfig& c) {
         return c.signalk_self.empty() ? std::string("(the demo twin)") : c.signalk_self;
       },
       "twin id that Signal K calls self and NMEA streams by default (the demo twin)"},
      {"state-dir", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.state_dir = s; },
       [](const ServerConfig& c) {
         return c.state_dir.empty() ? std::string("(off)") : c.state_dir;
       },
       "folder for snapshots (off unless given)"},
      {"snapshot-interval-s", Kind::kNumber, 0, kBig, true,
       [](ServerConfig& c, const std::string&, double v) { c.snapshot_interval_s = v; },
       [](const ServerConfig& c) { return Num(c.snapshot_interval_s); },
       "seconds between snapshots (10)"},
      {"api-key", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.api_key = s; },
       [](const ServerConfig& c) {
         return std::string(c.api_key.empty() ? "(not set)" : "(set, redacted)");
       },
       "key required for every mutating request (Authorization: Bearer KEY, or ?access_token= "
       "on a WebSocket upgrade); prefer SHIPTWIN_API_KEY over the command line",
       true},
      {"read-key", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.read_key = s; },
       [](const ServerConfig& c) {
         return std::string(c.read_key.empty() ? "(not set)" : "(set, redacted)");
       },
       "key required for reads too (read-only: a mutation with it is 403); needs --api-key", true},
      {"allowed-origins", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.allowed_origins = s; },
       [](const ServerConfig& c) {
         return c.allowed_origins.empty() ? std::string("(none)") : c.allowed_origins;
       },
       "comma-separated Origins allowed on WebSocket upgrades besides the same origin "
       "(default: localhost on any port; * = any)"},
      {"cors-origins", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.cors_origins = s; },
       [](const ServerConfig& c) {
         return c.cors_origins.empty() ? std::string("(none)") : c.cors_origins;
       },
       "comma-separated Origins allowed to call the REST API cross-origin (CORS; default none; "
       "* = any)"},
      {"allowed-hosts", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.allowed_hosts = s; },
       [](const ServerConfig& c) {
         return c.allowed_hosts.empty() ? std::string("(localhost, 127.0.0.1, [::1], --host)")
                                        : c.allowed_hosts;
       },
       "comma-separated host names the server answers for, any port, checked on the Host header "
       "of every request but /livez and /readyz; others get 421 (default: localhost, 127.0.0.1, "
       "[::1] and --host; * = any)"},
      {"rate-limit-rps", Kind::kNumber, 0, kBig, false,
       [](ServerConfig& c, const std::string&, double v) { c.rate_limit_rps = v; },
       [](const ServerConfig& c) { return Num(c.rate_limit_rps); },
       "HTTP requests per second per client address, burst of the same size (0 = off)"},
      {"trusted-proxy", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.trusted_proxy = s; },
       [](const ServerConfig& c) {
         return c.trusted_proxy.empty() ? std::string("(none)") : c.trusted_proxy;
       },
       "comma-separated proxy IP addresses whose X-Forwarded-For names the client"},
      {"max-connections", Kind::kInt, 1, 1e6, false,
       [](ServerConfig& c, const std::string&, double v) {
         c.max_connections = static_cast<int64_t>(v);
       },
       [](const ServerConfig& c) { return std::to_string(c.max_connections); },
       "most open connections (HTTP and WebSocket); more are answered 503 (1000)"},
      {"max-subscribers-per-twin", Kind::kInt, 1, 1e6, false,
       [](ServerConfig& c, const std::string&, double v) {
         c.max_subscribers_per_twin = static_cast<int64_t>(v);
       },
       [](const ServerConfig& c) { return std::to_string(c.max_subscribers_per_twin); },
       "most stream subscriptions of one twin; more are answered 429 (256)"},
      {"max-sim-load", Kind::kNumber, 0, kBig, false,
       [](ServerConfig& c, const std::string&, double v) { c.max_sim_load = v; },
       [](const ServerConfig& c) {
         return c.max_sim_load > 0 ? Num(c.max_sim_load)
                                   : "0 (auto: " + Num(EffectiveSimLoadLimit(c)) + ")";
       },
       "most simulated load in RK4 ticks/s: the sum over twins of time_scale x control_hz x the "
       "measured cost of a tick of the twin's integrator in RK4 ticks; more is 429 "
       "(0 = auto: 250000 per --sim-threads)"},
      {"forecast-cpu-budget-s", Kind::kNumber, 0, 3600, true,
       [](ServerConfig& c, const std::string&, double v) { c.forecast_cpu_budget_s = v; },
       [](const ServerConfig& c) { return Num(c.forecast_cpu_budget_s); },
       "most CPU seconds one forecast may be estimated to take (422 beyond); a run past twice "
       "it is stopped (10)"},
      {"max-forecast-cpu-s", Kind::kNumber, 0, 86400, true,
       [](ServerConfig& c, const std::string&, double v) { c.max_forecast_cpu_s = v; },
       [](const ServerConfig& c) { return Num(c.max_forecast_cpu_s); },
       "most estimated CPU seconds of all forecasts in flight, answers not yet written "
       "included; more is 429 (20)"},
      {"job-threads", Kind::kInt, 1, 256, false,
       [](ServerConfig& c, const std::string&, double v) { c.job_threads = static_cast<int>(v); },
       [](const ServerConfig& c) { return std::to_string(c.job_threads); },
       "threads of their own for polar jobs, under SCHED_IDLE: below the forecasts and the "
       "real-time twins (1)"},
      {"max-jobs", Kind::kInt, 1, 1000, false,
       [](ServerConfig& c, const std::string&, double v) { c.max_jobs = static_cast<int64_t>(v); },
       [](const ServerConfig& c) { return std::to_string(c.max_jobs); },
       "most polar jobs queued or running; more are answered 429 (4)"},
      {"max-job-cpu-s", Kind::kNumber, 0, 86400, true,
       [](ServerConfig& c, const std::string&, double v) { c.max_job_cpu_s = v; },
       [](const ServerConfig& c) { return Num(c.max_job_cpu_s); },
       "most CPU seconds one polar job may be estimated to take (422 beyond) (600)"},
      {"stall-timeout-s", Kind::kNumber, 0, 3600, true,
       [](ServerConfig& c, const std::string&, double v) { c.stall_timeout_s = v; },
       [](const ServerConfig& c) { return Num(c.stall_timeout_s); },
       "a WebSocket client that has not kept up for this long is closed with 1008 (10)"},
      {"request-timeout-s", Kind::kNumber, 0, 3600, true,
       [](ServerConfig& c, const std::string&, double v) { c.request_timeout_s = v; },
       [](const ServerConfig& c) { return Num(c.request_timeout_s); },
       "seconds for a request's head and body to arrive once started (10)"},
      {"idle-timeout-s", Kind::kNumber, 0, 3600, true,
       [](ServerConfig& c, const std::string&, double v) { c.idle_timeout_s = v; },
       [](const ServerConfig& c) { return Num(c.idle_timeout_s); },
       "seconds an idle keep-alive HTTP connection is kept (30)"},
      {"max-answer-bytes", Kind::kInt, 65536, kBig, false,
       [](ServerConfig& c, const std::string&, double v) {
         c.max_answer_bytes = static_cast<int64_t>(v);
       },
       [](const ServerConfig& c) { return std::to_string(c.max_answer_bytes); },
       "most bytes of HTTP answers queued and not yet written to their clients, over all "
       "connections; an answer beyond it is 503 with Retry-After (268435456 = 256 MiB)"},
      {"history-s", Kind::kNumber, 0, 86400, false,
       [](ServerConfig& c, const std::string&, double v) { c.history_s = v; },
       [](const ServerConfig& c) { return Num(c.history_s); },
       "simulated seconds of telemetry kept per twin (300; 0 = none: no replay, every resume gets "
       "a gap)"},
      {"drain-delay-s", Kind::kNumber, 0, 3600, false,
       [](ServerConfig& c, const std::string&, double v) { c.drain_delay_s = v; },
       [](const ServerConfig& c) { return Num(c.drain_delay_s); },
       "seconds to keep serving after SIGTERM with /readyz at 503 (0)"},
      {"shutdown-timeout-s", Kind::kNumber, 0, 3600, true,
       [](ServerConfig& c, const std::string&, double v) { c.shutdown_timeout_s = v; },
       [](const ServerConfig& c) { return Num(c.shutdown_timeout_s); },
       "most seconds from SIGTERM to exit (8)"},
      {"nmea-port", Kind::kInt, 0, 65535, false,
       [](ServerConfig& c, const std::string&, double v) { c.nmea_port = static_cast<int>(v); },
       [](const ServerConfig& c) {
         return c.nmea_port == 0 ? std::string("0 (off)") : std::to_string(c.nmea_port);
       },
       "TCP port streaming --nmea-twin's NMEA 0183 sentences to every client (0 = off; 10110 "
       "is the convention)"},
      {"nmea-host", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.nmea_host = s; },
       [](const ServerConfig& c) {
         return c.nmea_host.empty() ? std::string("(127.0.0.1 with keys, else --host)")
                                    : c.nmea_host;
       },
       "address --nmea-port binds (default: 127.0.0.1 when --api-key is set, since raw TCP "
       "carries no key; else --host)"},
      {"nmea-twin", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.nmea_twin = s; },
       [](const ServerConfig& c) {
         return c.nmea_twin.empty() ? std::string("(--signalk-self, else demo)") : c.nmea_twin;
       },
       "id of the twin --nmea-port streams (default: --signalk-self, else the demo twin)"},
      {"nmea-hz", Kind::kNumber, 0.1, 50, false,
       [](ServerConfig& c, const std::string&, double v) { c.nmea_hz = v; },
       [](const ServerConfig& c) { return Num(c.nmea_hz); },
       "sentence sets per second on --nmea-port, at most the twin's telemetry_hz (10)"},
      {"nmea-max-clients", Kind::kInt, 1, 1e6, false,
       [](ServerConfig& c, const std::string&, double v) {
         c.nmea_max_clients = static_cast<int64_t>(v);
       },
       [](const ServerConfig& c) { return std::to_string(c.nmea_max_clients); },
       "most clients of --nmea-port at once; one more is closed at once (64)"},
      {"log-level", Kind::kLogLevel, 0, 0, false,
       [](ServerConfig& c, const std::string&, double v) {
         c.log_level = static_cast<LogLevel>(static_cast<int>(v));
       },
       [](const ServerConfig& c) { return std::string(ToString(c.log_level)); },
       "debug | info | warn | error (info)"},
      {"log-format", Kind::kLogFormat, 0, 0, false,
       [](ServerConfig& c, const std::string&, double v) {
         c.log_format = static_cast<LogFormat>(static_cast<int>(v));
       },
       [](const ServerConfig& c) { return std::string(ToString(c.log_format)); },
       "text | json (text)"},
      {"probe", Kind::kString, 0, 0, false,
       [](ServerConfig& c, const std::string& s, double) { c.probe_url = s; },
       [](const ServerConfig& c) { return c.probe_url; },
       "fetch URL, exit 0 if it answers 2xx, else 1 (health checks)", false, false},
      {"version", Kind::kBool, 0, 0, false,
       [](ServerConfig& c, const std::string&, double v) { c.show_version = v != 0; },
       [](const ServerConfig& c) { return std::string(c.show_version ? "true" : "false"); },
       "print the version and exit", false, false},
      {"help", Kind::kBool, 0, 0, false,
       [](ServerConfig& c, const std::string&, double v) { c.show_help = v != 0; },
       [](const ServerConfig& c) { return std::string(c.show_help ? "true" : "false"); },
       "print this help and exit", false, false},
  };
  return flags;
}

std::string EnvName(std::string_view flag) {
  std::string n = "SHIPTWIN_";
  for (char ch : flag)
    n += ch == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  return n;
}

// Parses `text` for `flag`; returns an error message naming `source` or "".
std::string Apply(const Flag& flag, const std::string& text, const std::string& source,
                  ServerConfig& config) {
  switch (flag.kind) {
    case Kind::kString:
      flag.set(config, text, 0);
      return {};
    case Kind::kBool: {
      if (text == "1" || text == "true") {
        flag.set(config, text, 1);
      } else if (text == "0" || text == "false" || text.empty()) {
        flag.set(config, text, 0);
      } else {
        return source + ": expected 1 or 0, got '" + text + "'";
      }
      return {};
    }
    case Kind::kLogLevel: {
      static constexpr std::string_view kNames[] = {"debug", "info", "warn", "error"};
      for (int i = 0; i < 4; ++i) {
        if (text == kNames[i]) {
          flag.set(config, text, i);
          return {};
        }
      }
      return source + ": expected one of debug, info, warn, error, got '" + text + "'";
    }
    case Kind::kLogFormat: {
      if (text == "text") {
        flag.set(config, text, static_cast<double>(LogFormat::kText));
      } else if (text == "json") {
        flag.set(config, text, static_cast<double>(LogFormat::kJson));
      } else {
        return source + ": expected text or json, got '" + text + "'";
      }
      return {};
    }
    case Kind::kInt:
    case Kind::kNumber: {
      double v = 0;
      const char* b = text.data();
      const char* e = b + text.size();
      bool parsed = false;
      if (flag.kind == Kind::kInt) {
        long long i = 0;
        auto [p, ec] = std::from_chars(b, e, i);
        parsed = ec == std::errc() && p == e && !text.empty();
        v = static_cast<double>(i);
      } else {
        auto [p, ec] = std::from_chars(b, e, v);
        parsed = ec == std::errc() && p == e && !text.empty() && std::isfinite(v);
      }
      const std::string what = flag.kind == Kind::kInt ? "an integer" : "a number";
      const std::string range =
          std::string(flag.min_exclusive ? "(" : "[") + Num(flag.min) + ", " + Num(flag.max) + "]";
      if (!parsed) return source + ": expected " + what + " in " + range + ", got '" + text + "'";
      if (v < flag.min || (flag.min_exclusive && v == flag.min) || v > flag.max) {
        return source + ": " + text + " is outside " + range;
      }
      flag.set(config, text, v);
      return {};
    }
  }
  return {};
}

// A key: 16 to 256 visible ASCII characters (no spaces: it travels in a header and a query).
std::string CheckKey(std::string_view flag, const std::string& key) {
  if (key.empty()) return {};
  if (key.size() < 16 || key.size() > 256) {
    return std::string(flag) + ": a key has 16 to 256 characters (got " +
           std::to_string(key.size()) + ")";
  }
  for (char c : key) {
    if (c < 0x21 || c > 0x7e) {
      return std::string(flag) + ": a key is visible ASCII without spaces";
    }
  }
  return {};
}

// `*` or scheme://host[:port] with scheme http or https and nothing after the authority.
std::string CheckOrigins(std::string_view flag, const std::string& list) {
  for (const std::string& origin : SplitList(list)) {
    if (origin == "*") continue;
    const size_t sep = origin.find("://");
    const std::string scheme = sep == std::string::npos ? "" : origin.substr(0, sep);
    const std::string authority = sep == std::string::npos ? "" : origin.substr(sep + 3);
    bool ok = (scheme == "http" || scheme == "https") && !authority.empty();
    for (char c : authority) {
      if (c == '/' || c == '?' || c == '#' || c == '@' || c < 0x21 || c > 0x7e) ok = false;
    }
    if (!ok) {
      return std::string(flag) + ": '" + origin +
             "' is not an origin (scheme://host[:port], e.g. https://ops.example.org, or *)";
    }
  }
  return {};
}

std::string CheckHosts(std::string_view flag, const std::string& list) {
  for (const std::string& host : SplitList(list)) {
    if (host == "*") continue;
    if (!AllowedHostEntry(host)) {
      return std::string(flag) + ": '" + host +
             "' is not a host name or IP address without a port (e.g. twins.example.org, "
             "10.0.0.5, [fd00::5], or *)";
    }
  }
  return {};
}

std::string CheckAddresses(std::string_view flag, const std::string& list) {
  for (const std::string& address : SplitList(list)) {
    unsigned char buf[sizeof(in6_addr)];
    if (inet_pton(AF_INET, address.c_str(), buf) != 1 &&
        inet_pton(AF_INET6, address.c_str(), buf) != 1) {
      return std::string(flag) + ": '" + address + "' is not an IP address";
    }
  }
  return {};
}

std::string CheckCrossFlagRules(const ServerConfig& c) {
  for (const std::string& err :
       {CheckKey("--api-key", c.api_key), CheckKey("--read-key", c.read_key),
        CheckOrigins("--allowed-origins", c.allowed_origins),
        CheckOrigins("--cors-origins", c.cors_origins),
        CheckHosts("--allowed-hosts", c.allowed_hosts),
        CheckAddresses("--trusted-proxy", c.trusted_proxy)}) {
    if (!err.empty()) return err;
  }
  if (!c.nmea_twin.empty() && !api::IsValidTwinId(c.nmea_twin)) {
    return "--nmea-twin: '" + c.nmea_twin + "' is not a twin id (^[a-z0-9][a-z0-9-]{0,35}$)";
  }
  if (!c.read_key.empty() && c.api_key.empty()) {
    return "--read-key needs --api-key (a read key alone would close reads but leave writes open)";
  }
  if (!c.read_key.empty() && c.read_key == c.api_key) {
    return "--read-key must differ from --api-key";
  }
  return {};
}

}  // namespace

std::string_view ToString(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug:
      return "debug";
    case LogLevel::kInfo:
      return "info";
    case LogLevel::kWarn:
      return "warn";
    case LogLevel::kError:
      return "error";
  }
  return "info";
}

std::string_view ToString(LogFormat format) { return format == LogFormat::kJson ? "json" : "text"; }

ConfigOutcome ParseServerConfig(const std::vector<std::string>& args, const EnvLookup& env,
                                int hardware_cores) {
  ServerConfig config;
  bool sim_threads_given = false;
  // Environment first, then the command line overrides it.
  for (const Flag& flag : Flags()) {
    if (!flag.in_env || !env) continue;
    const std::string name = EnvName(flag.name);
    if (auto value = env(name)) {
      if (std::string err = Apply(flag, *value, name, config); !err.empty()) {
        return ConfigError{err};
      }
      if (flag.name == "sim-threads") sim_threads_given = true;
    }
  }
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg.rfind("--", 0) != 0)
      return ConfigError{"unexpected argument '" + arg + "' (see --help)"};
    std::string name = arg.substr(2);
    std::optional<std::string> value;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name.resize(eq);
    }
    const Flag* flag = nullptr;
    for (const Flag& f : Flags()) {
      if (f.name == name) flag = &f;
    }
    if (!flag) return ConfigError{"unknown flag --" + name + " (see --help)"};
    if (flag->kind == Kind::kBool) {
      if (!value) value = "1";
    } else if (!value) {
      if (i + 1 >= args.size()) return ConfigError{"--" + name + " needs a value"};
      value = args[++i];
    }
    if (std::string err = Apply(*flag, *value, "--" + name, config); !err.empty()) {
      return ConfigError{err};
    }
    if (name == "sim-threads") sim_threads_given = true;
  }
  if (!sim_threads_given) config.sim_threads = hardware_cores > 0 ? hardware_cores : 1;
  if (std::string err = CheckCrossFlagRules(config); !err.empty()) return ConfigError{err};
  return config;
}

std::string EffectiveConfigText(const ServerConfig& config) {
  std::string out;
  for (const Flag& flag : Flags()) {
    if (!flag.in_env) continue;
    std::string name(flag.name);
    out += "  --" + name + std::string(name.size() < 20 ? 20 - name.size() : 1, ' ') +
           flag.show(config) + "\n";
  }
  return out;
}

std::string UsageText() {
  std::string out =
      "usage: shiptwin-server [--flag value | --flag=value]...\n"
      "Hosts live digital twins behind the REST + WebSocket API. Every flag is also read from\n"
      "SHIPTWIN_<NAME> (dashes -> underscores, booleans 1/0); flag > environment > default.\n\n";
  for (const Flag& flag : Flags()) {
    std::string name(flag.name);
    out += "  --" + name + std::string(name.size() < 22 ? 22 - name.size() : 1, ' ') +
           std::string(flag.help) + "\n";
  }
  return out;
}

double EffectiveSimLoadLimit(const ServerConfig& config) {
  if (config.max_sim_load > 0) return config.max_sim_load;
  return kAutoSimLoadPerThread * std::max(1, config.sim_threads);
}

std::vector<std::string> SplitList(std::string_view text) {
  std::vector<std::string> out;
  while (!text.empty()) {
    const size_t comma = text.find(',');
    std::string_view item = text.substr(0, comma);
    text = comma == std::string_view::npos ? std::string_view{} : text.substr(comma + 1);
    while (!item.empty() && std::isspace(static_cast<unsigned char>(item.front()))) {
      item.remove_prefix(1);
    }
    while (!item.empty() && std::isspace(static_cast<unsigned char>(item.back()))) {
      item.remove_suffix(1);
    }
    if (!item.empty()) out.emplace_back(item);
  }
  return out;
}

}  // namespace shiptwin::server
