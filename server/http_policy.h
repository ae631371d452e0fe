// What the server checks about a request before the router sees it (docs/api.md "Security" and
// flags): API keys, Origins of WebSocket upgrades, CORS for the REST API, the per-client rate
// limit, the client address behind a trusted proxy, security headers of the dashboard, and the
// redaction of secrets in logged targets. Plain C++ (no Beast), so every rule is unit-tested.
//
// Keys (docs/api.md "Security", RFC 6750 for the Bearer scheme): with --api-key every
// mutating request (POST, PUT, PATCH, DELETE under /api/v1) needs `Authorization: Bearer KEY`;
// with --read-key too, reads (GET under /api/v1, /metrics, stream upgrades) need the read key or
// the API key. A WebSocket upgrade may carry the key as `?access_token=` (browsers cannot set
// headers there; RFC 6750 §2.3). Missing or wrong key: 401 with `WWW-Authenticate: Bearer ...`;
// the read key on a mutation: 403 (error="insufficient_scope"). /livez, /readyz, CORS preflights
// and the dashboard's static files stay open. Keys are compared in time that does not depend on
// where they differ (ConstantTimeEquals).
//
// Origins (RFC 6454; RFC 6455 §10.2 for WebSocket): an upgrade without Origin is a non-browser
// client and allowed; with one it must be the same origin as the Host the request was sent to,
// or on --allowed-origins (default: http(s)://localhost, 127.0.0.1 and [::1] on any port); `*`
// allows any. REST: a request with an Origin that is neither the same origin nor on
// --cors-origins gets no CORS headers, and a mutation from it is refused with 403 (a browser
// would send it without a preflight only for simple requests, which the content-type checks
// refuse anyway: defence in depth against cross-site requests). Preflights (OPTIONS with
// Access-Control-Request-Method) from allowed origins get 204 with the allowed methods and
// headers; from others 403.
#pragma once

#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "server/config.h"

namespace shiptwin::server {

using HeaderList = std::vector<std::pair<std::string, std::string>>;

// What a request needs: nothing, the read key (when --read-key is set) or the API key.
enum class Access { kOpen, kRead, kWrite };
// By method and path: /livez, /readyz, Signal K discovery (/signalk) and login, and paths outside
// /api, /signalk/ and /metrics (the dashboard) are open; GET under /api/v1, /signalk/ and
// /metrics is a read; any other method there is a write (forecast is a POST: it costs CPU and
// counts as a write).
Access AccessFor(std::string_view method, std::string_view path);

// True when a and b are equal, in time that depends only on the length of `given`.
bool ConstantTimeEquals(std::string_view given, std::string_view secret);

// Request framing (RFC 9112 §6.1, §6.3), checked on the head before any body byte is read.
// The server implements one transfer coding, chunked, and takes a Transfer-Encoding only when
// its whole value (all its header lines joined) is exactly that one coding: case-insensitive,
// optional whitespace around it, no parameters. Otherwise the answer is an error and the
// connection is closed, since where the body ends is not known:
//   - Transfer-Encoding in an HTTP/1.0 request, or together with Content-Length: 400;
//   - a list whose last coding is not chunked (`gzip`, `identity`, `chunked, identity`), chunked
//     twice (`chunked, chunked`, or two header lines), an empty element, parameters or bytes that
//     are not a token (whitespace inside a coding, which is what an obs-fold leaves): 400;
//   - chunked last after other codings we do not implement (`gzip, chunked`): 501.
struct EdgeVerdict {
  int status = 0;  // 0 = go on, else the answer's status (the connection is closed)
  std::string detail;
};
EdgeVerdict CheckTransferEncoding(unsigned version, const std::vector<std::string_view>& values,
                                  bool has_content_length);

// Host (RFC 9112 §3.2, RFC 9110 §7.2): an HTTP/1.1 request has exactly one Host header, else 400;
// HTTP/1.0 may have none (at most one). A Host that is not `host[:port]` is 400.
// The allow-list (--allowed-hosts, DNS rebinding): the host part of Host, lower case, without a
// trailing dot, IPv6 addresses in their canonical bracketed form (so [0:0::1] is [::1]), must be
// on the list, any port; `*` allows any. Default: localhost, 127.0.0.1, [::1] and the bind
// address (--host) unless it is a wildcard (0.0.0.0, ::). A request without a Host name
// (HTTP/1.0, or an empty Host) has nothing to check and passes. Refused: 421.
// The canonical host part of a Host value, or nullopt when it is not `host[:port]`.
std::optional<std::string> HostName(std::string_view host_field);
// The canonical form of an --allowed-hosts entry (host name, IPv4, IPv6 bare or bracketed; no
// port), or nullopt when it is not one.
std::optional<std::string> AllowedHostEntry(std::string_view entry);

class HostPolicy {
 public:
  HostPolicy(const std::string& allowed_hosts, const std::string& bind_host);
  // `hosts` = the request's Host header values (0, 1 or more).
  EdgeVerdict Check(unsigned version, const std::vector<std::string_view>& hosts) const;
  bool any() const { return any_; }
  const std::vector<std::string>& names() const { return names_; }

 private:
  std::vector<std::string> names_;
  bool any_ = false;
};

struct AuthOutcome {
  int status = 0;  // 0 = allowed, else 401 / 403
  std::string detail;
  std::string www_authenticate;  // the WWW-Authenticate header for 401 / 403
};

class SecurityPolicy {
 public:
  explicit SecurityPolicy(const ServerConfig& config);

  // `authorization` is the Authorization header as sent ("" when absent); `access_token` the
  // decoded ?access_token= of a WebSocket upgrade (nullopt elsewhere: it is only accepted there).
  AuthOutcome Authorize(Access access, std::string_view authorization,
                        std::optional<std::string_view> access_token) const;
  bool keys_required() const { return !api_key_.empty(); }

  // Origin of a WebSocket upgrade against the allow-list; `host` is the request's Host header.
  bool WebSocketOriginAllowed(std::string_view origin, std::string_view host) const;
  // Whether a REST request's Origin may see answers (CORS) or send mutations.
  bool CorsOriginAllowed(std::string_view origin) const;
  bool SameOrigin(std::string_view origin, std::string_view host) const;

  // CORS headers for an answer to a request from `origin` (empty when it gets none).
  HeaderList CorsHeaders(std::string_view origin) const;
  // The answer headers of a preflight from an allowed origin.
  HeaderList PreflightHeaders(std::string_view origin) const;

  // The Host rules (--allowed-hosts), checked before the Origin rules.
  const HostPolicy& hosts() const { return hosts_; }

 private:
  HostPolicy hosts_;
  std::string api_key_;
  std::string read_key_;
  std::vector<std::string> allowed_origins_;  // lower case; empty = the localhost default
  bool allowed_any_ = false;
  std::vector<std::string> cors_origins_;
  bool cors_any_ = false;
};

// The origin `scheme://host[:port]` in lower case with the default port (80 / 443) removed, or
// nullopt when `text` is not one ("null" and anything with a path are not).
std::optional<std::string> NormalizeOrigin(std::string_view text);
// Whether the origin is http(s)://localhost, 127.0.0.1 or [::1] on any port.
bool IsLocalhostOrigin(std::string_view normalized_origin);

// The client's address for rate limiting and logs: the socket peer, unless the peer is one of
// `trusted_proxies`, in which case the right-most address of X-Forwarded-For that is not itself
// a trusted proxy (the one the trusted proxy saw; entries further left are the client's word).
std::string ClientAddress(std::string_view peer_ip, std::string_view x_forwarded_for,
                          const std::vector<std::string>& trusted_proxies);

// A token bucket per client address: `rps` tokens per second, at most max(1, rps) stored
// (a burst of one second). Idle buckets are forgotten; at most kMaxClients are held (the oldest
// are evicted first), so memory stays bounded whatever the number of addresses. Thread-safe.
class RateLimiter {
 public:
  static constexpr size_t kMaxClients = 100000;
  explicit RateLimiter(double rps);
  bool enabled() const { return rps_ > 0; }
  // True when the request may go on; otherwise `retry_after_s` says when a token is back.
  bool Allow(const std::string& client, int64_t now_ns, double* retry_after_s = nullptr);
  size_t clients() const;

 private:
  struct Bucket {
    double tokens = 0;
    int64_t last_ns = 0;
  };
  void SweepLocked(int64_t now_ns);

  double rps_;
  double burst_;
  mutable std::mutex mutex_;
  std::unordered_map<std::string, Bucket> buckets_;
  int64_t last_sweep_ns_ = 0;
};

// Headers every dashboard (static) answer carries: a Content-Security-Policy that allows only
// the server's own scripts, styles, images and connections (no inline script), nosniff, a
// referrer policy and no framing.
const HeaderList& DashboardSecurityHeaders();
inline constexpr std::string_view kContentSecurityPolicy =
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self'; font-src 'self'; object-src 'none'; base-uri 'none'; "
    "frame-ancestors 'none'; form-action 'self'";

// The target with the values of secret query parameters (access_token) replaced by "REDACTED",
// for logs.
std::string RedactTarget(std::string_view target);
// Client text made safe for a log line: bytes outside printable ASCII, and space, quote,
// backslash and percent, become %XX (so a target cannot forge a log record or carry invalid
// UTF-8 into a JSON log), cut to `max_bytes`.
std::string LogSafe(std::string_view text, size_t max_bytes = 2048);
// The decoded value of ?access_token= in `target`, when present.
std::optional<std::string> AccessToken(std::string_view target);
// Whether a stream opened by an upgrade with this Authorization header and target may write
// (send measurements): no keys are set, or it carries the API key (the read key only reads).
bool UpgradeMayWrite(const SecurityPolicy& policy, std::string_view authorization,
                     std::string_view target);

}  // namespace shiptwin::server
