#include "server/server.h"

#include <chrono>
#include <cstdlib>
#include <future>
#include <iostream>
#include <memory>
#include <thread>
#include <vector>

#include <pthread.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/thread_pool.hpp>

#include "api/twin_codec.h"
#include "api/version.h"
#include "server/history_ring.h"
#include "server/http_policy.h"
#include "server/jobs.h"
#include "server/listener.h"
#include "server/logging.h"
#include "server/nmea_tcp.h"
#include "server/prometheus.h"
#include "server/router.h"
#include "server/scheduler.h"
#include "server/server_state.h"
#include "server/snapshotter.h"
#include "server/static_files.h"
#include "server/thread_name.h"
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

// Forecasts run below the real-time twins: a pool thread takes nice 19 before its first job
// (Linux applies setpriority to one thread id), so under contention the simulation workers get
// the cores first.
void LowerThisThreadsPriority() {
  thread_local bool lowered = false;
  if (lowered) return;
  lowered = true;
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 19);
}

std::string VersionText() {
  const nlohmann::json v = api::VersionJson();
  return v.value("version", std::string("?"));
}

// Raises the soft limit of open files towards what --max-connections needs (Debian's default
// soft limit is 1024), never above the hard limit.
void RaiseOpenFileLimit(const ServerConfig& config, Logger& log) {
  rlimit lim{};
  if (getrlimit(RLIMIT_NOFILE, &lim) != 0) return;
  const rlim_t want = static_cast<rlim_t>(config.max_connections) + 256;
  if (lim.rlim_cur >= want) return;
  const rlim_t before = lim.rlim_cur;
  lim.rlim_cur = lim.rlim_max == RLIM_INFINITY ? want : std::min(want, lim.rlim_max);
  if (setrlimit(RLIMIT_NOFILE, &lim) != 0 || lim.rlim_cur < want) {
    log.Warn("open-file limit below what --max-connections needs",
             {{"soft_limit", static_cast<int64_t>(lim.rlim_cur)},
              {"max_connections", config.max_connections}});
  } else {
    log.Debug("open-file limit raised",
              {{"from", static_cast<int64_t>(before)}, {"to", static_cast<int64_t>(lim.rlim_cur)}});
  }
}

}  // namespace

int RunServer(const ServerConfig& config, std::ostream& out) {
  // SIGINT and SIGTERM are taken by a thread of their own (below) with sigwait, never by a
  // handler on the io_context: whatever an I/O or simulation thread is doing, a stop request is
  // seen. Blocked here, before any thread starts, so every thread inherits the mask.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  Logger log(config.log_level, config.log_format, std::cerr);
  ServerMetrics metrics;
  // Pre-faulted history chunks for the rings (server/history_ring.h), declared before the
  // scheduler so that it outlives the workers; none without history.
  HistoryChunkPool history_pool(config.history_s > 0 ? kHistoryPoolChunks : 0);
  HistoryChunkPool::Install(&history_pool);
  history_pool.Start();
  Scheduler scheduler(config.sim_threads, metrics);
  scheduler.costs().Calibrate();  // admission weights for this machine (a few ms)
  RegistryOptions options;
  options.max_twins = config.max_twins;
  options.history_s = config.history_s;
  options.max_sim_load = EffectiveSimLoadLimit(config);
  options.max_subscribers_per_twin = config.max_subscribers_per_twin;
  TwinRegistry registry(scheduler, metrics, options);
  StaticFiles static_files(config.static_dir);
  std::atomic<bool> ready{false};
  std::atomic<bool> draining{false};
  std::atomic<bool> started{false};
  std::atomic<bool> shutdown_requested{false};
  const std::string version = VersionText();
  JobManager jobs(
      JobOptions{config.job_threads, static_cast<size_t>(config.max_jobs), config.max_job_cpu_s},
      metrics);
  // A job's progress goes to its twin's subscribers (not the event log), as control messages.
  jobs.SetPublisher([&registry](const std::string& twin, const std::string& message) {
    auto text = std::make_shared<const std::string>(message);
    registry.WithTwin(twin, [&](TwinEntry& e, Shard&) {
      for (Subscription& sub : e.subscribers) sub.sink->PushControl(text);
    });
  });
  Router router(RouterContext{registry, metrics, static_files, ready, config.history_s,
                              std::max<int64_t>(2, 2 * config.sim_threads), version,
                              config.forecast_cpu_budget_s, config.max_forecast_cpu_s, &draining,
                              config.signalk_self,
                              config.nmea_port > 0 ? NmeaTcpHost(config) : std::string(),
                              config.nmea_port, NmeaTcpTwin(config), config.nmea_hz, &jobs});
  SecurityPolicy security(config);
  RateLimiter rate_limiter(config.rate_limit_rps);
  const std::vector<std::string> trusted_proxies = SplitList(config.trusted_proxy);

  out << "shiptwin-server " << version << "\neffective configuration:\n"
      << EffectiveConfigText(config);
  out.flush();
  RaiseOpenFileLimit(config, log);

  std::unique_ptr<Snapshotter> snapshotter;
  if (!config.state_dir.empty()) {
    snapshotter = std::make_unique<Snapshotter>(registry, metrics, log, config.state_dir,
                                                config.snapshot_interval_s);
    if (std::string err = snapshotter->Open(); !err.empty()) {
      log.Error("cannot use --state-dir", {{"detail", err}});
      std::cerr << "shiptwin-server: " << err << "\n";
      return 1;
    }
  }

  // Declared before the io_context: handlers still queued when it is destroyed (a shutdown
  // that timed out) own sessions whose destructors use these.
  net::thread_pool blocking_pool(static_cast<size_t>(std::max(1, config.sim_threads / 2 + 1)));
  ConnectionTracker connections;
  ServerState state{config,
                    log,
                    metrics,
                    registry,
                    router,
                    [&blocking_pool](std::function<void()> job) {
                      net::post(blocking_pool, [job = std::move(job)] {
                        LowerThisThreadsPriority();
                        job();
                      });
                    },
                    connections,
                    ready,
                    draining,
                    security,
                    rate_limiter,
                    trusted_proxies,
                    started};

  net::io_context ioc(config.io_threads);
  auto listener = std::make_shared<Listener>(ioc, state);
  if (std::string err = listener->Open(config.host, config.port); !err.empty()) {
    log.Error("cannot listen", {{"detail", err}});
    std::cerr << "shiptwin-server: " << err << "\n";
    return 1;
  }

  std::shared_ptr<NmeaTcpServer> nmea_tcp;
  if (config.nmea_port > 0) {
    nmea_tcp = std::make_shared<NmeaTcpServer>(ioc, state);
    if (std::string err = nmea_tcp->Open(NmeaTcpHost(config), config.nmea_port); !err.empty()) {
      log.Error("cannot listen for NMEA", {{"detail", err}});
      std::cerr << "shiptwin-server: " << err << "\n";
      return 1;
    }
  }

  listener->Start();
  out << "listening http://" << listener->host() << ":" << listener->port() << std::endl;
  if (nmea_tcp) {
    nmea_tcp->Start();
    out << "listening nmea tcp://" << nmea_tcp->host() << ":" << nmea_tcp->port() << std::endl;
    log.Info("listening for NMEA 0183", {{"host", nmea_tcp->host()},
                                         {"port", nmea_tcp->port()},
                                         {"twin", NmeaTcpTwin(config)},
                                         {"hz", config.nmea_hz}});
  }
  log.Info("listening", {{"host", listener->host()},
                         {"port", listener->port()},
                         {"sim_threads", config.sim_threads},
                         {"io_threads", config.io_threads},
                         {"keys", security.keys_required() ? "required" : "off"}});

  // Start-up off the I/O threads: restore the snapshot (the API answers 503 and /readyz 503
  // meanwhile), then start the simulation workers with every restored twin on a fresh schedule
  // (so the restore does not compete with twins already ticking, and none starts behind), the
  // demo twin on a first start, then the periodic snapshots and readiness. The workers are
  // joined after this thread (below), so Start() and Stop() never race.
  std::thread startup([&] {
    NameThisThread("startup");
    bool first_start = true;
    if (snapshotter) {
      const RestoreReport report = snapshotter->RestoreAll();
      first_start = !report.file_found;
      registry.ReanchorAll();
    }
    scheduler.Start();
    if (!config.no_demo && first_start) CreateDemoTwin(registry, log);
    if (snapshotter) snapshotter->Start();
    started.store(true);
    if (!shutdown_requested.load()) ready.store(true);
    if (shutdown_requested.load()) ready.store(false);
  });

  // Shutdown: readiness off at once, drain delay, stop accepting, close connections, the final
  // snapshot, all within --shutdown-timeout-s. The drain delay is cut so that closing and the
  // final snapshot still fit.
  auto snapshot_reserve_s = [&] {
    if (!snapshotter) return 0.0;
    const double last = metrics.snapshot_last_duration_s.load();
    return std::clamp(2 * last + 0.5, 0.5, config.shutdown_timeout_s / 2);
  };
  auto work = net::make_work_guard(ioc);
  net::steady_timer drain_timer(ioc);
  net::steady_timer poll_timer(ioc);
  const auto shutdown_started = std::make_shared<std::chrono::steady_clock::time_point>();
  double close_deadline_s = config.shutdown_timeout_s;
  std::function<void()> poll_closed;
  poll_closed = [&] {
    const bool all_closed = connections.size() == 0;
    const bool timed_out = std::chrono::steady_clock::now() - *shutdown_started >
                           std::chrono::duration<double>(close_deadline_s);
    if (all_closed || timed_out) {
      if (!all_closed) {
        log.Warn("shutdown timeout: closing remaining connections",
                 {{"open", static_cast<int64_t>(connections.size())}});
      }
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
  auto on_stop_signal = [&](int signo) {
    shutdown_requested.store(true);
    ready.store(false);
    const double reserve = snapshot_reserve_s();
    close_deadline_s = std::max(0.1, config.shutdown_timeout_s - reserve);
    const double drain_s =
        std::max(0.0, std::min(config.drain_delay_s, close_deadline_s - kCloseBudgetS));
    if (drain_s < config.drain_delay_s) {
      log.Warn("--drain-delay-s shortened to fit --shutdown-timeout-s",
               {{"drain_delay_s", drain_s}});
    }
    log.Info("shutdown requested", {{"signal", signo}, {"drain_delay_s", drain_s}});
    drain_timer.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(drain_s)));
    drain_timer.async_wait([&](boost::system::error_code) {
      draining.store(true);
      listener->Stop();
      if (nmea_tcp) nmea_tcp->Stop();
      connections.ShutdownAll();
      poll_closed();
    });
  };

  // The signal thread. The first SIGINT/SIGTERM starts the graceful shutdown on the io_context
  // and a watchdog: if the process has not finished by --shutdown-timeout-s after the signal
  // (the graceful path plans to finish inside it), or a second signal comes, it logs an error
  // and exits at once with status 1 (the final snapshot may be missing; the previous periodic
  // one is on disk).
  std::atomic<bool> exiting{false};
  std::thread signal_thread([&] {
    NameThisThread("signals");
    bool requested = false;
    std::chrono::steady_clock::time_point deadline{};
    while (!exiting.load()) {
      timespec wait{0, 50'000'000};
      const int signo = sigtimedwait(&stop_signals, nullptr, &wait);
      const auto now = std::chrono::steady_clock::now();
      if (signo > 0 && !requested) {
        requested = true;
        *shutdown_started = now;
        deadline = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                             std::chrono::duration<double>(config.shutdown_timeout_s));
        net::post(ioc, [&on_stop_signal, signo] { on_stop_signal(signo); });
        continue;
      }
      if (signo > 0 || (requested && now >= deadline && !exiting.load())) {
        log.Error(signo > 0 ? "second stop signal: exiting now"
                            : "shutdown did not finish within --shutdown-timeout-s: exiting now",
                  {{"shutdown_timeout_s", config.shutdown_timeout_s}});
        std::cout.flush();
        std::cerr.flush();
        std::_Exit(1);
      }
    }
  });

  std::vector<std::thread> io_threads;
  for (int i = 1; i < config.io_threads; ++i) {
    io_threads.emplace_back([&ioc, i] {
      NameThisThread("io-" + std::to_string(i));
      ioc.run();
    });
  }
  ioc.run();
  for (auto& t : io_threads) t.join();
  startup.join();

  // Forecasts still running cannot answer anyone now; do not let them hold the exit past the
  // shutdown timeout. The twins stop first, so the final snapshot is their last state.
  jobs.Stop();
  blocking_pool.stop();
  scheduler.Stop();
  // A final snapshot that fails is an error exit: the twins' last state is not on disk.
  const int exit_status = !snapshotter || snapshotter->Final() ? 0 : kExitFinalSnapshotFailed;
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
    std::_Exit(exit_status);
  }
  joiner.join();
  exiting.store(true);
  signal_thread.join();
  log.Info("stopped",
           {{"twins", static_cast<int64_t>(registry.size())}, {"exit_status", exit_status}});
  return exit_status;
}

}  // namespace shiptwin::server
