// RFC 9457 problem details (application/problem+json) as docs/api.md "Conventions" fixes
// them: {"type", "title", "status", "detail", "errors": [{"pointer", "detail"}]}, where `errors`
// lists EVERY bad field as an RFC 6901 JSON Pointer into the request body.
//
// Status choice: 400 malformed JSON or a wrong JSON type; 422 a well-typed value out of range or
// an unknown field; 404; 405 (the server adds `Allow`); 409 id taken; 413 body over 64 KiB;
// 415 wrong content type; 429 over a limit; 503 not ready / draining.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace shiptwin::api {

struct FieldProblem {
  std::string pointer;  // JSON Pointer into the body, "" = the whole body
  std::string detail;
};

struct Problem {
  int status = 500;
  std::string type;   // a URI reference naming the problem kind (see ProblemType)
  std::string title;  // short, the same for every problem of this type
  std::string detail;
  std::vector<FieldProblem> errors;
};

// "https://shiptwin.dev/problems/<slug>" for the statuses above; "about:blank" otherwise.
std::string ProblemType(int status);
// Reason phrase of the status ("Unprocessable Content" for 422, as RFC 9110 names it).
std::string_view StatusTitle(int status);

// A problem of `status` with the type and title of that status.
Problem MakeProblem(int status, std::string detail, std::vector<FieldProblem> errors = {});

nlohmann::json ProblemToJson(const Problem& problem);
std::string ProblemJson(const Problem& problem);  // never throws
inline constexpr std::string_view kProblemContentType = "application/problem+json";

// RFC 6901: escapes `~` and `/` of one reference token and appends it to `base`.
std::string JsonPointerAppend(std::string_view base, std::string_view token);
std::string JsonPointerAppend(std::string_view base, size_t index);

// Collects every field problem of one body. A wrong JSON type makes the whole problem a 400,
// otherwise range / unknown-field problems make it a 422.
class ProblemCollector {
 public:
  void TypeError(std::string pointer, std::string detail);   // -> 400
  void ValueError(std::string pointer, std::string detail);  // -> 422
  // Adds the errors of a problem built elsewhere (a 400 counts as a type error; a problem
  // without field errors adds one at "" with its detail).
  void Merge(const Problem& problem);
  bool empty() const { return errors_.empty(); }
  bool has_type_error() const { return type_error_; }
  const std::vector<FieldProblem>& errors() const { return errors_; }
  // 400 or 422 with every collected error; `detail` summarises.
  Problem Build(std::string detail = {}) const;

 private:
  std::vector<FieldProblem> errors_;
  bool type_error_ = false;
};

// A value or the problem that prevented it.
template <class T>
class Result {
 public:
  Result(T value) : v_(std::in_place_index<0>, std::move(value)) {}            // NOLINT
  Result(Problem problem) : v_(std::in_place_index<1>, std::move(problem)) {}  // NOLINT

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }

  const T& value() const& { return std::get<0>(v_); }
  T& value() & { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

  const Problem& problem() const& { return std::get<1>(v_); }
  Problem&& problem() && { return std::get<1>(std::move(v_)); }

 private:
  std::variant<T, Problem> v_;
};

}  // namespace shiptwin::api
