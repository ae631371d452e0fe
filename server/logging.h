// Structured logging for shiptwin-server: one line per record on stderr, either JSON
// ({"ts","level","msg",...fields}) or text (`ts LEVEL msg key=value ...`), filtered by
// --log-level. Thread-safe; a record is formatted outside the lock and written with one call.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <mutex>
#include <ostream>
#include <string>
#include <string_view>
#include <variant>

#include "server/config.h"

namespace shiptwin::server {

// A field value: text, integer or number.
using LogValue = std::variant<std::string_view, int64_t, double>;
struct LogField {
  std::string_view key;
  LogValue value;
  LogField(std::string_view k, std::string_view v) : key(k), value(v) {}
  LogField(std::string_view k, const std::string& v) : key(k), value(std::string_view(v)) {}
  LogField(std::string_view k, const char* v) : key(k), value(std::string_view(v)) {}
  LogField(std::string_view k, int v) : key(k), value(static_cast<int64_t>(v)) {}
  LogField(std::string_view k, int64_t v) : key(k), value(v) {}
  LogField(std::string_view k, uint64_t v) : key(k), value(static_cast<int64_t>(v)) {}
  LogField(std::string_view k, double v) : key(k), value(v) {}
};

class Logger {
 public:
  Logger(LogLevel level, LogFormat format, std::ostream& out);

  bool Enabled(LogLevel level) const { return level >= level_; }
  void Log(LogLevel level, std::string_view msg, std::initializer_list<LogField> fields = {});
  void Debug(std::string_view msg, std::initializer_list<LogField> fields = {}) {
    Log(LogLevel::kDebug, msg, fields);
  }
  void Info(std::string_view msg, std::initializer_list<LogField> fields = {}) {
    Log(LogLevel::kInfo, msg, fields);
  }
  void Warn(std::string_view msg, std::initializer_list<LogField> fields = {}) {
    Log(LogLevel::kWarn, msg, fields);
  }
  void Error(std::string_view msg, std::initializer_list<LogField> fields = {}) {
    Log(LogLevel::kError, msg, fields);
  }

  // The record as it would be written (no newline); exposed for tests.
  std::string Format(LogLevel level, std::string_view msg, std::initializer_list<LogField> fields,
                     int64_t unix_ns) const;

 private:
  LogLevel level_;
  LogFormat format_;
  std::ostream& out_;
  std::mutex mutex_;
};

// RFC 3339 UTC timestamp with milliseconds: 2026-12-14T18:00:00.123Z.
std::string Rfc3339(int64_t unix_ns);

}  // namespace shiptwin::server
