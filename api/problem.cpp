#include "api/problem.h"

#include <string>

#include "api/json_text.h"

namespace shiptwin::api {

std::string_view StatusTitle(int status) {
  switch (status) {
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 406:
      return "Not Acceptable";
    case 409:
      return "Conflict";
    case 413:
      return "Content Too Large";
    case 415:
      return "Unsupported Media Type";
    case 422:
      return "Unprocessable Content";
    case 429:
      return "Too Many Requests";
    case 500:
      return "Internal Server Error";
    case 503:
      return "Service Unavailable";
    default:
      return "Error";
  }
}

std::string ProblemType(int status) {
  const char* slug = nullptr;
  switch (status) {
    case 400:
      slug = "malformed-request";
      break;
    case 401:
      slug = "unauthorized";
      break;
    case 403:
      slug = "forbidden";
      break;
    case 404:
      slug = "not-found";
      break;
    case 405:
      slug = "method-not-allowed";
      break;
    case 406:
      slug = "not-acceptable";
      break;
    case 409:
      slug = "conflict";
      break;
    case 413:
      slug = "body-too-large";
      break;
    case 415:
      slug = "unsupported-media-type";
      break;
    case 422:
      slug = "invalid-field";
      break;
    case 429:
      slug = "too-many-requests";
      break;
    case 500:
      slug = "internal-error";
      break;
    case 503:
      slug = "unavailable";
      break;
    default:
      return "about:blank";
  }
  return std::string("https://shiptwin.dev/problems/") + slug;
}

Problem MakeProblem(int status, std::string detail, std::vector<FieldProblem> errors) {
  Problem p;
  p.status = status;
  p.type = ProblemType(status);
  p.title = std::string(StatusTitle(status));
  p.detail = std::move(detail);
  p.errors = std::move(errors);
  return p;
}

nlohmann::json ProblemToJson(const Problem& problem) {
  nlohmann::json j = nlohmann::json::object();
  j["type"] = problem.type.empty() ? ProblemType(problem.status) : problem.type;
  j["title"] = problem.title.empty() ? std::string(StatusTitle(problem.status)) : problem.title;
  j["status"] = problem.status;
  j["detail"] = problem.detail;
  if (!problem.errors.empty()) {
    nlohmann::json errors = nlohmann::json::array();
    for (const FieldProblem& e : problem.errors) {
      errors.push_back({{"pointer", e.pointer}, {"detail", e.detail}});
    }
    j["errors"] = std::move(errors);
  }
  return j;
}

std::string ProblemJson(const Problem& problem) {
  try {
    // Invalid UTF-8 echoed from a request (a bad key) is replaced, never thrown.
    return JsonText(ProblemToJson(problem));
  } catch (...) {
    return R"({"type":"about:blank","title":"Internal Server Error","status":500,"detail":""})";
  }
}

std::string JsonPointerAppend(std::string_view base, std::string_view token) {
  std::string out(base);
  out.reserve(base.size() + token.size() + 1);
  out.push_back('/');
  for (char c : token) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out.push_back(c);
    }
  }
  return out;
}

std::string JsonPointerAppend(std::string_view base, size_t index) {
  std::string out(base);
  out.push_back('/');
  out += std::to_string(index);
  return out;
}

void ProblemCollector::TypeError(std::string pointer, std::string detail) {
  type_error_ = true;
  errors_.push_back({std::move(pointer), std::move(detail)});
}

void ProblemCollector::ValueError(std::string pointer, std::string detail) {
  errors_.push_back({std::move(pointer), std::move(detail)});
}

void ProblemCollector::Merge(const Problem& problem) {
  if (problem.status == 400) type_error_ = true;
  if (problem.errors.empty()) {
    errors_.push_back({"", problem.detail});
    return;
  }
  errors_.insert(errors_.end(), problem.errors.begin(), problem.errors.end());
}

Problem ProblemCollector::Build(std::string detail) const {
  const int status = type_error_ ? 400 : 422;
  if (detail.empty()) {
    detail = errors_.size() == 1 ? errors_.front().pointer + ": " + errors_.front().detail
                                 : std::to_string(errors_.size()) + " invalid fields";
    if (errors_.size() == 1 && errors_.front().pointer.empty()) detail = errors_.front().detail;
  }
  return MakeProblem(status, std::move(detail), errors_);
}

}  // namespace shiptwin::api
