#include "api/sea_states.h"

#include "core/waves.h"

namespace shiptwin::api {

nlohmann::json SeaStatesJson() {
  nlohmann::json items = nlohmann::json::array();
  for (int s = 0; s <= core::kMaxSeaState; ++s) {
    const core::SeaStatePreset p = core::SeaStatePresetFor(s);
    items.push_back({{"sea_state", s}, {"hs_m", p.hs_m}, {"t1_s", p.t1_s}});
  }
  return {{"items", std::move(items)}};
}

}  // namespace shiptwin::api
