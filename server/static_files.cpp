#include "server/static_files.h"

#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

namespace shiptwin::server {

namespace fs = std::filesystem;

std::optional<std::string> PercentDecode(std::string_view text, bool plus_is_space) {
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '%') {
      if (i + 2 >= text.size()) return std::nullopt;
      const int hi = hex(text[i + 1]);
      const int lo = hex(text[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      out += static_cast<char>(hi * 16 + lo);
      i += 2;
    } else if (c == '+' && plus_is_space) {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out;
}

std::string_view ContentTypeFor(std::string_view path) {
  const auto dot = path.rfind('.');
  const std::string_view ext = dot == std::string_view::npos ? "" : path.substr(dot + 1);
  if (ext == "html" || ext == "htm") return "text/html; charset=utf-8";
  if (ext == "js" || ext == "mjs") return "text/javascript; charset=utf-8";
  if (ext == "css") return "text/css; charset=utf-8";
  if (ext == "json" || ext == "map") return "application/json";
  if (ext == "svg") return "image/svg+xml";
  if (ext == "png") return "image/png";
  if (ext == "jpg" || ext == "jpeg") return "image/jpeg";
  if (ext == "gif") return "image/gif";
  if (ext == "ico") return "image/x-icon";
  if (ext == "webp") return "image/webp";
  if (ext == "woff2") return "font/woff2";
  if (ext == "woff") return "font/woff";
  if (ext == "txt" || ext == "md") return "text/plain; charset=utf-8";
  if (ext == "csv") return "text/csv; charset=utf-8";
  if (ext == "webmanifest") return "application/manifest+json";
  if (ext == "wasm") return "application/wasm";
  return "application/octet-stream";
}

bool ServedType(std::string_view path) {
  const auto slash = path.rfind('/');
  const std::string_view name = slash == std::string_view::npos ? path : path.substr(slash + 1);
  const auto dot = name.rfind('.');
  if (dot == std::string_view::npos || dot == 0) return false;
  std::string ext(name.substr(dot + 1));
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (std::string_view served : kServedExtensions) {
    if (ext == served) return true;
  }
  return false;
}

namespace {

// The requested path in a problem's detail, cut so a long target cannot make a long answer.
std::string LogSafeDetail(std::string_view path) {
  constexpr size_t kMost = 200;
  if (path.size() <= kMost) return std::string(path);
  return std::string(path.substr(0, kMost)) + "...";
}

}  // namespace

StaticFiles::StaticFiles(std::string root) : root_(std::move(root)) {}

std::optional<StaticFile> StaticFiles::Load(std::string_view path) const {
  return Lookup(path).file;
}

StaticLookup StaticFiles::Lookup(std::string_view path) const {
  StaticLookup out;
  auto refuse = [&](std::string detail) {
    out.status = 400;
    out.detail = std::move(detail);
    return out;
  };
  if (path.empty() || path.front() != '/') return refuse("the path must start with /");
  for (size_t i = 0; i + 2 < path.size(); ++i) {
    if (path[i] != '%') continue;
    const char a = path[i + 1];
    const char b = static_cast<char>(std::tolower(static_cast<unsigned char>(path[i + 2])));
    if ((a == '2' && b == 'f') || (a == '5' && b == 'c') || (a == '0' && b == '0')) {
      return refuse("encoded slashes, backslashes and NUL are not allowed in a path");
    }
  }
  auto decoded = PercentDecode(path);
  if (!decoded) return refuse("malformed percent escape in the path");
  for (char c : *decoded) {
    if (c == '\\') return refuse("backslashes are not allowed in a path");
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      return refuse("control characters are not allowed in a path");
    }
  }
  std::string rel = decoded->substr(1);
  if (rel.empty() || rel.back() == '/') rel += "index.html";
  std::stringstream segments(rel);
  bool hidden = false;
  for (std::string seg; std::getline(segments, seg, '/');) {
    if (seg.empty()) return refuse("empty path segments (//) are not allowed");
    if (seg == "." || seg == "..") return refuse("'.' and '..' segments are not allowed");
    if (seg.front() == '.') hidden = true;
  }
  out.detail = "no file " + LogSafeDetail(path);
  if (root_.empty() || hidden) return out;
  std::error_code ec;
  const fs::path base = fs::canonical(root_, ec);
  if (ec) return out;
  // Not the dashboard's type: not looked up at all (a directory's index is checked below).
  if (!ServedType(rel) && !fs::is_directory(base / rel, ec)) return out;
  fs::path file = fs::canonical(base / rel, ec);
  if (ec) return out;
  if (fs::is_directory(file, ec)) {
    file = fs::canonical(file / "index.html", ec);
    if (ec) return out;
  }
  // The real path must lie inside the real root (symlinks followed).
  const std::string b = base.string() + "/";
  if (file.string().compare(0, b.size(), b) != 0) return out;
  if (!fs::is_regular_file(file, ec)) return out;
  // Checked on the resolved file too: a directory's index.html, or a symlink to another type.
  if (!ServedType(file.string())) return out;
  std::ifstream in(file, std::ios::binary);
  if (!in) return out;
  std::ostringstream body;
  body << in.rdbuf();
  out.status = 200;
  out.detail.clear();
  out.file = StaticFile{body.str(), std::string(ContentTypeFor(file.string()))};
  return out;
}

}  // namespace shiptwin::server
