// server/http_policy: keys (401/403, Bearer, access_token), constant-time comparison, WebSocket
// Origins (same origin, localhost default, allow-list), CORS, the client address behind a
// trusted proxy, the per-client rate limit, security headers, the redaction of secrets, request
// framing (Transfer-Encoding) and the Host rules (count, form, --allowed-hosts).
#include "server/http_policy.h"

#include <chrono>
#include <map>

#include <gtest/gtest.h>

namespace shiptwin::server {
namespace {

constexpr const char* kApi = "api-key-0123456789";
constexpr const char* kRead = "read-key-0123456789";

ServerConfig Config(std::map<std::string, std::string> flags = {}) {
  std::vector<std::string> args;
  for (auto& [k, v] : flags) {
    args.push_back("--" + k);
    args.push_back(v);
  }
  ConfigOutcome out = ParseServerConfig(args, nullptr, 2);
  if (auto* e = std::get_if<ConfigError>(&out)) ADD_FAILURE() << e->message;
  return std::get<ServerConfig>(out);
}

TEST(HttpPolicy, AccessByMethodAndPath) {
  EXPECT_EQ(AccessFor("GET", "/livez"), Access::kOpen);
  EXPECT_EQ(AccessFor("GET", "/readyz"), Access::kOpen);
  EXPECT_EQ(AccessFor("GET", "/"), Access::kOpen);
  EXPECT_EQ(AccessFor("GET", "/js/main.js"), Access::kOpen);
  EXPECT_EQ(AccessFor("POST", "/js/main.js"), Access::kOpen);  // the router answers 405
  EXPECT_EQ(AccessFor("GET", "/metrics"), Access::kRead);
  EXPECT_EQ(AccessFor("GET", "/api/v1/twins"), Access::kRead);
  EXPECT_EQ(AccessFor("GET", "/api/v1/stream"), Access::kRead);
  EXPECT_EQ(AccessFor("GET", "/api"), Access::kRead);
  EXPECT_EQ(AccessFor("OPTIONS", "/api/v1/twins"), Access::kOpen);
  for (const char* m : {"POST", "PUT", "PATCH", "DELETE", "BREW"}) {
    EXPECT_EQ(AccessFor(m, "/api/v1/twins/a"), Access::kWrite) << m;
  }
  EXPECT_EQ(AccessFor("POST", "/api/v1/twins/a/forecast"), Access::kWrite);
}

TEST(HttpPolicy, ConstantTimeEquals) {
  EXPECT_TRUE(ConstantTimeEquals("abcdef", "abcdef"));
  EXPECT_FALSE(ConstantTimeEquals("abcdeg", "abcdef"));
  EXPECT_FALSE(ConstantTimeEquals("abcde", "abcdef"));
  EXPECT_FALSE(ConstantTimeEquals("abcdefabcdef", "abcdef"));  // a repeat is not the key
  EXPECT_FALSE(ConstantTimeEquals("", "abcdef"));
  EXPECT_FALSE(ConstantTimeEquals("", ""));  // no key never matches
  EXPECT_FALSE(ConstantTimeEquals("x", ""));
}

TEST(HttpPolicy, NoKeysMeansOpen) {
  SecurityPolicy p(Config());
  EXPECT_FALSE(p.keys_required());
  EXPECT_EQ(p.Authorize(Access::kWrite, "", std::nullopt).status, 0);
  EXPECT_EQ(p.Authorize(Access::kRead, "Bearer junk", std::nullopt).status, 0);
}

TEST(HttpPolicy, ApiKeyClosesMutationsOnly) {
  SecurityPolicy p(Config({{"api-key", kApi}}));
  EXPECT_TRUE(p.keys_required());
  AuthOutcome missing = p.Authorize(Access::kWrite, "", std::nullopt);
  EXPECT_EQ(missing.status, 401);
  EXPECT_EQ(missing.www_authenticate, "Bearer realm=\"shiptwin\"");
  AuthOutcome wrong = p.Authorize(Access::kWrite, "Bearer api-key-0123456788", std::nullopt);
  EXPECT_EQ(wrong.status, 401);
  EXPECT_NE(wrong.www_authenticate.find("invalid_token"), std::string::npos);
  EXPECT_EQ(p.Authorize(Access::kWrite, std::string("Bearer ") + kApi, std::nullopt).status, 0);
  EXPECT_EQ(p.Authorize(Access::kWrite, std::string("bearer   ") + kApi, std::nullopt).status,
            0);  // the scheme is case-insensitive (RFC 7235)
  EXPECT_EQ(p.Authorize(Access::kWrite, std::string("Basic ") + kApi, std::nullopt).status, 401);
  EXPECT_EQ(p.Authorize(Access::kWrite, kApi, std::nullopt).status, 401);  // no scheme
  // Reads stay open without --read-key.
  EXPECT_EQ(p.Authorize(Access::kRead, "", std::nullopt).status, 0);
  EXPECT_EQ(p.Authorize(Access::kOpen, "", std::nullopt).status, 0);
  // access_token (upgrades) counts like the header; the header wins when both are given.
  EXPECT_EQ(p.Authorize(Access::kWrite, "", std::string_view(kApi)).status, 0);
  EXPECT_EQ(p.Authorize(Access::kWrite, "Bearer nope", std::string_view(kApi)).status, 401);
  // The detail never echoes the key.
  EXPECT_EQ(wrong.detail.find("0123456788"), std::string::npos);
}

TEST(HttpPolicy, ReadKeyClosesReadsAndIsRefusedOnMutations) {
  SecurityPolicy p(Config({{"api-key", kApi}, {"read-key", kRead}}));
  const std::string api = std::string("Bearer ") + kApi;
  const std::string read = std::string("Bearer ") + kRead;
  EXPECT_EQ(p.Authorize(Access::kRead, "", std::nullopt).status, 401);
  EXPECT_EQ(p.Authorize(Access::kRead, "Bearer wrong-key-0123456789", std::nullopt).status, 401);
  EXPECT_EQ(p.Authorize(Access::kRead, read, std::nullopt).status, 0);
  EXPECT_EQ(p.Authorize(Access::kRead, api, std::nullopt).status, 0);  // the API key reads too
  EXPECT_EQ(p.Authorize(Access::kRead, "", std::string_view(kRead)).status, 0);
  AuthOutcome scoped = p.Authorize(Access::kWrite, read, std::nullopt);
  EXPECT_EQ(scoped.status, 403);
  EXPECT_NE(scoped.www_authenticate.find("insufficient_scope"), std::string::npos);
  EXPECT_EQ(p.Authorize(Access::kWrite, api, std::nullopt).status, 0);
  EXPECT_EQ(p.Authorize(Access::kOpen, "", std::nullopt).status, 0);
}

TEST(HttpPolicy, Origins) {
  EXPECT_EQ(NormalizeOrigin("HTTP://LocalHost:8080"), "http://localhost:8080");
  EXPECT_EQ(NormalizeOrigin("http://a.example:80"), "http://a.example");
  EXPECT_EQ(NormalizeOrigin("https://a.example:443"), "https://a.example");
  EXPECT_EQ(NormalizeOrigin("http://[::1]:9"), "http://[::1]:9");
  EXPECT_FALSE(NormalizeOrigin("null"));
  EXPECT_FALSE(NormalizeOrigin("file://"));
  EXPECT_FALSE(NormalizeOrigin("http://a/b"));
  EXPECT_FALSE(NormalizeOrigin("http://a:99999"));
  EXPECT_FALSE(NormalizeOrigin("ftp://a"));
  EXPECT_TRUE(IsLocalhostOrigin("http://127.0.0.1:5173"));
  EXPECT_FALSE(IsLocalhostOrigin("http://localhost.evil.example"));

  SecurityPolicy def(Config());
  EXPECT_TRUE(def.WebSocketOriginAllowed("", "x"));  // no Origin: not a browser
  EXPECT_TRUE(def.WebSocketOriginAllowed("http://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_TRUE(def.WebSocketOriginAllowed("http://ship.example", "ship.example"));  // same origin
  EXPECT_TRUE(def.WebSocketOriginAllowed("https://ship.example", "ship.example"));
  EXPECT_FALSE(def.WebSocketOriginAllowed("http://ship.example:81", "ship.example"));
  EXPECT_TRUE(def.WebSocketOriginAllowed("http://localhost:3000", "ship.example"));  // default
  EXPECT_FALSE(def.WebSocketOriginAllowed("https://evil.example", "ship.example"));
  EXPECT_FALSE(def.WebSocketOriginAllowed("null", "ship.example"));

  SecurityPolicy listed(Config({{"allowed-origins", "https://ops.example, http://b.example:81"}}));
  EXPECT_TRUE(listed.WebSocketOriginAllowed("https://OPS.example", "ship.example"));
  EXPECT_TRUE(listed.WebSocketOriginAllowed("http://b.example:81", "ship.example"));
  EXPECT_FALSE(listed.WebSocketOriginAllowed("http://localhost:3000", "ship.example"));
  EXPECT_TRUE(listed.WebSocketOriginAllowed("http://ship.example", "ship.example"));
  SecurityPolicy any(Config({{"allowed-origins", "*"}}));
  EXPECT_TRUE(any.WebSocketOriginAllowed("https://evil.example", "ship.example"));
}

TEST(HttpPolicy, Cors) {
  SecurityPolicy off(Config());
  EXPECT_FALSE(off.CorsOriginAllowed("http://localhost:3000"));  // off by default
  EXPECT_TRUE(off.CorsHeaders("http://localhost:3000").empty());
  EXPECT_TRUE(off.PreflightHeaders("http://localhost:3000").empty());
  SecurityPolicy on(Config({{"cors-origins", "https://ops.example"}}));
  EXPECT_TRUE(on.CorsOriginAllowed("https://ops.example:443"));
  EXPECT_FALSE(on.CorsOriginAllowed("https://evil.example"));
  HeaderList h = on.PreflightHeaders("https://ops.example");
  std::map<std::string, std::string> m(h.begin(), h.end());
  EXPECT_EQ(m["Access-Control-Allow-Origin"], "https://ops.example");
  EXPECT_EQ(m["Vary"], "Origin");
  EXPECT_NE(m["Access-Control-Allow-Headers"].find("Authorization"), std::string::npos);
  EXPECT_NE(m["Access-Control-Allow-Methods"].find("PATCH"), std::string::npos);
  EXPECT_TRUE(on.CorsHeaders("").empty());
  EXPECT_TRUE(on.SameOrigin("http://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_FALSE(on.SameOrigin("http://127.0.0.1:8081", "127.0.0.1:8080"));
  EXPECT_FALSE(on.SameOrigin("http://127.0.0.1:8080", ""));
}

TEST(HttpPolicy, ClientAddressBelievesOnlyTrustedProxies) {
  const std::vector<std::string> proxies = {"10.0.0.1"};
  EXPECT_EQ(ClientAddress("192.0.2.7", "", proxies), "192.0.2.7");
  EXPECT_EQ(ClientAddress("192.0.2.7", "203.0.113.9", proxies), "192.0.2.7");  // not trusted
  EXPECT_EQ(ClientAddress("10.0.0.1", "203.0.113.9", proxies), "203.0.113.9");
  // The right-most entry is what the proxy saw; what the client wrote to the left is ignored.
  EXPECT_EQ(ClientAddress("10.0.0.1", "1.1.1.1, 203.0.113.9", proxies), "203.0.113.9");
  EXPECT_EQ(ClientAddress("10.0.0.1", "203.0.113.9, 10.0.0.1", proxies), "203.0.113.9");
  EXPECT_EQ(ClientAddress("10.0.0.1", "<script>", proxies), "10.0.0.1");  // not an address
  EXPECT_EQ(ClientAddress("10.0.0.1", " , ", proxies), "10.0.0.1");
  EXPECT_EQ(ClientAddress("10.0.0.1", "2001:db8::1", proxies), "2001:db8::1");
  EXPECT_EQ(ClientAddress("10.0.0.1", "203.0.113.9", {}), "10.0.0.1");
}

TEST(HttpPolicy, RateLimitPerClientWithABurstOfOneSecond) {
  RateLimiter off(0);
  EXPECT_FALSE(off.enabled());
  EXPECT_TRUE(off.Allow("a", 0));
  RateLimiter r(5);
  const int64_t t0 = 1'000'000'000;
  int allowed = 0;
  for (int i = 0; i < 20; ++i) allowed += r.Allow("a", t0) ? 1 : 0;
  EXPECT_EQ(allowed, 5);  // the burst
  double retry = 0;
  EXPECT_FALSE(r.Allow("a", t0, &retry));
  EXPECT_NEAR(retry, 0.2, 1e-9);
  EXPECT_TRUE(r.Allow("b", t0));                // keyed by client
  EXPECT_TRUE(r.Allow("a", t0 + 200'000'000));  // one token back after 1/5 s
  EXPECT_FALSE(r.Allow("a", t0 + 200'000'000));
  // Sustained: about rps per second.
  allowed = 0;
  for (int64_t i = 0; i < 1000; ++i) allowed += r.Allow("c", t0 + i * 10'000'000) ? 1 : 0;
  EXPECT_GE(allowed, 54);
  EXPECT_LE(allowed, 56);
  // Idle buckets are forgotten (memory stays bounded).
  for (int i = 0; i < 1000; ++i) r.Allow("x" + std::to_string(i), t0);
  EXPECT_GT(r.clients(), 1000u);
  r.Allow("late", t0 + 60'000'000'000);
  EXPECT_LE(r.clients(), 2u);
}

TEST(HttpPolicy, SecurityHeadersAllowNoInlineScript) {
  std::map<std::string, std::string> h(DashboardSecurityHeaders().begin(),
                                       DashboardSecurityHeaders().end());
  const std::string csp = h["Content-Security-Policy"];
  EXPECT_NE(csp.find("script-src 'self'"), std::string::npos);
  EXPECT_EQ(csp.find("unsafe-inline"), std::string::npos);
  EXPECT_EQ(csp.find("unsafe-eval"), std::string::npos);
  EXPECT_NE(csp.find("frame-ancestors 'none'"), std::string::npos);
  EXPECT_EQ(h["X-Content-Type-Options"], "nosniff");
  EXPECT_EQ(h["Referrer-Policy"], "no-referrer");
}

TEST(HttpPolicy, SecretsAreRedactedAndTokensRead) {
  EXPECT_EQ(RedactTarget("/api/v1/stream?access_token=s3cret&hz=5"),
            "/api/v1/stream?access_token=REDACTED&hz=5");
  EXPECT_EQ(RedactTarget("/x?hz=5&ACCESS%5Ftoken=s3cret"), "/x?hz=5&ACCESS%5Ftoken=REDACTED");
  EXPECT_EQ(RedactTarget("/x?api_key=s3cret"), "/x?api_key=REDACTED");
  EXPECT_EQ(RedactTarget("/x?%zz=s3cret"), "/x?%zz=REDACTED");  // undecodable names too
  EXPECT_EQ(RedactTarget("/x?hz=5&&last_s=3"), "/x?hz=5&&last_s=3");
  EXPECT_EQ(RedactTarget("/plain"), "/plain");
  EXPECT_EQ(LogSafe("/a?b=c&d"), "/a?b=c&d");
  EXPECT_EQ(LogSafe("/\xff\r\nINFO fake \"x\" 5%"), "/%FF%0D%0AINFO%20fake%20%22x%22%205%25");
  EXPECT_EQ(LogSafe(std::string(100, 'a'), 10), "aaaaaaaaaa...");
  EXPECT_EQ(AccessToken("/s?hz=1&access_token=a%2Bb"), "a+b");
  EXPECT_EQ(AccessToken("/s?access_token=a+b"), "a b");  // form encoding: + is a space
  EXPECT_FALSE(AccessToken("/s?hz=1"));
  EXPECT_FALSE(AccessToken("/s"));
}

// RFC 9112 §6.1/§6.3: exactly one `chunked` passes; every other shape is refused before the body.
TEST(HttpPolicy, TransferEncodingOnlyExactlyChunked) {
  using V = std::vector<std::string_view>;
  EXPECT_EQ(CheckTransferEncoding(11, {}, false).status, 0);  // no Transfer-Encoding
  EXPECT_EQ(CheckTransferEncoding(11, {}, true).status, 0);   // Content-Length alone
  for (std::string_view ok :
       {"chunked", "CHUNKED", "Chunked", " chunked", "chunked\t", "\tchunked "}) {
    EXPECT_EQ(CheckTransferEncoding(11, V{ok}, false).status, 0) << ok;
  }
  // The last coding is not chunked: the body's length is unknown (400).
  for (std::string_view bad : {"gzip",
                               "identity",
                               "compress",
                               "deflate",
                               "x-foo",
                               "IDENTITY",
                               "chunked, identity",
                               "chunked,gzip",
                               "chunkedx",
                               "chunk",
                               "chunked;q=1",
                               "chunked ;x",
                               "chunked chunked",
                               "gzip   chunked",
                               "chunked\x0b",
                               "\"chunked\"",
                               "chunked, chunked",
                               "chunked,chunked",
                               "CHUNKED, chunked",
                               "gzip, chunked, chunked",
                               "",
                               " ",
                               ",",
                               "chunked,",
                               ", chunked",
                               "chunked,,",
                               "gzip,,chunked",
                               "ch\xc3\xbcnked",
                               "chunked\r\n"}) {
    const EdgeVerdict v = CheckTransferEncoding(11, V{bad}, false);
    EXPECT_EQ(v.status, 400) << "[" << bad << "]";
    EXPECT_FALSE(v.detail.empty());
  }
  // Chunked last after a coding we do not implement: 501.
  for (std::string_view unknown : {"gzip, chunked", "gzip,chunked", "x-foo, chunked",
                                   "identity, chunked", "Deflate ,\tChunked"}) {
    EXPECT_EQ(CheckTransferEncoding(11, V{unknown}, false).status, 501) << unknown;
  }
  // Two header lines are one list: chunked twice, or gzip then chunked.
  EXPECT_EQ(CheckTransferEncoding(11, V{"chunked", "chunked"}, false).status, 400);
  EXPECT_EQ(CheckTransferEncoding(11, V{"chunked", "identity"}, false).status, 400);
  EXPECT_EQ(CheckTransferEncoding(11, V{"gzip", "chunked"}, false).status, 501);
  EXPECT_EQ(CheckTransferEncoding(11, V{"chunked", ""}, false).status, 400);
  // With Content-Length, or in HTTP/1.0: 400 whatever the coding.
  for (std::string_view te : {"chunked", "gzip", "identity"}) {
    EXPECT_EQ(CheckTransferEncoding(11, V{te}, true).status, 400) << te;
    EXPECT_EQ(CheckTransferEncoding(10, V{te}, false).status, 400) << te;
    EXPECT_EQ(CheckTransferEncoding(10, V{te}, true).status, 400) << te;
  }
  // A long list stays bounded (and refused).
  std::string many;
  for (int i = 0; i < 1000; ++i) many += "gzip, ";
  EXPECT_EQ(CheckTransferEncoding(11, V{many + "chunked"}, false).status, 400);
}

TEST(HttpPolicy, HostNamesAreCanonical) {
  EXPECT_EQ(HostName("localhost"), "localhost");
  EXPECT_EQ(HostName("LocalHost:8080"), "localhost");
  EXPECT_EQ(HostName("localhost.:80"), "localhost");
  EXPECT_EQ(HostName(" 127.0.0.1:1 "), "127.0.0.1");
  EXPECT_EQ(HostName("localhost:"), "localhost");  // RFC 3986: the port may be empty
  EXPECT_EQ(HostName("[::1]"), "[::1]");
  EXPECT_EQ(HostName("[::1]:8080"), "[::1]");
  EXPECT_EQ(HostName("[0:0:0:0:0:0:0:1]:8080"), "[::1]");
  EXPECT_EQ(HostName("[0000::0001]"), "[::1]");
  EXPECT_EQ(HostName("[::FFFF:127.0.0.1]"), "[::ffff:127.0.0.1]");
  EXPECT_EQ(HostName("[FD00::A]"), "[fd00::a]");
  for (std::string_view bad : {"",
                               " ",
                               "::1",
                               "[::1",
                               "::1]",
                               "[::1]x",
                               "[::1]:x",
                               "[fe80::1%25eth0]",
                               "[localhost]",
                               "a b",
                               "a@b",
                               "user@localhost",
                               "localhost:8080:1",
                               "localhost:99999",
                               "localhost:123456",
                               "localhost:-1",
                               "localhost:+80",
                               "local/host",
                               "local\\host",
                               "localhost?",
                               "loc%41lhost",
                               "\xc3\xa9.example",
                               ":8080",
                               "..",
                               "a,b",
                               "127.0.0..",
                               "localhost..:80",
                               ".localhost"}) {
    EXPECT_FALSE(HostName(bad)) << "[" << bad << "]";
  }
  EXPECT_EQ(AllowedHostEntry("::1"), "[::1]");
  EXPECT_EQ(AllowedHostEntry("[::1]"), "[::1]");
  EXPECT_EQ(AllowedHostEntry("Twins.Example.org"), "twins.example.org");
  EXPECT_EQ(AllowedHostEntry("10.0.0.5"), "10.0.0.5");
  EXPECT_FALSE(AllowedHostEntry("twins.example.org:443"));  // any port: none is given
  EXPECT_FALSE(AllowedHostEntry("https://twins.example.org"));
  EXPECT_FALSE(AllowedHostEntry(""));
}

TEST(HttpPolicy, HostAllowListDefaultsToLocalhostAndTheBindAddress) {
  const std::vector<std::string_view> none;
  auto check = [](const HostPolicy& p, std::string_view host, unsigned version = 11) {
    return p.Check(version, std::vector<std::string_view>{host}).status;
  };
  const HostPolicy local("", "127.0.0.1");
  for (std::string_view ok :
       {"localhost", "localhost:8080", "LOCALHOST:1", "localhost.", "127.0.0.1", "127.0.0.1:65535",
        "[::1]", "[::1]:8080", "[0:0:0:0:0:0:0:1]:9", ""}) {
    EXPECT_EQ(check(local, ok), 0) << ok;
  }
  for (std::string_view other :
       {"rebind.evil.example", "rebind.evil.example:8080", "localhost.evil.example",
        "evil.localhost.example", "127.0.0.2", "127.1", "2130706433", "0x7f000001", "0.0.0.0",
        "[::]", "[::2]", "[::ffff:127.0.0.1]", "[fd00::1]:8080", "10.0.0.5", "example.org:80"}) {
    EXPECT_EQ(check(local, other), 421) << other;
  }
  EXPECT_EQ(check(local, "user@localhost"), 400);
  EXPECT_EQ(check(local, "[::1"), 400);
  // Host count: exactly one in HTTP/1.1, at most one in HTTP/1.0.
  EXPECT_EQ(local.Check(11, none).status, 400);
  EXPECT_EQ(local.Check(10, none).status, 0);
  EXPECT_EQ(local.Check(11, {"localhost", "localhost"}).status, 400);
  EXPECT_EQ(local.Check(10, {"localhost", "localhost"}).status, 400);
  EXPECT_EQ(local.Check(11, {"localhost", "rebind.evil.example"}).status, 400);
  EXPECT_EQ(check(local, "rebind.evil.example", 10), 421);
  // The bind address joins the default; a wildcard bind adds nothing.
  EXPECT_EQ(check(HostPolicy("", "10.0.0.5"), "10.0.0.5:8080"), 0);
  EXPECT_EQ(check(HostPolicy("", "10.0.0.5"), "localhost"), 0);
  EXPECT_EQ(check(HostPolicy("", "::1"), "[::1]:1"), 0);
  EXPECT_EQ(check(HostPolicy("", "fd00::5"), "[fd00:0::5]:1"), 0);
  EXPECT_EQ(check(HostPolicy("", "0.0.0.0"), "0.0.0.0"), 421);
  EXPECT_EQ(check(HostPolicy("", "::"), "[::]"), 421);
  EXPECT_EQ(check(HostPolicy("", "0.0.0.0"), "localhost"), 0);
}

TEST(HttpPolicy, HostAllowListReplacesTheDefaultWhenGiven) {
  auto check = [](const HostPolicy& p, std::string_view host) {
    return p.Check(11, std::vector<std::string_view>{host}).status;
  };
  const HostPolicy listed("Twins.Example.org, fd00::5, 10.0.0.7", "0.0.0.0");
  EXPECT_EQ(check(listed, "twins.example.org"), 0);
  EXPECT_EQ(check(listed, "TWINS.EXAMPLE.ORG:443"), 0);
  EXPECT_EQ(check(listed, "[fd00::5]:8080"), 0);
  EXPECT_EQ(check(listed, "10.0.0.7"), 0);
  EXPECT_EQ(check(listed, "localhost"), 421);  // the list replaces the default
  EXPECT_EQ(check(listed, "example.org"), 421);
  EXPECT_EQ(check(listed, "evil.twins.example.org"), 421);
  EXPECT_EQ(check(listed, "twins.example.org.evil"), 421);
  const HostPolicy any("*", "127.0.0.1");
  EXPECT_TRUE(any.any());
  EXPECT_EQ(check(any, "rebind.evil.example:1"), 0);
  EXPECT_EQ(check(any, "bad host"), 400);  // still a Host
  EXPECT_EQ(any.Check(11, {}).status, 400);
  // Through the security policy, from the configuration.
  SecurityPolicy p(Config({{"allowed-hosts", "twins.example.org"}}));
  EXPECT_EQ(check(p.hosts(), "twins.example.org:8080"), 0);
  EXPECT_EQ(check(p.hosts(), "localhost"), 421);
  SecurityPolicy d(Config());
  EXPECT_EQ(check(d.hosts(), "localhost:8080"), 0);
  EXPECT_EQ(check(d.hosts(), "rebind.evil.example:8080"), 421);
}

}  // namespace
}  // namespace shiptwin::server
