// Hostile inputs ("bad input gets a clear error and changes nothing"), one row per
// input: which route's body / query or which WebSocket client message it is, the bytes, and the
// contract's answer (status + a JSON Pointer the problem's `errors` must name).
//
// The table is data so that more than one test can run it: tests/unit/api checks what api/
// answers (HostileApiAnswer: the same calls the server makes, ParseJsonBody + the route's
// parser, ParseRouteQuery, ParseClientOp); a server test can send the same rows through the
// router to a paused twin and check that nothing about the twin changed. The fuzz corpus seeds
// come from it too (tests/fuzz/make_corpus.cpp).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "api/measurements.h"
#include "api/problem.h"
#include "api/routes.h"
#include "core/twin_config.h"

namespace shiptwin::api::hostile {

enum class Target {
  kBody,      // the request body of `route` (Content-Type application/json, or merge-patch)
  kQuery,     // the query string of `route` (without '?'; not percent-encoded)
  kClientOp,  // a WebSocket text message on the stream `route`
};

struct Input {
  std::string name;  // unique, short
  RouteId route;
  Target target;
  std::string text;     // raw bytes (may be invalid UTF-8, may exceed 64 KiB)
  int status;           // expected 4xx
  std::string pointer;  // a pointer errors[] must name ("" = the whole body)
};

std::vector<Input> Inputs();

// api/'s answer to the input, made the way the server makes it: nullopt when accepted.
// `current` is the configuration of the twin the request is for.
std::optional<Problem> ApiAnswer(const Input& input, const core::TwinConfig& current);

// The request path of `route` for twin `id` ("/api/v1/twins/a/heading").
std::string PathFor(RouteId route, const std::string& id);

// Measurement bodies (POST /api/v1/twins/{id}/measurements of a measured twin, docs/api.md
// "Measurements"), by content type. A whole-body failure has its 4xx status and a pointer the
// problem's `errors` must name; a body that is taken with rejections has status 202 and the
// pointer and reason of a rejection the answer must list (and the twin must not take that item).
struct MeasurementInput {
  std::string name;          // unique, short
  std::string content_type;  // kMeasurementJson, kMeasurementCsv or kMeasurementNmea
  std::string text;
  int status;           // 400 / 413 / 422, or 202
  std::string pointer;  // errors[] (4xx) or rejected[] (202) must name it
  std::string reason;   // 202: the rejection's reason
};
inline constexpr std::string_view kMeasurementJson = "application/json";
inline constexpr std::string_view kMeasurementCsv = "text/csv";
inline constexpr std::string_view kMeasurementNmea = "text/plain";
std::vector<MeasurementInput> MeasurementInputs();
// Valid bodies of each form next to the rows (accepted with no rejection): {content type, body}.
std::vector<std::pair<std::string, std::string>> MeasurementNeighbours();
// api/'s answer to a measurement body, as the server parses it (NMEA stamped `stamp_t_s`).
Result<ParsedMeasurements> MeasurementApiAnswer(std::string_view content_type,
                                                std::string_view text, double stamp_t_s);

}  // namespace shiptwin::api::hostile
