// GET /twins/{id}'s view of a hosted twin as a document (the oracle of the router and stream
// tests): the api view (tests/unit/api/view_oracle.h) plus the server's measured timing.
#pragma once

#include <nlohmann/json.hpp>

#include "server/twin_entry.h"
#include "tests/unit/api/view_oracle.h"

namespace shiptwin::test_oracle {

inline nlohmann::json TwinView(const server::TwinEntry& e, bool include_state) {
  nlohmann::json v = TwinViewJson(e.identity, e.twin, include_state);
  v["real_time_factor"] = e.Runnable() ? e.real_time_factor : 0.0;
  v["tick_lateness_max_s"] = e.tick_lateness_max_s;
  return v;
}

}  // namespace shiptwin::test_oracle
