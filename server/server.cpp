#include "server/server.h"

#include <chrono>
#include <cstdlib>
#include <future>
#include <iostream>
#include <memory>
#include <thread>
#include <vector>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/thread_pool.hpp>

#include "api/twin_codec.h"
#include "api/version.h"
#include "server/listener.h"
#include "server/logging.h"
#include "server/prometheus.h"
#include "server/router.h"
#include "server/scheduler.h"
#include "server/server_state.h"
#include "server/static_files.h"
#include "server/twin_registry.h"

namespace shiptwin::server {

namespace net = boost::asio;

namespace {

constexpr double kCloseBudgetS = 1.0;  // of the shutdown timeout, kept for closing connections

// The demo twin a first-time user sees move: sea state 5, 135 deg, VSC.
void CreateDemoTwin(TwinRegistry& registry, Logger& log) {
  const nlohmann::json body = {{"id", "demo"},
                               {"name", "demo: sea state 5, 135 deg, VSC"},
                               {"sea", {{"sea_state", 5}, {"encounter_angle_deg", 135}}},
                               {"controller", {{"mode", "vsc"}}}};
  auto spec = api::ParseTwinSpec(body);
  if (!spec) {
    log.Error("demo twin configuration rejected", {{"detail", spec.problem().detail}});
    return;
  }
  auto created = registry.Create(std::move(*spec), TwinRegistry::CreateMode::kPost);
  if (!created) {
    log.Error("demo twin not created", {{"detail", created.problem().detail}});
    return;
  }
  log.Info("demo twin created", {{"twin", created->id}});
}

std::string VersionText() {
  const nlohmann::json v = api::VersionJson();
  return v.value("version", std::string("?"));
}

}  // namespace

int RunServer(const ServerConfig& config, std::ostream& out) {
  Logger log(config.log_level, config.log_format, std::cerr);
  ServerMetrics metrics;
  Scheduler scheduler(config.sim_threads, metrics);
  TwinRegistry registry(scheduler, metrics, {config.max_twins, config.history_s});
  StaticFiles static_files(config.static_dir);
  std::atomic<bool> ready{false};
  std::atomic<bool> draining{false};
  const std::string version = VersionText();
  Router router(RouterContext{registry, metrics, static_files, ready, config.history_s,
                              std::max<int64_t>(2, 2 * config.sim_threads), version});

  out << "shiptwin-server " << version << "\neffective configuration:\n"
      << EffectiveConfigText(config);
  out.flush();
  for (const std::string& flag : NotYetEnforcedFlags(config)) {
    log.Warn("flag accepted but not enforced by this build (reliability issue)", {{"flag", flag}});
  }

  net::io_context ioc(config.io_threads);
  net::thread_pool blocking_pool(static_cast<size_t>(std::max(1, config.sim_threads / 2 + 1)));
  ConnectionTracker connections;
  ServerState state{
      config,
      log,
      metrics,
      registry,
      router,
      [&blocking_pool](std::function<void()> job) { net::post(blocking_pool, std::move(job)); },
      connections,
      ready,
      draining};

  auto listener = std::make_shared<Listener>(ioc, state);
  if (std::string err = listener->Open(config.host, config.port); !err.empty()) {
    log.Error("cannot listen", {{"detail", err}});
    std::cerr << "shiptwin-server: " << err << "\n";
    return 1;
  }

  scheduler.Start();
  if (!config.no_demo) CreateDemoTwin(registry, log);
  listener->Start();
  ready.store(true);
  out << "listening http://" << listener->host() << ":" << listener->port() << std::endl;
  log.Info("listening", {{"host", listener->host()},
                         {"port", listener->port()},
                         {"sim_threads", config.sim_threads},
                         {"io_threads", config.io_threads}});

  // Shutdown: readiness off at once, drain delay, stop accepting, close connections, bounded.
  // The drain delay is cut so that closing still fits in --shutdown-timeout-s.
  const double drain_s =
      std::max(0.0, std::min(config.drain_delay_s, config.shutdown_timeout_s - kCloseBudgetS));
  if (drain_s < config.drain_delay_s) {
    log.Warn("--drain-delay-s shortened to fit --shutdown-timeout-s", {{"drain_delay_s", drain_s}});
  }
  auto work = net::make_work_guard(ioc);
  net::signal_set signals(ioc, SIGINT, SIGTERM);
  net::steady_timer drain_timer(ioc);
  net::steady_timer deadline_timer(ioc);
  net::steady_timer poll_timer(ioc);
  const auto shutdown_started = std::make_shared<std::chrono::steady_clock::time_point>();
  std::function<void()> poll_closed;
  poll_closed = [&] {
    const bool all_closed = connections.size() == 0;
    const bool timed_out = std::chrono::steady_clock::now() - *shutdown_started >
                           std::chrono::duration<double>(config.shutdown_timeout_s);
    if (all_closed || timed_out) {
      if (!all_closed) {
        log.Warn("shutdown timeout: closing remaining connections",
                 {{"open", static_cast<int64_t>(connections.size())}});
      }
      signals.cancel();
      drain_timer.cancel();
      work.reset();
      ioc.stop();
      return;
    }
    poll_timer.expires_after(std::chrono::milliseconds(20));
    poll_timer.async_wait([&](boost::system::error_code ec) {
      if (!ec) poll_closed();
    });
  };
  signals.async_wait([&](boost::system::error_code ec, int signo) {
    if (ec) return;
    *shutdown_started = std::chrono::steady_clock::now();
    ready.store(false);
    log.Info("shutdown requested", {{"signal", signo}, {"drain_delay_s", config.drain_delay_s}});
    drain_timer.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(drain_s)));
    drain_timer.async_wait([&](boost::system::error_code) {
      draining.store(true);
      listener->Stop();
      connections.ShutdownAll();
      poll_closed();
    });
  });

  std::vector<std::thread> io_threads;
  for (int i = 1; i < config.io_threads; ++i) io_threads.emplace_back([&ioc] { ioc.run(); });
  ioc.run();
  for (auto& t : io_threads) t.join();

  // Forecasts still running cannot answer anyone now; do not let them hold the exit past the
  // shutdown timeout.
  blocking_pool.stop();
  std::promise<void> joined;
  std::future<void> pool_done = joined.get_future();
  std::thread joiner([&] {
    blocking_pool.join();
    joined.set_value();
  });
  const double elapsed =
      *shutdown_started == std::chrono::steady_clock::time_point{}
          ? 0.0
          : std::chrono::duration<double>(std::chrono::steady_clock::now() - *shutdown_started)
                .count();
  const double left = std::max(0.2, config.shutdown_timeout_s - elapsed);
  if (pool_done.wait_for(std::chrono::duration<double>(left)) != std::future_status::ready) {
    log.Warn("exiting with forecasts still running (shutdown timeout)");
    std::cout.flush();
    std::_Exit(0);
  }
  joiner.join();
  scheduler.Stop();
  log.Info("stopped", {{"twins", static_cast<int64_t>(registry.size())}});
  return 0;
}

}  // namespace shiptwin::server
