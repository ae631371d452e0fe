// Request-body parsing with the limits of docs/api.md "Conventions": a body over 64 KiB is a
// 413; invalid UTF-8, malformed JSON, NaN/Infinity literals (not JSON, RFC 8259 §6), duplicate
// object keys, nesting deeper than max_depth or arrays longer than max_array_length are 400s
// naming the position. Numbers beyond double's range parse as +-infinity and are then rejected
// with a 422 naming the field by the codec that reads them. Never throws.
#pragma once

#include <cstddef>
#include <string_view>

#include <nlohmann/json.hpp>

#include "api/problem.h"

namespace shiptwin::api {

inline constexpr size_t kMaxBodyBytes = 64 * 1024;

struct JsonBodyLimits {
  size_t max_bytes = kMaxBodyBytes;
  int max_depth = 32;              // nested arrays/objects
  size_t max_array_length = 4096;  // elements of any one array
};

Result<nlohmann::json> ParseJsonBody(std::string_view body, const JsonBodyLimits& limits = {});

// True when `text` is well-formed UTF-8 (RFC 3629: no overlongs, no surrogates, <= U+10FFFF).
bool IsValidUtf8(std::string_view text);
// Number of Unicode code points of well-formed UTF-8 text.
size_t Utf8Length(std::string_view text);

}  // namespace shiptwin::api
