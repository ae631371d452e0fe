// The job manager (server/jobs.h) without sockets, its threads at normal priority (ctest runs
// other tests beside these): many small jobs on several threads each end
// done with exactly their cells (the threads share a job's cells), the answer equals the cells
// computed directly, progress messages go to the publisher in order and end with the status,
// --max-jobs and --max-job-cpu-s refuse, cancel and forget, and the finished jobs kept are
// bounded.
#include "server/jobs.h"

#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace shiptwin::server {
namespace {

using nlohmann::json;

api::PolarRequest Request(const core::Twin& twin, const char* text) {
  auto r = api::ParsePolarBody(json::parse(text), twin.config());
  EXPECT_TRUE(r.ok()) << text;
  return *r;
}

json WaitDone(JobManager& jobs, const std::string& id) {
  for (int i = 0; i < 6000; ++i) {
    const std::optional<std::string> text = jobs.View(id);
    if (!text) {
      ADD_FAILURE() << "job " << id << " is gone";
      return {};
    }
    const json v = json::parse(*text);
    if (v["status"] != "queued" && v["status"] != "running") return v;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ADD_FAILURE() << "job " << id << " did not finish";
  return {};
}

core::Twin Ss5() {
  core::TwinConfig cfg;
  cfg.seed = 12;
  cfg.sea.sea_state = 5;
  return core::Twin(cfg);
}

TEST(Jobs, ManySmallJobsOnManyThreadsEachGetTheirCells) {
  ServerMetrics metrics;
  // Declared before the manager so that they outlive its threads: the last jobs' final
  // progress message may still be published after WaitDone saw them done.
  std::mutex mutex;
  std::map<std::string, std::vector<json>> messages;
  JobManager jobs(JobOptions{4, 64, 600, false}, metrics);
  jobs.SetPublisher([&](const std::string& twin, const std::string& text) {
    std::lock_guard lock(mutex);
    const json m = json::parse(text);
    EXPECT_EQ(m["twin"], twin);
    messages[m["job"]].push_back(m);
  });
  const core::Twin twin = Ss5();
  std::vector<std::string> ids;
  for (int i = 0; i < 16; ++i) {
    const char* body = i % 2 ? R"({"headings_deg": [0], "speeds_mps": [7], "horizon_s": 1,
        "seeds": 1, "criteria": {"roll_rms_deg": 4}})"
                             : R"({"headings_deg": [0, 90, 180], "speeds_mps": [5], "horizon_s": 1,
        "seeds": 1, "criteria": {"roll_rms_deg": 4}})";
    auto s = jobs.SubmitPolar("t" + std::to_string(i), twin, Request(twin, body), 1);
    ASSERT_TRUE(s.ok());
    ids.push_back(s->id);
  }
  for (size_t i = 0; i < ids.size(); ++i) {
    const json v = WaitDone(jobs, ids[i]);
    ASSERT_EQ(v["status"], "done") << v.dump();
    const size_t cells = i % 2 ? 1 : 3;
    EXPECT_EQ(v["result"]["cells"].size(), cells);
    EXPECT_EQ(v["progress"]["cells_done"], cells);
  }
  // The answer is the cells computed directly from the same state.
  const api::PolarRequest one = Request(twin, R"({"headings_deg": [0, 90, 180], "speeds_mps": [5],
      "horizon_s": 1, "seeds": 1, "criteria": {"roll_rms_deg": 4}})");
  std::vector<api::PolarCellResult> cells(3);
  for (size_t c = 0; c < 3; ++c) cells[c].runs.push_back(api::RunPolarRealisation(twin, one, c, 1));
  std::string direct;
  api::AppendPolarResultJson(direct, one, api::OriginOf(twin), twin, cells);
  EXPECT_EQ(WaitDone(jobs, ids[0])["result"], json::parse(direct));
  {
    // Not held past here: the publisher takes it on the job threads.
    std::lock_guard lock(mutex);
    for (const std::string& id : ids) {
      const std::vector<json>& m = messages[id];
      ASSERT_GE(m.size(), 2u) << id;
      EXPECT_EQ(m.front()["status"], "running");
      EXPECT_EQ(m.back()["status"], "done");
      EXPECT_EQ(m.back()["progress"]["cells_done"], m.back()["progress"]["cells_total"]);
    }
  }
  EXPECT_EQ(metrics.jobs_total.load(), 16u);
  EXPECT_EQ(metrics.jobs_active.load(), 0);
  EXPECT_EQ(metrics.job_cells_total.load(), 8u * 1 + 8u * 3);
  // Only the last kKeepFinished finished jobs stay readable.
  static_assert(JobManager::kKeepFinished == 16);
  const api::PolarRequest tiny = Request(twin, R"({"headings_deg": [0], "speeds_mps": [7],
      "horizon_s": 1, "seeds": 1, "criteria": {"roll_rms_deg": 4}})");
  for (int i = 0; i < 2; ++i) {
    auto s = jobs.SubmitPolar("x", twin, tiny, 1);
    ASSERT_TRUE(s.ok());
    ids.push_back(s->id);
    WaitDone(jobs, s->id);
  }
  EXPECT_FALSE(jobs.View(ids[0]));
  EXPECT_FALSE(jobs.View(ids[1]));
  EXPECT_TRUE(jobs.View(ids[2]));
  EXPECT_TRUE(jobs.View(ids.back()));
  EXPECT_EQ(json::parse(jobs.List())["items"].size(), JobManager::kKeepFinished);
}

TEST(Jobs, LimitsCancelAndForget) {
  ServerMetrics metrics;
  JobManager jobs(JobOptions{1, 2, 100, false}, metrics);
  const core::Twin twin = Ss5();
  const api::PolarRequest big = Request(twin, R"({"heading_step_deg": 90, "speeds_mps": [5, 7],
      "horizon_s": 3600, "seeds": 8, "criteria": {"roll_rms_deg": 4}})");
  auto over = jobs.SubmitPolar("t", twin, big, 101);
  ASSERT_FALSE(over.ok());
  EXPECT_EQ(over.problem().status, 422);
  auto a = jobs.SubmitPolar("t", twin, big, 50);
  auto b = jobs.SubmitPolar("t", twin, big, 50);
  ASSERT_TRUE(a.ok() && b.ok());
  auto c = jobs.SubmitPolar("t", twin, big, 50);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.problem().status, 429);
  // b waits behind a (one thread, the oldest job's cells first).
  EXPECT_EQ(json::parse(*jobs.View(b->id))["status"], "queued");
  auto [outcome, view] = jobs.Cancel(a->id);
  EXPECT_EQ(outcome, JobManager::CancelOutcome::kCancelled);
  EXPECT_EQ(json::parse(view)["status"], "cancelled");
  EXPECT_EQ(jobs.Cancel(a->id).first, JobManager::CancelOutcome::kForgotten);
  EXPECT_EQ(jobs.Cancel(a->id).first, JobManager::CancelOutcome::kUnknown);
  EXPECT_EQ(jobs.Cancel(b->id).first, JobManager::CancelOutcome::kCancelled);
  EXPECT_EQ(metrics.jobs_active.load(), 0);
  auto d = jobs.SubmitPolar("t", twin, big, 50);  // room again
  EXPECT_TRUE(d.ok());
  jobs.Stop();  // a running job is dropped, the threads join
}

}  // namespace
}  // namespace shiptwin::server
