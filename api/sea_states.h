// GET /api/v1/sea-states: the sea-state presets of core/waves.h (docs/model.md §5.2), i.e. what a
// configuration's `sea.sea_state` stands for, so that clients (the dashboard) read them instead
// of keeping a copy.
#pragma once

#include <nlohmann/json.hpp>

namespace shiptwin::api {

// {"items": [{"sea_state", "hs_m", "t1_s"}, ...]}: every preset, 0 (calm, no waves) to
// core::kMaxSeaState, in order; hs_m and t1_s are the values the wave model uses for it.
nlohmann::json SeaStatesJson();

}  // namespace shiptwin::api
