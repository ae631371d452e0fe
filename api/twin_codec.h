// Twin configuration codec (docs/api.md "Twin view", `config`): strict parsing of the wire
// form (degrees, nested objects, every field optional) into core::TwinConfig (SI), and the
// effective configuration back to JSON. Validation is driven by config_schema.h's table:
// unknown keys 422, wrong JSON type 400, out of range 422, and the cross-field rules
// (hs_m / t1_s both or neither, telemetry_hz divides control_hz and <= control_hz,
// |phi| < 60 deg, the other source's fields: `sensors` and `feed_from` only on a measured twin,
// `vessel` only on a simulated one, 422 at the member). Every problem names its JSON pointer.
// Never throws. The effective configuration holds the fields of the twin's source only.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/problem.h"
#include "core/twin_config.h"

namespace shiptwin::api {

inline constexpr uint64_t kMaxSeed = (uint64_t{1} << 53) - 1;
inline constexpr size_t kMaxNameLength = 64;  // code points

// Who a twin is: what the server keeps of a request beside the engine, which holds the live
// configuration (a hosted twin keeps only this, not a second TwinConfig).
struct TwinIdentity {
  std::string id;    // "" until the server makes one (see ResolveDefaults)
  std::string name;  // "" until resolved; defaults to the id
  bool id_given = false;
  bool name_given = false;
  bool seed_given = false;  // false: the server draws one (ResolveDefaults) and echoes it back
};

// A request for a twin: its identity and the configuration asked for.
struct TwinSpec : TwinIdentity {
  core::TwinConfig config;
};

struct ParseOptions {
  bool allow_id = true;  // false: an `id` member is a 422 (e.g. POST takes it from X-Twin-Id)
  // Keys other than the configuration's that the caller reads itself (scenario files:
  // duration_s, output_interval_s, events); they are not reported as unknown.
  std::vector<std::string> extra_keys;
};

Result<TwinSpec> ParseTwinSpec(const nlohmann::json& body, const ParseOptions& options = {});

// A measured twin's feed_from must name another twin: the server calls this once the id is
// known (the path's, X-Twin-Id or the one it made); ParseTwinSpec checks a body's own id.
// Whether the named twin exists is the server's to check.
std::optional<Problem> CheckFeedNotSelf(const TwinSpec& spec);

// Fills what the server makes: the id (when none was given), the name (= id when none was
// given) and the seed (when none was given).
void ResolveDefaults(TwinSpec& spec, const std::string& made_id, uint64_t drawn_seed);

// The effective configuration: every field, seed included, degrees on the wire. Parses back to
// the same TwinSpec (id, name, config).
nlohmann::json TwinConfigJson(const TwinSpec& spec);
// The configuration's one writer (the documents above are parsed from its text).
void AppendTwinConfigJson(std::string& out, const TwinSpec& spec);
// Same for a configuration without identity (no id / name members).
nlohmann::json ConfigJson(const core::TwinConfig& config);
// Sub-objects, as they appear in TwinConfigJson (also used for event details).
nlohmann::json SeaJson(const core::SeaConfig& sea);
nlohmann::json ControllerJson(const core::ControllerConfig& controller);

// True when both describe the same twin (id, name and every wire field): PUT's 200-vs-409 test.
// ignore_seed: compare everything but the seed (a PUT that gave none matches any seed).
bool SameConfiguration(const TwinSpec& a, const TwinSpec& b, bool ignore_seed = false);

// The table pointers the codec binds to core::TwinConfig (a test checks they are exactly the
// leaf rows of TwinConfigFields()).
std::vector<std::string_view> TwinConfigBindingPointers();

// ^[a-z0-9][a-z0-9-]{0,35}$
bool IsValidTwinId(std::string_view id);

}  // namespace shiptwin::api
