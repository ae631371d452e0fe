// The dashboard's static files from --static-dir: `/` serves index.html, content types by
// extension, and no path may escape the folder (no `..` segments, no NUL or backslash, and the
// resolved real path — symlinks followed — must stay inside the folder's real path).
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace shiptwin::server {

struct StaticFile {
  std::string body;
  std::string content_type;
};

class StaticFiles {
 public:
  explicit StaticFiles(std::string root);

  // The file for URL path `path` (already without the query, percent-encoded as sent), or
  // nullopt when there is none or the path is not allowed.
  std::optional<StaticFile> Load(std::string_view path) const;
  const std::string& root() const { return root_; }

 private:
  std::string root_;
};

// "text/html; charset=utf-8" for .html, ... ; application/octet-stream when unknown.
std::string_view ContentTypeFor(std::string_view path);
// Percent-decodes `text`; nullopt on a malformed escape.
std::optional<std::string> PercentDecode(std::string_view text, bool plus_is_space = false);

}  // namespace shiptwin::server
