// The oracle for JSON written as text (api/json_text.h) against the document it stands for:
// the same values (strings as dump(..., replace) makes them, numbers reading back as the same
// doubles), every object's keys in the document's sorted order, and no longer than the
// document's dump (the text's numbers are shortest; grisu2's occasionally are not).
#pragma once

#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace shiptwin::test_oracle {

inline ::testing::AssertionResult IsDocumentText(const std::string& text,
                                                 const nlohmann::json& document) {
  using nlohmann::json;
  const std::string dump = document.dump(-1, ' ', false, json::error_handler_t::replace);
  if (text == dump) return ::testing::AssertionSuccess();
  const json got = json::parse(text, nullptr, false);
  if (got.is_discarded()) return ::testing::AssertionFailure() << "not JSON: " << text;
  if (got != json::parse(dump)) {
    return ::testing::AssertionFailure() << "values differ:\n" << text << "\nvs\n" << dump;
  }
  // ordered_json keeps the text's key order; its dump equals the sorted one only if every
  // object's keys were already sorted.
  if (nlohmann::ordered_json::parse(text).dump() != got.dump()) {
    return ::testing::AssertionFailure() << "keys out of order: " << text;
  }
  if (text.size() > dump.size()) {
    return ::testing::AssertionFailure() << "longer than the dump:\n" << text << "\nvs\n" << dump;
  }
  return ::testing::AssertionSuccess();
}

}  // namespace shiptwin::test_oracle
