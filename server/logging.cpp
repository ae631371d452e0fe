#include "server/logging.h"

#include <chrono>
#include <cstdio>
#include <ctime>

#include "api/json_text.h"
#include "api/views.h"

namespace shiptwin::server {

Logger::Logger(LogLevel level, LogFormat format, std::ostream& out)
    : level_(level), format_(format), out_(out) {}

std::string Rfc3339(int64_t unix_ns) {
  const std::time_t secs = static_cast<std::time_t>(unix_ns / 1000000000);
  const int ms = static_cast<int>((unix_ns / 1000000) % 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  return buf;
}

namespace {

bool NeedsQuotes(std::string_view text) {
  if (text.empty()) return true;
  for (char ch : text) {
    if (ch == ' ' || ch == '"' || ch == '=' || static_cast<unsigned char>(ch) < 0x20) return true;
  }
  return false;
}

}  // namespace

std::string Logger::Format(LogLevel level, std::string_view msg,
                           std::initializer_list<LogField> fields, int64_t unix_ns) const {
  std::string line;
  line.reserve(128);
  if (format_ == LogFormat::kJson) {
    line += "{\"ts\":";
    api::AppendJsonString(line, Rfc3339(unix_ns));
    line += ",\"level\":";
    api::AppendJsonString(line, ToString(level));
    line += ",\"msg\":";
    api::AppendJsonString(line, msg);
    for (const LogField& f : fields) {
      line += ',';
      api::AppendJsonString(line, f.key);
      line += ':';
      if (const auto* s = std::get_if<std::string_view>(&f.value)) {
        api::AppendJsonString(line, *s);
      } else if (const auto* i = std::get_if<int64_t>(&f.value)) {
        line += std::to_string(*i);
      } else {
        api::AppendJsonNumber(line, std::get<double>(f.value));
      }
    }
    line += '}';
  } else {
    line += Rfc3339(unix_ns);
    line += ' ';
    std::string lvl(ToString(level));
    for (char& ch : lvl) ch = static_cast<char>(ch - 'a' + 'A');
    line += lvl;
    line += ' ';
    line += msg;
    for (const LogField& f : fields) {
      line += ' ';
      line += f.key;
      line += '=';
      if (const auto* s = std::get_if<std::string_view>(&f.value)) {
        if (NeedsQuotes(*s)) {
          api::AppendJsonString(line, *s);
        } else {
          line += *s;
        }
      } else if (const auto* i = std::get_if<int64_t>(&f.value)) {
        line += std::to_string(*i);
      } else {
        api::AppendJsonNumber(line, std::get<double>(f.value));
      }
    }
  }
  return line;
}

void Logger::Log(LogLevel level, std::string_view msg, std::initializer_list<LogField> fields) {
  if (!Enabled(level)) return;
  const int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count();
  std::string line = Format(level, msg, fields, now);
  line += '\n';
  std::lock_guard<std::mutex> lock(mutex_);
  out_.write(line.data(), static_cast<std::streamsize>(line.size()));
  out_.flush();
}

}  // namespace shiptwin::server
