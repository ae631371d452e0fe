#include "server/fault_injection.h"

#include <limits>
#include <mutex>
#include <stdexcept>
#include <unordered_map>

#include "core/closed_loop.h"
#include "core/types.h"

namespace shiptwin::server::faults {

namespace {

struct Armed {
  FaultKind kind;
  uint64_t at_tick;
};

std::mutex& Mutex() {
  static std::mutex m;
  return m;
}
std::unordered_map<std::string, Armed>& Faults() {
  static std::unordered_map<std::string, Armed> f;
  return f;
}
int fired = 0;

}  // namespace

void InjectFault(const std::string& twin_id, FaultKind kind, uint64_t at_tick) {
  std::lock_guard<std::mutex> lock(Mutex());
  Faults()[twin_id] = {kind, at_tick};
}

void ClearFaults() {
  std::lock_guard<std::mutex> lock(Mutex());
  Faults().clear();
  fired = 0;
}

int FaultsFired() {
  std::lock_guard<std::mutex> lock(Mutex());
  return fired;
}

void BeforeTick(TwinEntry& entry) {
  FaultKind kind;
  {
    std::lock_guard<std::mutex> lock(Mutex());
    auto it = Faults().find(entry.identity.id);
    if (it == Faults().end() || entry.twin.state().tick < it->second.at_tick) return;
    kind = it->second.kind;
    Faults().erase(it);
    ++fired;
  }
  if (kind == FaultKind::kThrow) throw std::runtime_error("injected exception");
  core::TwinState state = entry.twin.state();
  if (kind == FaultKind::kDiverge) {
    state.x[core::kPlant + core::kP] = 1e300;
  } else {
    state.x[core::kPlant + core::kPhi] = std::numeric_limits<double>::quiet_NaN();
  }
  entry.twin = core::Twin::FromState(entry.twin.config(), state);
}

}  // namespace shiptwin::server::faults
