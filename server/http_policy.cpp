#include "server/http_policy.h"

#include <arpa/inet.h>
#include <netinet/in.h>

#include <algorithm>
#include <cctype>
#include <charconv>

#include "server/static_files.h"

namespace shiptwin::server {

namespace {

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool StartsWith(std::string_view s, std::string_view prefix) {
  return s.size() >= prefix.size() && s.compare(0, prefix.size(), prefix) == 0;
}

struct Authority {
  std::string host;  // lower case; IPv6 in brackets
  int port = -1;     // -1 = not given
};

// host[:port] (IPv6 as [addr][:port]); nullopt when malformed.
std::optional<Authority> ParseAuthority(std::string_view text) {
  Authority a;
  std::string_view port_text;
  if (!text.empty() && text.front() == '[') {
    const size_t close = text.find(']');
    if (close == std::string_view::npos) return std::nullopt;
    a.host = Lower(text.substr(0, close + 1));
    std::string_view rest = text.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') return std::nullopt;
      port_text = rest.substr(1);
      if (port_text.empty()) return std::nullopt;
    }
  } else {
    const size_t colon = text.rfind(':');
    if (colon != std::string_view::npos) {
      port_text = text.substr(colon + 1);
      text = text.substr(0, colon);
      if (port_text.empty()) return std::nullopt;
    }
    a.host = Lower(text);
  }
  if (a.host.empty()) return std::nullopt;
  for (char c : a.host) {
    if (c == '/' || c == '@' || c == '?' || c == '#' || c < 0x21 || c > 0x7e) return std::nullopt;
  }
  if (!port_text.empty()) {
    int port = 0;
    auto [p, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
    if (ec != std::errc() || p != port_text.data() + port_text.size() || port < 0 || port > 65535) {
      return std::nullopt;
    }
    a.port = port;
  }
  return a;
}

struct Origin {
  std::string scheme;
  Authority authority;
  int EffectivePort() const {
    if (authority.port >= 0) return authority.port;
    return scheme == "https" || scheme == "wss" ? 443 : 80;
  }
};

std::optional<Origin> ParseOrigin(std::string_view text) {
  text = Trim(text);
  const size_t sep = text.find("://");
  if (sep == std::string_view::npos) return std::nullopt;
  Origin o;
  o.scheme = Lower(text.substr(0, sep));
  if (o.scheme != "http" && o.scheme != "https") return std::nullopt;
  auto authority = ParseAuthority(text.substr(sep + 3));
  if (!authority) return std::nullopt;
  o.authority = std::move(*authority);
  return o;
}

std::vector<std::string> NormalizedList(const std::string& list, bool* any) {
  std::vector<std::string> out;
  for (const std::string& item : SplitList(list)) {
    if (item == "*") {
      *any = true;
      continue;
    }
    if (auto o = NormalizeOrigin(item)) out.push_back(std::move(*o));
  }
  return out;
}

bool Listed(const std::vector<std::string>& list, std::string_view origin) {
  return std::find(list.begin(), list.end(), origin) != list.end();
}

constexpr std::string_view kRealm = "Bearer realm=\"shiptwin\"";

// Query parameter names whose values are secrets in logs.
bool SecretName(std::string_view decoded_name) {
  const std::string n = Lower(decoded_name);
  for (std::string_view word : {"token", "key", "secret", "password", "auth"}) {
    if (n.find(word) != std::string::npos) return true;
  }
  return false;
}

// RFC 9110 §5.6.2 tchar.
bool IsTokenChar(char c) {
  if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9')) return true;
  return std::string_view("!#$%&'*+-.^_`|~").find(c) != std::string_view::npos;
}

// An IPv6 address (no brackets, no zone) in its canonical text form, bracketed.
std::optional<std::string> CanonicalIpv6(std::string_view text) {
  if (text.empty() || text.size() > 45) return std::nullopt;
  const std::string s(text);
  in6_addr addr{};
  if (inet_pton(AF_INET6, s.c_str(), &addr) != 1) return std::nullopt;
  char buf[INET6_ADDRSTRLEN] = {};
  if (inet_ntop(AF_INET6, &addr, buf, sizeof buf) == nullptr) return std::nullopt;
  return "[" + std::string(buf) + "]";
}

// A registered name or IPv4 address of a Host: letters, digits, '-', '.', '_' (RFC 3986
// reg-name without percent escapes and sub-delims, which no real host name uses), no empty
// label, lower case, one trailing dot removed.
std::optional<std::string> CanonicalName(std::string_view text) {
  if (!text.empty() && text.back() == '.') text.remove_suffix(1);
  if (text.empty() || text.size() > 253) return std::nullopt;
  if (text.front() == '.' || text.back() == '.' || text.find("..") != std::string_view::npos) {
    return std::nullopt;
  }
  for (char c : text) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '.' || c == '_';
    if (!ok) return std::nullopt;
  }
  return Lower(text);
}

}  // namespace

EdgeVerdict CheckTransferEncoding(unsigned version, const std::vector<std::string_view>& values,
                                  bool has_content_length) {
  EdgeVerdict v;
  if (values.empty()) return v;
  auto fail = [&](int status, std::string detail) {
    v.status = status;
    v.detail = std::move(detail);
    return v;
  };
  if (version < 11) return fail(400, "Transfer-Encoding is not allowed in an HTTP/1.0 request");
  if (has_content_length) {
    return fail(400, "a request may not carry both Transfer-Encoding and Content-Length");
  }
  std::vector<std::string> codings;
  for (std::string_view value : values) {
    while (true) {
      const size_t comma = value.find(',');
      const std::string_view item = Trim(value.substr(0, comma));
      if (item.empty()) return fail(400, "an empty element in Transfer-Encoding");
      if (!std::all_of(item.begin(), item.end(), IsTokenChar)) {
        return fail(400, "Transfer-Encoding holds something that is not a transfer coding name");
      }
      codings.push_back(Lower(item));
      if (codings.size() > 8) return fail(400, "too many transfer codings");
      if (comma == std::string_view::npos) break;
      value = value.substr(comma + 1);
    }
  }
  if (codings.back() != "chunked") {
    return fail(400,
                "the last transfer coding must be chunked (the only one this server "
                "implements), else the body's length is unknown");
  }
  for (size_t i = 0; i + 1 < codings.size(); ++i) {
    if (codings[i] == "chunked") return fail(400, "chunked may be applied only once");
  }
  if (codings.size() > 1) {
    return fail(501, "transfer coding '" + codings.front() +
                         "' is not implemented: send the body with Transfer-Encoding: chunked "
                         "alone, or with Content-Length");
  }
  return v;
}

std::optional<std::string> HostName(std::string_view host_field) {
  std::string_view text = Trim(host_field);
  if (text.empty()) return std::nullopt;
  std::string_view host;
  std::string_view port;
  bool has_port = false;
  if (text.front() == '[') {
    const size_t close = text.find(']');
    if (close == std::string_view::npos) return std::nullopt;
    host = text.substr(0, close + 1);
    const std::string_view rest = text.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') return std::nullopt;
      port = rest.substr(1);
      has_port = true;
    }
  } else {
    const size_t colon = text.find(':');
    host = text.substr(0, colon);
    if (colon != std::string_view::npos) {
      port = text.substr(colon + 1);
      has_port = true;
    }
  }
  if (has_port) {
    // RFC 3986 allows an empty port; a port is at most 5 digits up to 65535.
    if (port.size() > 5) return std::nullopt;
    if (!std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; })) {
      return std::nullopt;
    }
    int number = 0;
    if (!port.empty()) std::from_chars(port.data(), port.data() + port.size(), number);
    if (number > 65535) return std::nullopt;
  }
  if (!host.empty() && host.front() == '[') return CanonicalIpv6(host.substr(1, host.size() - 2));
  return CanonicalName(host);
}

std::optional<std::string> AllowedHostEntry(std::string_view entry) {
  entry = Trim(entry);
  if (entry.empty()) return std::nullopt;
  if (entry.front() == '[') {
    if (entry.back() != ']') return std::nullopt;
    return CanonicalIpv6(entry.substr(1, entry.size() - 2));
  }
  if (entry.find(':') != std::string_view::npos) return CanonicalIpv6(entry);
  return CanonicalName(entry);
}

HostPolicy::HostPolicy(const std::string& allowed_hosts, const std::string& bind_host) {
  auto add = [&](std::string_view entry) {
    if (auto name = AllowedHostEntry(entry)) {
      if (std::find(names_.begin(), names_.end(), *name) == names_.end()) {
        names_.push_back(std::move(*name));
      }
    }
  };
  const std::vector<std::string> listed = SplitList(allowed_hosts);
  if (listed.empty()) {
    for (std::string_view h : {"localhost", "127.0.0.1", "[::1]"}) add(h);
    auto bind = AllowedHostEntry(bind_host);
    if (bind && *bind != "0.0.0.0" && *bind != "[::]") add(*bind);
  }
  for (const std::string& item : listed) {
    if (item == "*") {
      any_ = true;
    } else {
      add(item);
    }
  }
}

EdgeVerdict HostPolicy::Check(unsigned version, const std::vector<std::string_view>& hosts) const {
  EdgeVerdict v;
  if (hosts.size() > 1) {
    v.status = 400;
    v.detail = "a request has at most one Host header";
    return v;
  }
  if (hosts.empty()) {
    if (version >= 11) {
      v.status = 400;
      v.detail = "an HTTP/1.1 request needs a Host header";
    }
    return v;
  }
  if (Trim(hosts.front()).empty()) return v;  // no name to check (RFC 9112 §3.2)
  const auto name = HostName(hosts.front());
  if (!name) {
    v.status = 400;
    v.detail = "the Host header is not host[:port]";
    return v;
  }
  if (any_ || std::find(names_.begin(), names_.end(), *name) != names_.end()) return v;
  v.status = 421;
  v.detail = "this server does not answer for host '" + *name +
             "' (--allowed-hosts lists the names it answers for)";
  return v;
}

Access AccessFor(std::string_view method, std::string_view path) {
  if (path == "/livez" || path == "/readyz") return Access::kOpen;
  // Signal K: discovery and login are open (a client discovers and logs in before it holds a
  // key); its data model and stream are reads like /api.
  if (path == "/signalk" || path == "/signalk/v1/auth/login") return Access::kOpen;
  const bool api = path == "/api" || StartsWith(path, "/api/") || StartsWith(path, "/signalk/");
  if (!api && path != "/metrics") return Access::kOpen;  // the dashboard's files
  if (method == "GET" || method == "HEAD") return Access::kRead;
  if (method == "OPTIONS") return Access::kOpen;  // preflights carry no credentials
  return Access::kWrite;
}

bool ConstantTimeEquals(std::string_view given, std::string_view secret) {
  if (secret.empty()) return false;
  // The loop runs over `given` (the caller's bytes) whatever the secret holds, and never
  // stops early; the length difference is folded into the same accumulator.
  unsigned diff = given.size() == secret.size() ? 0u : 1u;
  for (size_t i = 0; i < given.size(); ++i) {
    const auto g = static_cast<unsigned char>(given[i]);
    const auto s = static_cast<unsigned char>(secret[i % secret.size()]);
    diff |= static_cast<unsigned>(g ^ s);
  }
  // Keep the compiler from turning the loop into an early-exit comparison.
  volatile unsigned result = diff;
  return result == 0;
}

SecurityPolicy::SecurityPolicy(const ServerConfig& config)
    : hosts_(config.allowed_hosts, config.host),
      api_key_(config.api_key),
      read_key_(config.read_key) {
  allowed_origins_ = NormalizedList(config.allowed_origins, &allowed_any_);
  cors_origins_ = NormalizedList(config.cors_origins, &cors_any_);
}

AuthOutcome SecurityPolicy::Authorize(Access access, std::string_view authorization,
                                      std::optional<std::string_view> access_token) const {
  AuthOutcome out;
  if (access == Access::kOpen || api_key_.empty()) return out;
  if (access == Access::kRead && read_key_.empty()) return out;
  std::optional<std::string_view> token;
  authorization = Trim(authorization);
  if (!authorization.empty()) {
    const size_t space = authorization.find(' ');
    if (space != std::string_view::npos && Lower(authorization.substr(0, space)) == "bearer") {
      token = Trim(authorization.substr(space + 1));
    } else {
      out.status = 401;
      out.detail = "the Authorization header must be 'Bearer KEY'";
      out.www_authenticate = std::string(kRealm) + ", error=\"invalid_request\"";
      return out;
    }
  } else if (access_token) {
    token = access_token;
  }
  if (!token || token->empty()) {
    out.status = 401;
    out.detail = access == Access::kWrite
                     ? "this request changes the server: send Authorization: Bearer <API key>"
                     : "this server requires a key for reads: send Authorization: Bearer <key>";
    out.www_authenticate = std::string(kRealm);
    return out;
  }
  // Both comparisons always run, so the time does not say which key (if any) matched.
  const bool is_api = ConstantTimeEquals(*token, api_key_);
  const bool is_read = !read_key_.empty() && ConstantTimeEquals(*token, read_key_);
  if (is_api || (access == Access::kRead && is_read)) return out;
  if (access == Access::kWrite && is_read) {
    out.status = 403;
    out.detail = "the read key allows reads only; this request needs the API key";
    out.www_authenticate = std::string(kRealm) + ", error=\"insufficient_scope\"";
    return out;
  }
  out.status = 401;
  out.detail = "the key is not valid here";
  out.www_authenticate = std::string(kRealm) + ", error=\"invalid_token\"";
  return out;
}

std::optional<std::string> NormalizeOrigin(std::string_view text) {
  auto o = ParseOrigin(text);
  if (!o) return std::nullopt;
  std::string out = o->scheme + "://" + o->authority.host;
  const int default_port = o->scheme == "https" ? 443 : 80;
  if (o->authority.port >= 0 && o->authority.port != default_port) {
    out += ":" + std::to_string(o->authority.port);
  }
  return out;
}

bool IsLocalhostOrigin(std::string_view normalized_origin) {
  auto o = ParseOrigin(normalized_origin);
  if (!o) return false;
  const std::string& h = o->authority.host;
  return h == "localhost" || h == "127.0.0.1" || h == "[::1]";
}

bool SecurityPolicy::SameOrigin(std::string_view origin, std::string_view host) const {
  auto o = ParseOrigin(origin);
  auto h = ParseAuthority(Trim(host));
  if (!o || !h) return false;
  // A Host without a port means the default port of the scheme the page was loaded with.
  const int host_port = h->port >= 0 ? h->port : (o->scheme == "https" ? 443 : 80);
  return o->authority.host == h->host && o->EffectivePort() == host_port;
}

bool SecurityPolicy::WebSocketOriginAllowed(std::string_view origin, std::string_view host) const {
  if (Trim(origin).empty()) return true;  // a non-browser client
  if (allowed_any_) return true;
  if (SameOrigin(origin, host)) return true;
  auto normalized = NormalizeOrigin(origin);
  if (!normalized) return false;  // "null" (sandboxed pages, file://) and garbage
  if (allowed_origins_.empty()) return IsLocalhostOrigin(*normalized);
  return Listed(allowed_origins_, *normalized);
}

bool SecurityPolicy::CorsOriginAllowed(std::string_view origin) const {
  if (cors_any_) return true;
  auto normalized = NormalizeOrigin(origin);
  return normalized && Listed(cors_origins_, *normalized);
}

HeaderList SecurityPolicy::CorsHeaders(std::string_view origin) const {
  if (Trim(origin).empty() || !CorsOriginAllowed(origin)) return {};
  return {{"Access-Control-Allow-Origin", std::string(Trim(origin))},
          {"Vary", "Origin"},
          {"Access-Control-Expose-Headers",
           "Location, Retry-After, X-Request-Id, Allow, X-Next-Cursor"}};
}

HeaderList SecurityPolicy::PreflightHeaders(std::string_view origin) const {
  HeaderList h = CorsHeaders(origin);
  if (h.empty()) return h;
  h.emplace_back("Access-Control-Allow-Methods", "GET, POST, PUT, PATCH, DELETE");
  h.emplace_back("Access-Control-Allow-Headers",
                 "Authorization, Content-Type, X-Request-Id, X-Twin-Id, Accept");
  h.emplace_back("Access-Control-Max-Age", "600");
  return h;
}

std::string ClientAddress(std::string_view peer_ip, std::string_view x_forwarded_for,
                          const std::vector<std::string>& trusted_proxies) {
  auto trusted = [&](std::string_view a) {
    return std::find(trusted_proxies.begin(), trusted_proxies.end(), a) != trusted_proxies.end();
  };
  if (x_forwarded_for.empty() || !trusted(peer_ip)) return std::string(peer_ip);
  std::string_view rest = x_forwarded_for;
  while (!rest.empty()) {
    const size_t comma = rest.rfind(',');
    std::string_view item = Trim(comma == std::string_view::npos ? rest : rest.substr(comma + 1));
    rest = comma == std::string_view::npos ? std::string_view{} : rest.substr(0, comma);
    if (item.empty()) continue;
    if (trusted(item)) continue;
    // Only something that looks like an address: a forged header cannot inject text into logs.
    const bool plausible =
        item.size() <= 64 && std::all_of(item.begin(), item.end(), [](char c) {
          return std::isxdigit(static_cast<unsigned char>(c)) || c == '.' || c == ':';
        });
    return plausible ? std::string(item) : std::string(peer_ip);
  }
  return std::string(peer_ip);
}

RateLimiter::RateLimiter(double rps) : rps_(rps), burst_(std::max(1.0, rps)) {}

size_t RateLimiter::clients() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return buckets_.size();
}

void RateLimiter::SweepLocked(int64_t now_ns) {
  // A bucket that would be full again is the same as no bucket.
  std::erase_if(buckets_, [&](const auto& kv) {
    const double refill = static_cast<double>(now_ns - kv.second.last_ns) * 1e-9 * rps_;
    return kv.second.tokens + refill >= burst_;
  });
  if (buckets_.size() < kMaxClients) return;
  // Still too many (a flood of addresses): forget the least recently seen half.
  std::vector<int64_t> seen;
  seen.reserve(buckets_.size());
  for (const auto& kv : buckets_) seen.push_back(kv.second.last_ns);
  auto mid = seen.begin() + static_cast<std::ptrdiff_t>(seen.size() / 2);
  std::nth_element(seen.begin(), mid, seen.end());
  const int64_t cut = *mid;
  std::erase_if(buckets_, [&](const auto& kv) { return kv.second.last_ns <= cut; });
}

bool RateLimiter::Allow(const std::string& client, int64_t now_ns, double* retry_after_s) {
  if (rps_ <= 0) return true;
  std::lock_guard<std::mutex> lock(mutex_);
  if (now_ns - last_sweep_ns_ > 10'000'000'000 || buckets_.size() >= kMaxClients) {
    SweepLocked(now_ns);
    last_sweep_ns_ = now_ns;
  }
  auto [it, inserted] = buckets_.try_emplace(client);
  Bucket& b = it->second;
  if (inserted) {
    b.tokens = burst_;
  } else {
    const double elapsed_s = static_cast<double>(std::max<int64_t>(0, now_ns - b.last_ns)) * 1e-9;
    b.tokens = std::min(burst_, b.tokens + elapsed_s * rps_);
  }
  b.last_ns = now_ns;
  if (b.tokens >= 1.0) {
    b.tokens -= 1.0;
    return true;
  }
  if (retry_after_s) *retry_after_s = (1.0 - b.tokens) / rps_;
  return false;
}

const HeaderList& DashboardSecurityHeaders() {
  static const HeaderList headers = {
      {"Content-Security-Policy", std::string(kContentSecurityPolicy)},
      {"X-Content-Type-Options", "nosniff"},
      {"Referrer-Policy", "no-referrer"},
      {"X-Frame-Options", "DENY"},
      {"Cross-Origin-Opener-Policy", "same-origin"},
  };
  return headers;
}

std::string RedactTarget(std::string_view target) {
  const size_t q = target.find('?');
  if (q == std::string_view::npos) return std::string(target);
  std::string out(target.substr(0, q + 1));
  std::string_view query = target.substr(q + 1);
  bool first = true;
  while (true) {
    const size_t amp = query.find('&');
    std::string_view pair = query.substr(0, amp);
    if (!first) out += '&';
    first = false;
    const size_t eq = pair.find('=');
    const std::string_view name = pair.substr(0, eq);
    auto decoded = PercentDecode(name, true);
    if (eq != std::string_view::npos && (!decoded || SecretName(*decoded))) {
      out += std::string(name) + "=REDACTED";
    } else {
      out += std::string(pair);
    }
    if (amp == std::string_view::npos) break;
    query = query.substr(amp + 1);
  }
  return out;
}

std::string LogSafe(std::string_view text, size_t max_bytes) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  out.reserve(std::min(text.size(), max_bytes));
  for (char ch : text) {
    if (out.size() >= max_bytes) {
      out += "...";
      break;
    }
    const auto c = static_cast<unsigned char>(ch);
    if (c > 0x20 && c < 0x7f && c != '"' && c != '\\' && c != '%') {
      out += ch;
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 0xf];
    }
  }
  return out;
}

bool UpgradeMayWrite(const SecurityPolicy& policy, std::string_view authorization,
                     std::string_view target) {
  if (!policy.keys_required()) return true;
  const std::optional<std::string> token = AccessToken(target);
  return policy
             .Authorize(Access::kWrite, authorization,
                        token ? std::optional<std::string_view>(*token) : std::nullopt)
             .status == 0;
}

std::optional<std::string> AccessToken(std::string_view target) {
  const size_t q = target.find('?');
  if (q == std::string_view::npos) return std::nullopt;
  std::string_view query = target.substr(q + 1);
  while (!query.empty()) {
    const size_t amp = query.find('&');
    std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    const size_t eq = pair.find('=');
    if (eq == std::string_view::npos) continue;
    if (PercentDecode(pair.substr(0, eq), true) == std::optional<std::string>("access_token")) {
      return PercentDecode(pair.substr(eq + 1), true);
    }
  }
  return std::nullopt;
}

}  // namespace shiptwin::server
