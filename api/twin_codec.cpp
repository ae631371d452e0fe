#include "api/twin_codec.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <iterator>
#include <string>

#include "api/config_schema.h"
#include "api/json_text.h"

namespace shiptwin::api {

using nlohmann::json;

bool IsValidTwinId(std::string_view id) { return MatchesPattern(kTwinIdPattern, id); }

namespace {

// A leaf row and where its value lives: the identity (id, name) or a configuration leaf. In
// table order, which is also the depth-first order ValidateObject checks a document in.
struct Binding {
  const FieldSpec* row;
  const ConfigLeaf* leaf;  // null: /id or /name
  void set(TwinSpec& s, const json& v) const {
    if (leaf != nullptr) {
      leaf->Set(s.config, v);
      s.seed_given = s.seed_given || row->pointer == "/seed";
    } else if (row->pointer == "/id") {
      s.id = v.get<std::string>();
      s.id_given = true;
    } else {
      s.name = v.get<std::string>();
      s.name_given = true;
    }
  }
  json get(const TwinSpec& s) const {
    if (leaf != nullptr) return leaf->Get(s.config);
    if (row->pointer == "/id") return s.id.empty() ? json() : json(s.id);
    return s.name.empty() && s.id.empty() ? json() : json(s.name);
  }
  bool identity() const { return leaf == nullptr; }
};

const std::vector<Binding>& Bindings() {
  static const std::vector<Binding> bindings = [] {
    std::vector<Binding> out;
    for (const FieldSpec& row : TwinConfigFields()) {
      if (row.pointer == "/id" || row.pointer == "/name") out.push_back({&row, nullptr});
    }
    for (const ConfigLeaf& leaf : TwinConfigLeaves()) out.push_back({leaf.row, &leaf});
    return out;
  }();
  return bindings;
}

const Binding* FindBinding(std::string_view pointer) {
  for (const Binding& b : Bindings()) {
    if (b.row->pointer == pointer) return &b;
  }
  return nullptr;
}

// Does telemetry_hz divide control_hz (a whole number of ticks per frame)?
bool Divides(double telemetry_hz, double control_hz) {
  const double ratio = control_hz / telemetry_hz;
  const double whole = std::round(ratio);
  return whole >= 1 && std::abs(ratio - whole) <= 1e-9 * whole;
}

// The rules across fields, after the walk (`spec` holds the values that passed it):
// hs_m and t1_s both or neither (when `sea` is an object), and telemetry_hz <= control_hz and
// dividing it (only when both values present are valid). tel / ctl: the values, null = absent.
void CheckCrossFields(bool sea_object, bool hs, bool t1, const json* tel, const json* ctl,
                      const TwinSpec& spec, ProblemCollector& problems) {
  if (sea_object) {
    if (hs && !t1) problems.ValueError("/sea/t1_s", "required together with hs_m");
    if (t1 && !hs) problems.ValueError("/sea/hs_m", "required together with t1_s");
  }
  const bool tel_ok = tel == nullptr || (tel->is_number() && tel->get<double>() >= 1);
  const bool ctl_ok =
      ctl == nullptr || (ctl->is_number() && ctl->get<double>() >= 10 && ctl->get<double>() <= 100);
  if (tel_ok && ctl_ok && (tel != nullptr || ctl != nullptr)) {
    const double t = spec.config.telemetry_hz, c = spec.config.control_hz;
    const std::string at = tel != nullptr ? "/telemetry_hz" : "/control_hz";
    if (t > c) {
      problems.ValueError(at, "telemetry_hz must be at most control_hz");
    } else if (!Divides(t, c)) {
      problems.ValueError(at, "telemetry_hz must divide control_hz");
    }
  }
}

// The fields of the other source ("sensors" on a simulated twin, "vessel" on a measured one)
// and a feed from the twin itself; `spec` holds the values that passed the walk (an invalid
// `source` skips the source rules: it is reported already).
void CheckSourceFields(const json& body, bool source_valid, const TwinSpec& spec,
                       ProblemCollector& problems) {
  if (source_valid) {
    const core::TwinSource source = spec.config.source;
    for (const FieldSpec& row : TwinConfigFields()) {
      // The top-level members: a field of the other source is named where the body gives it.
      if (row.source_only.empty() || row.pointer.find('/', 1) != std::string_view::npos) continue;
      if (FieldAppliesTo(row, source)) continue;
      const std::string key(row.pointer.substr(1));
      if (!body.contains(key)) continue;
      problems.ValueError(std::string(row.pointer), "only on a " + std::string(row.source_only) +
                                                        " twin (this twin's source is " +
                                                        std::string(SourceWire(source)) + ")");
    }
  }
  if (!spec.config.feed_from.empty() && spec.config.feed_from == spec.id) {
    problems.ValueError("/feed_from", "must name another twin, not the twin itself");
  }
}

// Whether a binding is a field of this spec's twin (its source's, or every twin's).
bool Applies(const Binding& b, const TwinSpec& spec) {
  return FieldAppliesTo(*b.row, spec.config.source);
}

// The document's shape for the text writer: one node per object and member, children sorted
// as the document's std::map sorts its keys.
struct ConfigNode {
  std::string key;
  const Binding* binding = nullptr;  // members; null for objects
  bool identity = false;             // /id, /name
  std::vector<ConfigNode> children;
};
const ConfigNode& ConfigTree() {
  static const ConfigNode root = [] {
    ConfigNode top;
    for (const Binding& b : Bindings()) {
      ConfigNode* node = &top;
      std::vector<std::string> tokens;  // the pointers have no ~ escapes (a test parses them)
      for (std::string_view rest = b.row->pointer; !rest.empty();) {
        rest.remove_prefix(1);
        const size_t slash = rest.find('/');
        tokens.emplace_back(rest.substr(0, slash));
        rest = slash == std::string_view::npos ? std::string_view{} : rest.substr(slash);
      }
      for (const std::string& token : tokens) {
        auto it = std::find_if(node->children.begin(), node->children.end(),
                               [&](const ConfigNode& c) { return c.key == token; });
        if (it == node->children.end()) {
          node->children.push_back(ConfigNode{token, nullptr, false, {}});
          it = std::prev(node->children.end());
        }
        node = &*it;
      }
      node->binding = &b;
      node->identity = b.identity();
    }
    std::function<void(ConfigNode&)> sort = [&](ConfigNode& n) {
      std::sort(n.children.begin(), n.children.end(),
                [](const ConfigNode& a, const ConfigNode& b) { return a.key < b.key; });
      for (ConfigNode& c : n.children) sort(c);
    };
    sort(top);
    return top;
  }();
  return root;
}

// Writes the members of `node` that the document would have (no null members, no empty
// objects); returns how many.
size_t AppendConfigMembers(std::string& out, const ConfigNode& node, const TwinSpec& spec,
                           bool with_identity) {
  size_t written = 0;
  for (const ConfigNode& c : node.children) {
    if (c.identity && !with_identity) continue;
    const size_t mark = out.size();
    if (written > 0) out.push_back(',');
    AppendJsonKey(out, c.key);
    if (c.binding != nullptr) {
      if (!Applies(*c.binding, spec)) {
        out.resize(mark);
        continue;
      }
      const json value = c.binding->get(spec);
      if (value.is_null()) {
        out.resize(mark);
        continue;
      }
      AppendJsonValue(out, value);
    } else {
      out.push_back('{');
      if (AppendConfigMembers(out, c, spec, with_identity) == 0) {
        out.resize(mark);
        continue;
      }
      out.push_back('}');
    }
    ++written;
  }
  return written;
}

// The configuration's one writer; the documents are parsed from its text (cold paths only).
json ConfigDocument(const TwinSpec& spec, bool with_identity) {
  try {
    std::string text = "{";
    AppendConfigMembers(text, ConfigTree(), spec, with_identity);
    text.push_back('}');
    return json::parse(text);
  } catch (...) {
    return json::object();
  }
}

}  // namespace

void AppendTwinConfigJson(std::string& out, const TwinSpec& spec) {
  out.push_back('{');
  AppendConfigMembers(out, ConfigTree(), spec, true);
  out.push_back('}');
}

std::vector<std::string_view> TwinConfigBindingPointers() {
  std::vector<std::string_view> out;
  for (const Binding& b : Bindings()) out.push_back(b.row->pointer);
  return out;
}

Result<TwinSpec> ParseTwinSpec(const json& body, const ParseOptions& options) {
  try {
    ProblemCollector problems;
    TwinSpec spec;
    if (!body.is_object()) {
      problems.TypeError(
          "", "a twin configuration must be a JSON object, got " + std::string(body.type_name()));
      return problems.Build();
    }
    std::vector<std::string_view> extra(options.extra_keys.begin(), options.extra_keys.end());
    ValidateObject(
        TwinConfigFields(), "", body, "", problems,
        [&](const FieldSpec& row, const json& value, const std::string& at) {
          if (row.pointer == "/id" && !options.allow_id) {
            problems.ValueError(at, "not allowed here (give the id in the X-Twin-Id header)");
            return;
          }
          if (const Binding* b = FindBinding(row.pointer)) b->set(spec, value);
        },
        extra);
    bool hs = false, t1 = false;
    const auto sea = body.find("sea");
    const bool sea_object = sea != body.end() && sea->is_object();
    if (sea_object) {
      hs = sea->contains("hs_m");
      t1 = sea->contains("t1_s");
    }
    const auto tel = body.find("telemetry_hz");
    const auto ctl = body.find("control_hz");
    CheckCrossFields(sea_object, hs, t1, tel == body.end() ? nullptr : &*tel,
                     ctl == body.end() ? nullptr : &*ctl, spec, problems);
    const auto source = body.find("source");
    const FieldSpec* source_row = FindField(TwinConfigFields(), "/source");
    ProblemCollector ignored;
    const bool source_valid =
        source == body.end() || CheckField(*source_row, *source, "/source", ignored);
    CheckSourceFields(body, source_valid, spec, problems);
    if (!problems.empty()) return problems.Build();
    return spec;
  } catch (const std::exception& e) {
    return MakeProblem(400, std::string("invalid configuration: ") + e.what());
  }
}

std::optional<Problem> CheckFeedNotSelf(const TwinSpec& spec) {
  if (spec.config.feed_from.empty() || spec.config.feed_from != spec.id) return std::nullopt;
  return MakeProblem(
      422, "a twin cannot follow itself",
      {{"/feed_from", "must name another twin, not the twin itself ('" + spec.id + "')"}});
}

void ResolveDefaults(TwinSpec& spec, const std::string& made_id, uint64_t drawn_seed) {
  if (!spec.id_given && spec.id.empty()) spec.id = made_id;
  if (!spec.name_given) spec.name = spec.id;
  if (!spec.seed_given) spec.config.seed = drawn_seed & kMaxSeed;
}

json TwinConfigJson(const TwinSpec& spec) { return ConfigDocument(spec, true); }

json ConfigJson(const core::TwinConfig& config) {
  TwinSpec spec;
  spec.config = config;
  return ConfigDocument(spec, false);
}

json SeaJson(const core::SeaConfig& sea) {
  core::TwinConfig c;
  c.sea = sea;
  json j = ConfigJson(c);
  return j.contains("sea") ? j["sea"] : json::object();
}

json ControllerJson(const core::ControllerConfig& controller) {
  core::TwinConfig c;
  c.controller = controller;
  json j = ConfigJson(c);
  return j.contains("controller") ? j["controller"] : json::object();
}

bool SameConfiguration(const TwinSpec& a, const TwinSpec& b, bool ignore_seed) {
  // TwinConfigJson(a) == TwinConfigJson(b) member by member: two documents of these rows are
  // equal when every row is absent from both or present in both with equal values.
  try {
    if (a.config.source != b.config.source) return false;
    for (const Binding& r : Bindings()) {
      if (ignore_seed && r.row->pointer == "/seed") continue;
      if (!Applies(r, a)) continue;  // not in either document
      // As written: a NaN is null on the wire (and equal to itself there).
      const json x = r.get(a), y = r.get(b);
      const bool both_nan = x.is_number_float() && y.is_number_float() &&
                            std::isnan(x.get<double>()) && std::isnan(y.get<double>());
      if (!(x == y) && !both_nan) return false;
    }
    return true;
  } catch (...) {
    json ja = TwinConfigJson(a), jb = TwinConfigJson(b);
    if (ignore_seed) {
      ja.erase("seed");
      jb.erase("seed");
    }
    return ja == jb;
  }
}

}  // namespace shiptwin::api
