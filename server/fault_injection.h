// Test-only fault injection (docs/api.md, faults): a hook the scheduler calls before every tick of
// every twin, compiled in only when SHIPTWIN_FAULT_INJECTION is defined — a compile definition set
// on test targets (tests/unit/server/CMakeLists.txt). The shipped server binary contains none of
// it, and no HTTP route reaches it.
//
// An armed fault fires once, on the first tick of twin `id` whose tick count is >= at_tick:
//   kDiverge  the plant's roll rate is set to 1e300 rad/s, as a numerically diverging model would
//             do; the engine's own finiteness checks (core/twin.cpp) must catch what follows;
//   kNan      the plant state becomes NaN (the controller output check catches it);
//   kThrow    the tick throws std::runtime_error (the scheduler must contain it).
#pragma once

#ifndef SHIPTWIN_FAULT_INJECTION
#error "server/fault_injection.h is for test binaries built with SHIPTWIN_FAULT_INJECTION"
#endif

#include <cstdint>
#include <string>

#include "server/twin_entry.h"

namespace shiptwin::server::faults {

enum class FaultKind { kDiverge, kNan, kThrow };

void InjectFault(const std::string& twin_id, FaultKind kind, uint64_t at_tick);
void ClearFaults();
// How many armed faults have fired.
int FaultsFired();

// Called by Shard::StepTwin before each Step() (shard lock held).
void BeforeTick(TwinEntry& entry);

}  // namespace shiptwin::server::faults
