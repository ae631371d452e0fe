// server/config: flags, SHIPTWIN_* environment, precedence flag > env > default, validation
// messages naming the flag, and redaction of secrets in the printed configuration.
#include "server/config.h"

#include <map>

#include <gtest/gtest.h>

namespace shiptwin::server {
namespace {

EnvLookup Env(std::map<std::string, std::string> vars) {
  return [vars](const std::string& name) -> std::optional<std::string> {
    auto it = vars.find(name);
    if (it == vars.end()) return std::nullopt;
    return it->second;
  };
}

ServerConfig Ok(const std::vector<std::string>& args, std::map<std::string, std::string> env = {},
                int cores = 4) {
  ConfigOutcome out = ParseServerConfig(args, Env(std::move(env)), cores);
  if (auto* e = std::get_if<ConfigError>(&out)) ADD_FAILURE() << e->message;
  return std::get<ServerConfig>(out);
}

std::string Err(const std::vector<std::string>& args, std::map<std::string, std::string> env = {}) {
  ConfigOutcome out = ParseServerConfig(args, Env(std::move(env)), 4);
  if (!std::holds_alternative<ConfigError>(out)) {
    ADD_FAILURE() << "expected an error";
    return {};
  }
  return std::get<ConfigError>(out).message;
}

TEST(ServerConfig, DefaultsFollowTheContract) {
  const ServerConfig c = Ok({}, {}, 6);
  EXPECT_EQ(c.host, "127.0.0.1");
  EXPECT_EQ(c.port, 8080);
  EXPECT_EQ(c.static_dir, "web_static");
  EXPECT_EQ(c.sim_threads, 6);  // hardware cores
  EXPECT_EQ(c.io_threads, 1);
  EXPECT_EQ(c.max_twins, 10000);
  EXPECT_FALSE(c.no_demo);
  EXPECT_EQ(c.signalk_self, "");
  EXPECT_TRUE(c.state_dir.empty());
  EXPECT_EQ(c.snapshot_interval_s, 10);
  EXPECT_EQ(c.rate_limit_rps, 0);
  EXPECT_EQ(c.history_s, 300);
  EXPECT_EQ(c.drain_delay_s, 0);
  EXPECT_EQ(c.shutdown_timeout_s, 8);
  EXPECT_EQ(c.log_level, LogLevel::kInfo);
  EXPECT_EQ(c.log_format, LogFormat::kText);
}

TEST(ServerConfig, EveryContractFlagParses) {
  const ServerConfig c = Ok({"--host",
                             "0.0.0.0",
                             "--port=0",
                             "--static-dir",
                             "/srv/web",
                             "--sim-threads",
                             "3",
                             "--io-threads",
                             "2",
                             "--max-twins",
                             "7",
                             "--no-demo",
                             "--signalk-self",
                             "bridge-1",
                             "--state-dir",
                             "./state",
                             "--snapshot-interval-s",
                             "2.5",
                             "--api-key",
                             "k1-0123456789abcdef",
                             "--read-key",
                             "k2-0123456789abcdef",
                             "--allowed-origins",
                             "http://a",
                             "--cors-origins",
                             "http://b",
                             "--rate-limit-rps",
                             "5",
                             "--trusted-proxy",
                             "10.0.0.1",
                             "--history-s",
                             "60",
                             "--drain-delay-s",
                             "1.5",
                             "--shutdown-timeout-s",
                             "4",
                             "--log-level",
                             "debug",
                             "--log-format",
                             "json"});
  EXPECT_EQ(c.host, "0.0.0.0");
  EXPECT_EQ(c.port, 0);
  EXPECT_EQ(c.static_dir, "/srv/web");
  EXPECT_EQ(c.sim_threads, 3);
  EXPECT_EQ(c.io_threads, 2);
  EXPECT_EQ(c.max_twins, 7);
  EXPECT_TRUE(c.no_demo);
  EXPECT_EQ(c.signalk_self, "bridge-1");
  EXPECT_EQ(c.state_dir, "./state");
  EXPECT_EQ(c.snapshot_interval_s, 2.5);
  EXPECT_EQ(c.api_key, "k1-0123456789abcdef");
  EXPECT_EQ(c.read_key, "k2-0123456789abcdef");
  EXPECT_EQ(c.allowed_origins, "http://a");
  EXPECT_EQ(c.cors_origins, "http://b");
  EXPECT_EQ(c.rate_limit_rps, 5);
  EXPECT_EQ(c.trusted_proxy, "10.0.0.1");
  EXPECT_EQ(c.history_s, 60);
  EXPECT_EQ(c.drain_delay_s, 1.5);
  EXPECT_EQ(c.shutdown_timeout_s, 4);
  EXPECT_EQ(c.log_level, LogLevel::kDebug);
  EXPECT_EQ(c.log_format, LogFormat::kJson);
}

TEST(ServerConfig, FlagBeatsEnvironmentBeatsDefault) {
  const std::map<std::string, std::string> env = {{"SHIPTWIN_PORT", "9000"},
                                                  {"SHIPTWIN_HISTORY_S", "42"},
                                                  {"SHIPTWIN_NO_DEMO", "1"},
                                                  {"SHIPTWIN_LOG_FORMAT", "json"},
                                                  {"SHIPTWIN_SIM_THREADS", "5"}};
  const ServerConfig from_env = Ok({}, env);
  EXPECT_EQ(from_env.port, 9000);
  EXPECT_EQ(from_env.history_s, 42);
  EXPECT_TRUE(from_env.no_demo);
  EXPECT_EQ(from_env.log_format, LogFormat::kJson);
  EXPECT_EQ(from_env.sim_threads, 5);
  const ServerConfig flagged = Ok({"--port", "9100", "--sim-threads", "1"}, env);
  EXPECT_EQ(flagged.port, 9100);
  EXPECT_EQ(flagged.sim_threads, 1);
  EXPECT_EQ(flagged.history_s, 42);  // env still applies where no flag is given
  EXPECT_FALSE(Ok({}, {{"SHIPTWIN_NO_DEMO", "0"}}).no_demo);
  EXPECT_FALSE(Ok({"--no-demo=0"}, {{"SHIPTWIN_NO_DEMO", "1"}}).no_demo);
}

TEST(ServerConfig, ErrorsNameTheFlagOrVariable) {
  EXPECT_NE(Err({"--port", "70000"}).find("--port"), std::string::npos);
  EXPECT_NE(Err({"--port", "80x"}).find("--port"), std::string::npos);
  EXPECT_NE(Err({"--bogus"}).find("--bogus"), std::string::npos);
  EXPECT_NE(Err({"--host"}).find("needs a value"), std::string::npos);
  EXPECT_NE(Err({"--history-s", "-1"}).find("--history-s"), std::string::npos);
  EXPECT_NE(Err({"--shutdown-timeout-s", "-1"}).find("--shutdown-timeout-s"), std::string::npos);
  EXPECT_NE(Err({"--log-level", "loud"}).find("--log-level"), std::string::npos);
  EXPECT_NE(Err({"--sim-threads", "0"}).find("--sim-threads"), std::string::npos);
  EXPECT_NE(Err({}, {{"SHIPTWIN_NO_DEMO", "yes"}}).find("SHIPTWIN_NO_DEMO"), std::string::npos);
  EXPECT_NE(Err({}, {{"SHIPTWIN_PORT", "-1"}}).find("SHIPTWIN_PORT"), std::string::npos);
  EXPECT_NE(Err({"positional"}).find("positional"), std::string::npos);
}

TEST(ServerConfig, PrintedConfigurationRedactsKeys) {
  const ServerConfig c =
      Ok({"--api-key", "s3cret-key-0123456789", "--read-key", "r34d-key-0123456789"});
  const std::string text = EffectiveConfigText(c);
  EXPECT_EQ(text.find("s3cret-key"), std::string::npos);
  EXPECT_EQ(text.find("r34d-key"), std::string::npos);
  EXPECT_NE(text.find("--api-key"), std::string::npos);
  EXPECT_NE(text.find("redacted"), std::string::npos);
  for (std::string flag :
       {"--host", "--port", "--static-dir", "--sim-threads", "--io-threads", "--max-twins",
        "--no-demo", "--state-dir", "--snapshot-interval-s", "--allowed-origins", "--cors-origins",
        "--rate-limit-rps", "--trusted-proxy", "--history-s", "--drain-delay-s",
        "--shutdown-timeout-s", "--log-level", "--log-format"}) {
    EXPECT_NE(text.find(flag), std::string::npos) << flag;
  }
  EXPECT_EQ(EffectiveConfigText(Ok({})).find("redacted"), std::string::npos);
  EXPECT_NE(EffectiveConfigText(Ok({})).find("(not set)"), std::string::npos);
}

TEST(ServerConfig, CommandLineOnlyFlags) {
  EXPECT_EQ(Ok({"--probe", "http://127.0.0.1:1/livez"}).probe_url, "http://127.0.0.1:1/livez");
  EXPECT_TRUE(Ok({"--version"}).show_version);
  EXPECT_TRUE(Ok({"--help"}).show_help);
  // Not read from the environment: a stray SHIPTWIN_PROBE must not turn the server into a probe.
  EXPECT_TRUE(Ok({}, {{"SHIPTWIN_PROBE", "http://x"}}).probe_url.empty());
  EXPECT_NE(UsageText().find("--probe"), std::string::npos);
}

TEST(ServerConfig, ReliabilityFlagsAndTheirDefaults) {
  const ServerConfig d = Ok({}, {}, 2);
  EXPECT_EQ(d.max_connections, 1000);
  EXPECT_EQ(d.max_subscribers_per_twin, 256);
  EXPECT_EQ(d.max_sim_load, 0);
  EXPECT_EQ(EffectiveSimLoadLimit(d), 2 * kAutoSimLoadPerThread);  // auto: per sim thread
  EXPECT_EQ(d.stall_timeout_s, 10);
  EXPECT_EQ(d.request_timeout_s, 10);
  EXPECT_EQ(d.idle_timeout_s, 30);
  const ServerConfig c =
      Ok({"--max-connections", "5", "--max-subscribers-per-twin", "3", "--max-sim-load", "1234.5",
          "--stall-timeout-s", "2", "--request-timeout-s", "1.5", "--idle-timeout-s", "4"});
  EXPECT_EQ(c.max_connections, 5);
  EXPECT_EQ(c.max_subscribers_per_twin, 3);
  EXPECT_EQ(EffectiveSimLoadLimit(c), 1234.5);
  EXPECT_EQ(c.stall_timeout_s, 2);
  EXPECT_EQ(c.request_timeout_s, 1.5);
  EXPECT_EQ(c.idle_timeout_s, 4);
  EXPECT_NE(Err({"--max-connections", "0"}).find("--max-connections"), std::string::npos);
  EXPECT_NE(Err({"--stall-timeout-s", "0"}).find("--stall-timeout-s"), std::string::npos);
  EXPECT_NE(Err({"--request-timeout-s", "-1"}).find("--request-timeout-s"), std::string::npos);
  const std::string text = EffectiveConfigText(d);
  for (std::string flag : {"--max-connections", "--max-subscribers-per-twin", "--max-sim-load",
                           "--stall-timeout-s", "--request-timeout-s", "--idle-timeout-s"}) {
    EXPECT_NE(text.find(flag), std::string::npos) << flag;
    EXPECT_NE(UsageText().find(flag), std::string::npos) << flag;
  }
  EXPECT_NE(text.find("auto: 500000"), std::string::npos) << text;
}

TEST(ServerConfig, KeyOriginAndProxyRules) {
  // A read key alone would close reads and leave writes open.
  EXPECT_NE(Err({"--read-key", "0123456789abcdef"}).find("--read-key needs --api-key"),
            std::string::npos);
  EXPECT_NE(Err({"--api-key", "short"}).find("--api-key"), std::string::npos);
  EXPECT_NE(Err({"--api-key", "0123456789abcdef 0"}).find("--api-key"), std::string::npos);
  EXPECT_NE(Err({"--api-key", "0123456789abcdef", "--read-key", "0123456789abcdef"}).find("differ"),
            std::string::npos);
  EXPECT_NE(Err({}, {{"SHIPTWIN_API_KEY", "x"}}).find("--api-key"), std::string::npos);
  EXPECT_EQ(Ok({}, {{"SHIPTWIN_API_KEY", "0123456789abcdef"}}).api_key, "0123456789abcdef");
  EXPECT_NE(Err({"--allowed-origins", "localhost:8080"}).find("--allowed-origins"),
            std::string::npos);
  EXPECT_NE(Err({"--cors-origins", "https://a.example/path"}).find("--cors-origins"),
            std::string::npos);
  EXPECT_EQ(Ok({"--cors-origins", "https://a.example, http://b:81,*"}).cors_origins,
            "https://a.example, http://b:81,*");
  EXPECT_NE(Err({"--trusted-proxy", "proxy.local"}).find("--trusted-proxy"), std::string::npos);
  EXPECT_EQ(Ok({"--trusted-proxy", "10.0.0.1, ::1"}).trusted_proxy, "10.0.0.1, ::1");
  EXPECT_EQ(SplitList(" a, ,b ,"), (std::vector<std::string>{"a", "b"}));
}

TEST(ServerConfig, AllowedHostsAndAnswerBudget) {
  EXPECT_EQ(Ok({}).allowed_hosts, "");
  EXPECT_EQ(Ok({}).max_answer_bytes, int64_t{256} << 20);
  EXPECT_EQ(Ok({"--allowed-hosts", "twins.example.org, 10.0.0.5, ::1, [fd00::5], *"}).allowed_hosts,
            "twins.example.org, 10.0.0.5, ::1, [fd00::5], *");
  EXPECT_EQ(Ok({}, {{"SHIPTWIN_ALLOWED_HOSTS", "a.example"}}).allowed_hosts, "a.example");
  EXPECT_EQ(
      Ok({"--allowed-hosts=b.example"}, {{"SHIPTWIN_ALLOWED_HOSTS", "a.example"}}).allowed_hosts,
      "b.example");
  for (std::string bad : {"twins.example.org:443", "https://twins.example.org", "a b", "[::1",
                          "user@host", "host/path"}) {
    EXPECT_NE(Err({"--allowed-hosts", bad}).find("--allowed-hosts"), std::string::npos) << bad;
  }
  EXPECT_NE(Err({}, {{"SHIPTWIN_ALLOWED_HOSTS", "x:1"}}).find("--allowed-hosts"),
            std::string::npos);
  EXPECT_EQ(Ok({"--max-answer-bytes", "1048576"}).max_answer_bytes, 1048576);
  EXPECT_EQ(Ok({}, {{"SHIPTWIN_MAX_ANSWER_BYTES", "65536"}}).max_answer_bytes, 65536);
  EXPECT_NE(Err({"--max-answer-bytes", "100"}).find("--max-answer-bytes"), std::string::npos);
  EXPECT_NE(Err({"--max-answer-bytes", "1.5e6"}).find("--max-answer-bytes"), std::string::npos);
  const std::string text = EffectiveConfigText(Ok({}));
  for (std::string flag : {"--allowed-hosts", "--max-answer-bytes"}) {
    EXPECT_NE(text.find(flag), std::string::npos) << flag;
    EXPECT_NE(UsageText().find(flag), std::string::npos) << flag;
  }
}

}  // namespace
}  // namespace shiptwin::server
