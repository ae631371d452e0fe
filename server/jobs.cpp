#include "server/jobs.h"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <utility>

#include "api/json_text.h"
#include "server/thread_name.h"

namespace shiptwin::server {

namespace {

constexpr std::string_view kStatusNames[] = {"queued", "running", "done", "failed", "cancelled"};

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Job threads take only the CPU nothing else wants: SCHED_IDLE (Linux), or nice 19 where the
// policy is refused.
void LowerToIdle() {
  sched_param param{};
  param.sched_priority = 0;
  if (pthread_setschedparam(pthread_self(), SCHED_IDLE, &param) != 0) {
    setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 19);
  }
}

}  // namespace

struct JobManager::Job {
  std::string id, twin;
  api::PolarRequest request;
  api::PolarOrigin origin;
  core::Twin start;
  Status status = Status::kQueued;
  size_t next_cell = 0, cells_done = 0;
  double simulated_s = 0;
  std::vector<api::PolarCellResult> results;
  std::atomic<bool> cancel{false};
  int64_t started_ns = 0, finished_ns = 0, last_publish_ns = 0;
  std::string result;  // JSON, once done
  std::string error;   // failed

  Job(core::Twin twin_start) : start(std::move(twin_start)) {}
  bool active() const { return status == Status::kQueued || status == Status::kRunning; }
};

JobManager::JobManager(JobOptions options, ServerMetrics& metrics)
    : options_(options), metrics_(metrics) {
  for (int i = 0; i < std::max(1, options_.threads); ++i) {
    threads_.emplace_back([this, i] {
      NameThisThread("job-" + std::to_string(i));
      if (options_.idle_priority) LowerToIdle();
      Work();
    });
  }
}

JobManager::~JobManager() { Stop(); }

void JobManager::SetPublisher(Publisher publish) {
  std::lock_guard lock(mutex_);
  publish_ = std::move(publish);
}

void JobManager::Stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    for (auto& job : jobs_) job->cancel = true;
  }
  work_.notify_all();
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

api::Result<JobManager::Submitted> JobManager::SubmitPolar(const std::string& twin,
                                                           core::Twin start,
                                                           api::PolarRequest request,
                                                           double cpu_estimate_s) {
  if (cpu_estimate_s > options_.max_job_cpu_s) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "this polar would take about %.0f s of CPU, more than a job may use "
                  "(--max-job-cpu-s %.0f): fewer cells, seeds or a shorter horizon_s",
                  cpu_estimate_s, options_.max_job_cpu_s);
    return api::MakeProblem(422, buf, {{"/horizon_s", "over the job CPU budget"}});
  }
  std::unique_lock lock(mutex_);
  const size_t active = static_cast<size_t>(
      std::count_if(jobs_.begin(), jobs_.end(), [](const auto& j) { return j->active(); }));
  if (active >= options_.max_jobs) {
    return api::MakeProblem(429, "too many jobs queued or running (--max-jobs " +
                                     std::to_string(options_.max_jobs) + "); retry later");
  }
  auto job = std::make_shared<Job>(std::move(start));
  static constexpr char kAlphabet[] = "abcdefghijklmnopqrstuvwxyz0123456789";
  do {
    job->id = "j-";
    for (int i = 0; i < 12; ++i) job->id += kAlphabet[ids_() % 36];
  } while (
      std::any_of(jobs_.begin(), jobs_.end(), [&](const auto& j) { return j->id == job->id; }));
  job->twin = twin;
  job->origin = api::OriginOf(job->start);
  job->request = std::move(request);
  job->results.resize(job->request.cells());
  jobs_.push_back(job);
  metrics_.jobs_total.fetch_add(1);
  metrics_.jobs_active.fetch_add(1);
  TrimFinishedLocked();
  Submitted out{job->id, ViewLocked(*job, false)};
  lock.unlock();
  work_.notify_all();
  return out;
}

std::optional<std::string> JobManager::View(const std::string& id) const {
  std::lock_guard lock(mutex_);
  for (const auto& job : jobs_) {
    if (job->id == id) return ViewLocked(*job, true);
  }
  return std::nullopt;
}

std::string JobManager::List() const {
  std::lock_guard lock(mutex_);
  std::string out = "{\"items\":[";
  bool first = true;
  for (auto it = jobs_.rbegin(); it != jobs_.rend(); ++it) {
    if (!first) out += ',';
    first = false;
    out += ViewLocked(**it, false);
  }
  out += "]}";
  return out;
}

std::pair<JobManager::CancelOutcome, std::string> JobManager::Cancel(const std::string& id) {
  std::unique_lock lock(mutex_);
  const auto it =
      std::find_if(jobs_.begin(), jobs_.end(), [&](const auto& j) { return j->id == id; });
  if (it == jobs_.end()) return {CancelOutcome::kUnknown, {}};
  std::shared_ptr<Job> job = *it;
  if (!job->active()) {
    jobs_.erase(it);
    return {CancelOutcome::kForgotten, {}};
  }
  job->cancel = true;
  FinishLocked(*job, Status::kCancelled, {});
  std::string view = ViewLocked(*job, false);
  Publish(*job, lock);
  return {CancelOutcome::kCancelled, std::move(view)};
}

void JobManager::FinishLocked(Job& job, Status status, std::string error) {
  job.status = status;
  job.error = std::move(error);
  job.finished_ns = NowNs();
  job.results = {};  // a done job keeps its answer as JSON
  metrics_.jobs_active.fetch_sub(1);
  TrimFinishedLocked();
}

void JobManager::TrimFinishedLocked() {
  size_t finished = 0;
  for (auto it = jobs_.rbegin(); it != jobs_.rend(); ++it) finished += (*it)->active() ? 0 : 1;
  for (auto it = jobs_.begin(); it != jobs_.end() && finished > kKeepFinished;) {
    if ((*it)->active()) {
      ++it;
      continue;
    }
    it = jobs_.erase(it);
    --finished;
  }
}

std::string JobManager::ViewLocked(const Job& job, bool with_result) const {
  std::string out = "{\"id\":";
  api::AppendJsonString(out, job.id);
  out += ",\"kind\":\"polar\",\"twin\":";
  api::AppendJsonString(out, job.twin);
  out += ",\"status\":\"";
  out += kStatusNames[static_cast<size_t>(job.status)];
  out += "\",\"from_t_s\":";
  api::AppendJsonNumber(out, job.origin.from_t_s);
  out += ",\"from_seq\":";
  api::AppendJsonInteger(out, job.origin.from_seq);
  out += ",\"request\":" + api::PolarRequestJson(job.request).dump();
  const size_t total = job.request.cells();
  out += ",\"progress\":{\"cells_done\":";
  api::AppendJsonInteger(out, job.cells_done);
  out += ",\"cells_total\":";
  api::AppendJsonInteger(out, total);
  out += ",\"simulated_s\":";
  api::AppendJsonNumber(out, job.simulated_s);
  out += ",\"eta_s\":";
  if (job.status == Status::kDone) {
    out += "0";
  } else if (job.status == Status::kRunning && job.cells_done > 0) {
    const double elapsed = static_cast<double>(NowNs() - job.started_ns) * 1e-9;
    api::AppendJsonNumber(out, elapsed * static_cast<double>(total - job.cells_done) /
                                   static_cast<double>(job.cells_done));
  } else {
    out += "null";
  }
  out += '}';
  if (job.status != Status::kQueued && job.started_ns > 0) {
    const int64_t end = job.finished_ns > 0 ? job.finished_ns : NowNs();
    out += ",\"elapsed_s\":";
    api::AppendJsonNumber(out, static_cast<double>(end - job.started_ns) * 1e-9);
  }
  if (job.status == Status::kFailed) {
    out += ",\"error\":";
    api::AppendJsonString(out, job.error);
  }
  if (with_result && job.status == Status::kDone) out += ",\"result\":" + job.result;
  out += '}';
  return out;
}

std::string JobManager::MessageLocked(const Job& job) const {
  std::string out = "{\"type\":\"job\",\"twin\":";
  api::AppendJsonString(out, job.twin);
  out += ",\"job\":";
  api::AppendJsonString(out, job.id);
  out += ",\"kind\":\"polar\",\"status\":\"";
  out += kStatusNames[static_cast<size_t>(job.status)];
  out += "\",\"progress\":{\"cells_done\":";
  api::AppendJsonInteger(out, job.cells_done);
  out += ",\"cells_total\":";
  api::AppendJsonInteger(out, job.request.cells());
  out += ",\"simulated_s\":";
  api::AppendJsonNumber(out, job.simulated_s);
  out += "}}";
  return out;
}

void JobManager::Publish(const Job& job, std::unique_lock<std::mutex>& lock) {
  if (!publish_) return;
  std::string message = MessageLocked(job);
  Publisher publish = publish_;
  const std::string twin = job.twin;
  lock.unlock();
  publish(twin, message);
  lock.lock();
}

void JobManager::Work() {
  std::unique_lock lock(mutex_);
  while (true) {
    std::shared_ptr<Job> job;
    work_.wait(lock, [&] {
      if (stopping_) return true;
      for (const auto& j : jobs_) {
        if (j->active() && j->next_cell < j->request.cells()) {
          job = j;
          return true;
        }
      }
      return false;
    });
    if (stopping_) return;
    // The cell is taken before the lock is let go (Publish does): another thread may take the
    // next one meanwhile.
    const size_t cell = job->next_cell++;
    if (job->status == Status::kQueued) {
      job->status = Status::kRunning;
      job->started_ns = NowNs();
      job->last_publish_ns = job->started_ns;
      Publish(*job, lock);
      if (!job->active()) continue;  // cancelled meanwhile
    }
    lock.unlock();
    api::PolarCellResult result;
    std::string error;
    bool stopped = false;
    try {
      auto keep_going = [&] { return !job->cancel.load(std::memory_order_relaxed); };
      for (int k = 1; k <= job->request.seeds && !stopped; ++k) {
        result.runs.push_back(api::RunPolarRealisation(job->start, job->request, cell,
                                                       static_cast<uint64_t>(k), keep_going));
        stopped = result.runs.back().stopped;
      }
    } catch (const std::exception& e) {
      error = e.what();
    }
    double simulated = 0;
    for (const api::PolarRun& r : result.runs) simulated += r.simulated_s;
    lock.lock();
    if (job->status != Status::kRunning || stopped) continue;  // cancelled meanwhile
    if (!error.empty()) {
      FinishLocked(*job, Status::kFailed, "cell " + std::to_string(cell) + ": " + error);
      Publish(*job, lock);
      continue;
    }
    job->results[cell] = std::move(result);
    ++job->cells_done;
    job->simulated_s += simulated;
    metrics_.job_cells_total.fetch_add(1);
    metrics_.job_simulated_ms_total.fetch_add(static_cast<uint64_t>(simulated * 1e3));
    if (job->cells_done == job->request.cells()) {
      std::string out;
      api::AppendPolarResultJson(out, job->request, job->origin, job->start, job->results);
      job->result = std::move(out);
      FinishLocked(*job, Status::kDone, {});
      Publish(*job, lock);
    } else if (const int64_t now = NowNs();
               static_cast<double>(now - job->last_publish_ns) * 1e-9 >= kProgressPeriodS) {
      job->last_publish_ns = now;
      Publish(*job, lock);
    }
  }
}

}  // namespace shiptwin::server
