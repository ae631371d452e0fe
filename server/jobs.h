// Background jobs (docs/api.md "Polar jobs"): a polar job's cells run on --job-threads threads of
// their own, beside the forecast pool, under SCHED_IDLE (below the nice-19 forecasts and far
// below the real-time twins: a job only gets CPU the twins leave). The threads share the cells
// of the oldest job first, so one job uses every thread. Bounded: at most --max-jobs queued or
// running (429 beyond), each under --max-job-cpu-s of estimated CPU (422 beyond); the last
// kKeepFinished finished jobs stay readable. Nothing is persisted: after a restart a job id is
// unknown (404).
//
// Progress goes to the twin's stream subscribers as {"type": "job", ...} messages (at most every
// kProgressPeriodS and at every status change), through the publisher the server sets; the
// twin's event log is not touched.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "api/polar.h"
#include "api/problem.h"
#include "core/twin.h"
#include "server/prometheus.h"

namespace shiptwin::server {

struct JobOptions {
  int threads = 1;
  size_t max_jobs = 4;
  double max_job_cpu_s = 600;
  // SCHED_IDLE (the server, always). Unit tests that share the machine with other tests keep
  // the threads at normal priority, where an idle-class thread could wait minutes for a core.
  bool idle_priority = true;
};

class JobManager {
 public:
  static constexpr size_t kKeepFinished = 16;
  static constexpr double kProgressPeriodS = 0.5;

  // `publish(twin_id, message)` sends a stream message to the twin's subscribers (it must not
  // block; it is called from a job thread).
  using Publisher = std::function<void(const std::string& twin, const std::string& message)>;

  JobManager(JobOptions options, ServerMetrics& metrics);
  ~JobManager();
  JobManager(const JobManager&) = delete;
  JobManager& operator=(const JobManager&) = delete;

  void SetPublisher(Publisher publish);
  // Cancels what runs and joins the threads (shutdown).
  void Stop();

  // Queues a polar job for `twin` from `start` (a simulated twin: a measured twin's estimate
  // forked). `cpu_estimate_s` is checked against --max-job-cpu-s. Returns the job's view.
  struct Submitted {
    std::string id;
    std::string view;  // JSON
  };
  api::Result<Submitted> SubmitPolar(const std::string& twin, core::Twin start,
                                     api::PolarRequest request, double cpu_estimate_s);

  // The job's view (with the result once done), or nullopt when unknown.
  std::optional<std::string> View(const std::string& id) const;
  // {"items": [views without results]}, newest first.
  std::string List() const;
  enum class CancelOutcome { kUnknown, kCancelled, kForgotten };
  // Cancels a queued or running job (its view, status cancelled), or forgets a finished one.
  std::pair<CancelOutcome, std::string> Cancel(const std::string& id);

  const JobOptions& options() const { return options_; }

 private:
  enum class Status { kQueued, kRunning, kDone, kFailed, kCancelled };
  struct Job;
  void Work();
  void FinishLocked(Job& job, Status status, std::string error);
  std::string ViewLocked(const Job& job, bool with_result) const;
  std::string MessageLocked(const Job& job) const;
  void Publish(const Job& job, std::unique_lock<std::mutex>& lock);
  void TrimFinishedLocked();

  const JobOptions options_;
  ServerMetrics& metrics_;
  mutable std::mutex mutex_;
  std::condition_variable work_;
  std::deque<std::shared_ptr<Job>> jobs_;  // oldest first
  Publisher publish_;
  std::mt19937_64 ids_{std::random_device{}()};
  std::atomic<bool> stopping_{false};
  std::vector<std::thread> threads_;
};

}  // namespace shiptwin::server
