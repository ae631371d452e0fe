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
#include <vector>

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

}  // namespace shiptwin::api::hostile
