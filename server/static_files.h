// The dashboard's static files from --static-dir: `/` serves index.html, content types by
// extension, and no path may escape the folder. Refused before the file system is touched, with
// 400: a malformed percent escape, an encoded slash, backslash or NUL (%2F, %5C, %00), a raw
// backslash or control character, a `.` or `..` segment (also when encoded, %2E%2E), an empty
// segment (`//`, which would make an absolute path). Then the resolved real path — symlinks
// followed — must lie inside the folder's real path, else 404 like a missing file.
// Only the dashboard's asset types are served, whatever the folder holds: a path whose last
// segment (and the file it resolves to) does not end in one of kServedExtensions, or any segment
// starting with a dot (.git, .env), is 404 like a missing file — so a source folder's
// CMakeLists.txt, *.cmake, README.md, package.json or a licence file is never sent.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace shiptwin::server {

struct StaticFile {
  std::string body;
  std::string content_type;
};

struct StaticLookup {
  int status = 404;  // 200 (file set), 400 (a refused path), 404
  std::optional<StaticFile> file;
  std::string detail;  // why, for the problem answer
};

class StaticFiles {
 public:
  explicit StaticFiles(std::string root);

  // The file for URL path `path` (without the query, percent-encoded as sent), or why not.
  StaticLookup Lookup(std::string_view path) const;

  // Lookup() without the reason: nullopt when there is no file or the path is not allowed.
  std::optional<StaticFile> Load(std::string_view path) const;
  const std::string& root() const { return root_; }

 private:
  std::string root_;
};

// The extensions served (lower case, compared case-insensitively): the dashboard's page,
// scripts, styles, images and fonts.
inline constexpr std::string_view kServedExtensions[] = {"html", "js",  "mjs", "css",
                                                         "svg",  "png", "ico", "woff2"};
// Whether the last segment of `path` ends in one of kServedExtensions.
bool ServedType(std::string_view path);

// "text/html; charset=utf-8" for .html, ... ; application/octet-stream when unknown.
std::string_view ContentTypeFor(std::string_view path);
// Percent-decodes `text`; nullopt on a malformed escape.
std::optional<std::string> PercentDecode(std::string_view text, bool plus_is_space = false);

}  // namespace shiptwin::server
