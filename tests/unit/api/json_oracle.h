// The oracle for JSON written as text (api/json_text.h) against the document it stands for
// (view_oracle.h): the text parses to the same values (numbers reading back as the same
// doubles, strings as nlohmann's replace handler makes them), and every number and string in it
// is in the wire's one form: writing the parsed text again (key order kept) gives the same
// bytes.
#pragma once

#include <charconv>
#include <string>
#include <string_view>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace shiptwin::test_oracle {

// The wire's form of an ordered document: compact, numbers as std::to_chars writes them.
inline void AppendCanonical(std::string& out, const nlohmann::ordered_json& j) {
  if (j.is_object() || j.is_array()) {
    out.push_back(j.is_object() ? '{' : '[');
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it != j.begin()) out.push_back(',');
      if (j.is_object()) out += nlohmann::ordered_json(it.key()).dump() + ":";
      AppendCanonical(out, *it);
    }
    out.push_back(j.is_object() ? '}' : ']');
  } else if (j.is_number_float()) {
    char buf[32];
    out.append(buf, std::to_chars(buf, buf + sizeof buf, j.get<double>()).ptr);
  } else {
    out += j.dump();
  }
}

inline ::testing::AssertionResult IsDocumentText(const std::string& text,
                                                 const nlohmann::json& document) {
  using nlohmann::json;
  const json got = json::parse(text, nullptr, false);
  if (got.is_discarded()) return ::testing::AssertionFailure() << "not JSON: " << text;
  const json want = json::parse(document.dump(-1, ' ', false, json::error_handler_t::replace));
  if (got != want) {
    return ::testing::AssertionFailure() << "values differ:\n" << text << "\nvs\n" << want.dump();
  }
  std::string again;
  AppendCanonical(again, nlohmann::ordered_json::parse(text));
  // A number -0 (a double's form) parses as the integer 0.
  std::string unsigned_zero = text;
  for (size_t i = 1; i + 2 < unsigned_zero.size(); ++i) {
    if (unsigned_zero.compare(i, 2, "-0") == 0 &&
        std::string_view(":[,").find(unsigned_zero[i - 1]) != std::string_view::npos &&
        std::string_view(",}]").find(unsigned_zero[i + 2]) != std::string_view::npos) {
      unsigned_zero.erase(i, 1);
    }
  }
  if (again != unsigned_zero) {
    return ::testing::AssertionFailure() << "not in the wire's form:\n"
                                         << text << "\nvs\n"
                                         << again;
  }
  return ::testing::AssertionSuccess();
}

}  // namespace shiptwin::test_oracle
