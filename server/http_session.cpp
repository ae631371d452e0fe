#include "server/http_session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <random>

#include <sys/socket.h>
#include <cerrno>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket/rfc6455.hpp>

#include "api/json_body.h"
#include "api/problem.h"
#include "server/http_policy.h"
#include "server/nmea_stream.h"
#include "server/signalk_session.h"
#include "server/twin_entry.h"
#include "server/websocket_session.h"

namespace shiptwin::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

std::string ResolveRequestId(std::string_view client_value) {
  bool ok = !client_value.empty() && client_value.size() <= 128;
  for (char c : client_value) {
    const bool allowed = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                         (c >= '0' && c <= '9') || c == '.' || c == '_' || c == ':' || c == '-';
    if (!allowed) ok = false;
  }
  if (ok) return std::string(client_value);
  thread_local std::mt19937_64 rng{std::random_device{}()};
  static constexpr char kHex[] = "0123456789abcdef";
  std::string id(32, '0');
  uint64_t a = rng(), b = rng();
  for (int i = 0; i < 16; ++i) {
    id[static_cast<size_t>(i)] = kHex[(a >> (4 * i)) & 0xf];
    id[static_cast<size_t>(16 + i)] = kHex[(b >> (4 * i)) & 0xf];
  }
  return id;
}

namespace {

constexpr size_t kHeaderLimit = 16 * 1024;

std::chrono::steady_clock::duration Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(s));
}

bool StartsWith(std::string_view s, std::string_view prefix) {
  return s.size() >= prefix.size() && s.compare(0, prefix.size(), prefix) == 0;
}

std::string_view Sv(beast::string_view s) { return {s.data(), s.size()}; }

bool IsProbe(std::string_view route) {
  return route == "/livez" || route == "/readyz" || route == "/metrics";
}

// An answer's bytes counted against --max-answer-bytes until written, and what else the answer
// keeps until then (HttpResponse::hold: a forecast's in-flight slot).
class QueuedBytes {
 public:
  QueuedBytes(std::atomic<int64_t>& gauge, int64_t bytes) : gauge_(gauge), bytes_(bytes) {}
  QueuedBytes(const QueuedBytes&) = delete;
  QueuedBytes& operator=(const QueuedBytes&) = delete;
  ~QueuedBytes() { gauge_.fetch_sub(bytes_); }

  std::shared_ptr<const void> hold;

 private:
  std::atomic<int64_t>& gauge_;
  int64_t bytes_;
};

// An Allow header that lists GET also lists HEAD (every GET route answers HEAD).
std::string AllowWithHead(const std::string& allow) {
  bool get = false;
  bool head = false;
  for (const std::string& m : SplitList(allow)) {
    get = get || m == "GET";
    head = head || m == "HEAD";
  }
  if (!get || head) return allow;
  std::string out;
  for (const std::string& m : SplitList(allow)) {
    out += out.empty() ? "" : ", ";
    out += m;
    if (m == "GET") out += ", HEAD";
  }
  return out;
}

class HttpSession : public std::enable_shared_from_this<HttpSession>, public Closable {
 public:
  HttpSession(StrandSocket&& socket, ServerState& state)
      : stream_(std::move(socket)), state_(state) {
    beast::error_code ec;
    const auto ep = stream_.socket().remote_endpoint(ec);
    peer_ip_ = ec ? std::string("?") : ep.address().to_string();
    peer_ = ec ? std::string("?") : peer_ip_ + ":" + std::to_string(ep.port());
    client_ = peer_ip_;
    state_.metrics.http_connections.fetch_add(1);
    state_.metrics.http_connections_total.fetch_add(1);
  }
  ~HttpSession() override {
    state_.metrics.http_connections.fetch_sub(1);
    state_.connections.Remove(tracker_id_);
  }

  void Run() {
    tracker_id_ = state_.connections.Add(weak_from_this());
    net::dispatch(stream_.get_executor(),
                  beast::bind_front_handler(&HttpSession::DoRead, shared_from_this()));
  }

  void Shutdown() override {
    net::dispatch(stream_.get_executor(), [self = shared_from_this()] {
      self->shutdown_ = true;
      if (!self->busy_) self->DoClose();  // idle keep-alive connection: cancel its read
    });
  }

 private:
  // Two phases: waiting for the first byte of a request may take --idle-timeout-s (keep-alive);
  // once it has started, the head and the body must arrive within --request-timeout-s, so a
  // client trickling bytes (slowloris) holds the connection that long at most.
  void DoRead() {
    if (shutdown_) return DoClose();
    busy_ = false;
    parser_.emplace();
    parser_->header_limit(kHeaderLimit);
    parser_->body_limit(api::kMaxBodyBytes);
    if (buffer_.size() > 0) return ReadHeader();
    stream_.expires_after(Seconds(state_.config.idle_timeout_s));
    stream_.async_read_some(buffer_.prepare(4096),
                            [self = shared_from_this()](beast::error_code ec, std::size_t n) {
                              if (ec) return self->DoClose();
                              self->buffer_.commit(n);
                              self->ReadHeader();
                            });
  }

  void ReadHeader() {
    if (shutdown_) return DoClose();
    stream_.expires_after(Seconds(state_.config.request_timeout_s));
    http::async_read_header(stream_, buffer_, *parser_,
                            beast::bind_front_handler(&HttpSession::OnHeader, shared_from_this()));
  }

  void OnHeader(beast::error_code ec, std::size_t) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
        ec == net::error::operation_aborted || ec == net::error::connection_reset ||
        ec == net::error::eof || ec == http::error::partial_message) {
      // Truncated or too slow: nobody is waiting for an answer (a timed-out client may be, but
      // the stream position is unknown); log it at debug and reclaim the connection.
      if (ec == beast::error::timeout) {
        state_.log.Debug("request timed out", {{"peer", peer_}});
      }
      return DoClose();
    }
    busy_ = true;
    origin_.clear();
    started_ = std::chrono::steady_clock::now();
    auto& req = parser_->get();
    head_ = req.method() == http::verb::head;  // a refusal of a HEAD has no body either
    request_id_ = ResolveRequestId(Sv(req["X-Request-Id"]));
    method_ = LogSafe(Sv(req.method_string()), 32);
    target_ = LogSafe(RedactTarget(Sv(req.target())));  // never a key, nor raw bytes, in logs
    client_ = ClientAddress(peer_ip_, Sv(req["X-Forwarded-For"]), state_.trusted_proxies);
    if (ec == http::error::body_limit) {
      return Fail(413, "the body exceeds " + std::to_string(api::kMaxBodyBytes) + " bytes");
    }
    if (ec) return Fail(ec == http::error::header_limit ? 431 : 400, ec.message());
    if (EdgeVerdict v = CheckHead(req); v.status != 0) {
      return Fail(v.status, v.detail, v.status == 421 ? "refused" : "unmatched");
    }
    if (const auto length = parser_->content_length(); length && *length > api::kMaxBodyBytes) {
      return Fail(413, "the body exceeds " + std::to_string(api::kMaxBodyBytes) + " bytes");
    }
    if (beast::iequals(req[http::field::expect], "100-continue")) {
      auto cont = std::make_shared<http::response<http::empty_body>>(http::status::continue_,
                                                                     req.version());
      http::async_write(stream_, *cont,
                        [self = shared_from_this(), cont](beast::error_code wec, std::size_t) {
                          if (wec) return self->DoClose();
                          self->ReadBody();
                        });
      return;
    }
    ReadBody();
  }

  void ReadBody() {
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&HttpSession::OnBody, shared_from_this()));
  }

  void OnBody(beast::error_code ec, std::size_t) {
    if (ec == http::error::body_limit) {
      return Fail(413, "the body exceeds " + std::to_string(api::kMaxBodyBytes) + " bytes");
    }
    if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
        ec == net::error::operation_aborted || ec == net::error::connection_reset ||
        ec == net::error::eof || ec == http::error::partial_message) {
      return DoClose();
    }
    if (ec) return Fail(400, ec.message());
    Handle(parser_->release());
  }

  // A request that cannot be parsed, or is refused on its head: answer and close, since the
  // stream position is unknown (its body is never read).
  void Fail(int status, const std::string& detail, std::string route = "unmatched") {
    HttpResponse r = Router::ProblemResponse(api::MakeProblem(status, detail));
    r.route = std::move(route);
    close_after_ = true;
    Send(std::move(r), 11, false);
  }

  bool IsTrustedProxy(std::string_view ip) const {
    return std::find(state_.trusted_proxies.begin(), state_.trusted_proxies.end(), ip) !=
           state_.trusted_proxies.end();
  }

  // The checks on the head alone, before the body is read (http_policy.h): the framing
  // (Transfer-Encoding, RFC 9112 §6), the Host count and the Host allow-list (--allowed-hosts;
  // /livez and /readyz are exempt: health checkers address the pod by its IP).
  EdgeVerdict CheckHead(const http::request<http::string_body>& req) {
    std::vector<std::string_view> te;
    std::vector<std::string_view> hosts;
    for (const auto& f : req) {
      if (f.name() == http::field::transfer_encoding) te.push_back(Sv(f.value()));
      if (f.name() == http::field::host) hosts.push_back(Sv(f.value()));
    }
    const bool content_length = req.find(http::field::content_length) != req.end();
    EdgeVerdict v = CheckTransferEncoding(req.version(), te, content_length);
    if (v.status == 0) v = state_.security.hosts().Check(req.version(), hosts);
    if (v.status == 421) {
      const std::string_view target = Sv(req.target());
      const std::string_view path = target.substr(0, target.find('?'));
      if (path == "/livez" || path == "/readyz") return {};
      state_.metrics.host_refused_total.fetch_add(1, std::memory_order_relaxed);
    } else if (v.status != 0) {
      state_.metrics.framing_refused_total.fetch_add(1, std::memory_order_relaxed);
    }
    return v;
  }

  // The edge checks of http_policy.h, before the router: rate limit, start-up, CORS
  // preflight, cross-origin mutations, WebSocket Origin, keys. Returns the refusal, if any.
  std::optional<HttpResponse> Refuse(const http::request<http::string_body>& req,
                                     std::string_view path, bool upgrade) {
    const std::string_view method = Sv(req.method_string());
    const std::string_view origin = Sv(req[http::field::origin]);
    const std::string_view host = Sv(req[http::field::host]);
    const bool probe = path == "/livez" || path == "/readyz";
    auto problem = [](int status, std::string detail) {
      return Router::ProblemResponse(api::MakeProblem(status, std::move(detail)));
    };
    if (state_.rate_limiter.enabled() && !probe) {
      double retry_s = 1;
      if (!state_.rate_limiter.Allow(client_, SteadyNowNs(), &retry_s)) {
        state_.metrics.rate_limited_total.fetch_add(1, std::memory_order_relaxed);
        HttpResponse r = problem(429, "more than " + std::to_string(state_.config.rate_limit_rps) +
                                          " requests per second from " + client_ +
                                          " (--rate-limit-rps); slow down");
        r.headers.emplace_back(
            "Retry-After", std::to_string(std::max<int64_t>(1, std::llround(std::ceil(retry_s)))));
        return r;
      }
    }
    const bool api = path == "/api" || StartsWith(path, "/api/") || StartsWith(path, "/signalk/");
    if (api && !state_.started.load()) {
      HttpResponse r = problem(503, "starting: restoring twins from the snapshot");
      r.headers.emplace_back("Retry-After", "1");
      return r;
    }
    if (method == "OPTIONS" && !origin.empty() &&
        !req[http::field::access_control_request_method].empty()) {
      if (!state_.security.CorsOriginAllowed(origin)) {
        state_.metrics.origin_refused_total.fetch_add(1, std::memory_order_relaxed);
        return problem(403, "cross-origin requests from " + std::string(origin) +
                                " are not allowed (--cors-origins)");
      }
      HttpResponse r;
      r.status = 204;
      r.headers = state_.security.PreflightHeaders(origin);
      r.route = "preflight";
      return r;
    }
    const Access access = AccessFor(method, path);
    if (upgrade) {
      if (!state_.security.WebSocketOriginAllowed(origin, host)) {
        state_.metrics.origin_refused_total.fetch_add(1, std::memory_order_relaxed);
        return problem(403, "WebSocket connections from Origin " + std::string(origin) +
                                " are not allowed (--allowed-origins)");
      }
    } else if (access == Access::kWrite && !origin.empty() &&
               !state_.security.SameOrigin(origin, host) &&
               !state_.security.CorsOriginAllowed(origin)) {
      state_.metrics.origin_refused_total.fetch_add(1, std::memory_order_relaxed);
      return problem(403, "cross-origin requests from " + std::string(origin) +
                              " are not allowed (--cors-origins)");
    }
    std::optional<std::string> token;
    if (upgrade) token = AccessToken(Sv(req.target()));
    const AuthOutcome auth =
        state_.security.Authorize(access, Sv(req[http::field::authorization]),
                                  token ? std::optional<std::string_view>(*token) : std::nullopt);
    if (auth.status != 0) {
      state_.metrics.auth_refused_total.fetch_add(1, std::memory_order_relaxed);
      HttpResponse r = problem(auth.status, auth.detail);
      r.headers.emplace_back("WWW-Authenticate", auth.www_authenticate);
      return r;
    }
    return std::nullopt;
  }

  void Handle(http::request<http::string_body>&& req) {
    HttpRequest request;
    request.method = std::string(req.method_string());
    // HEAD is GET without the body (RFC 9110 §9.3.2): routed as GET, the answer's headers kept.
    head_ = request.method == "HEAD";
    if (head_) request.method = "GET";
    request.target = std::string(req.target());
    request.content_type = std::string(req[http::field::content_type]);
    request.accept = std::string(req[http::field::accept]);
    request.twin_id_header = std::string(req["X-Twin-Id"]);
    request.host = std::string(req[http::field::host]);
    if (beast::iequals(req["X-Forwarded-Proto"], "https") && IsTrustedProxy(peer_ip_)) {
      request.scheme = "https";
    }
    const unsigned version = req.version();
    const bool keep_alive = req.keep_alive();
    origin_ = std::string(req[http::field::origin]);
    const std::string_view target_sv = request.target;
    const std::string path(target_sv.substr(0, target_sv.find('?')));
    const bool upgrade = beast::websocket::is_upgrade(req);

    if (auto refused = Refuse(req, path, upgrade)) {
      if (refused->route == "unmatched") refused->route = "refused";
      if (upgrade) close_after_ = true;
      return Send(std::move(*refused), version, keep_alive);
    }

    if (upgrade) {
      auto resolved = state_.router.ResolveStream(request);
      if (auto* target = std::get_if<StreamTarget>(&resolved)) {
        state_.metrics.CountRequest("GET", std::string(api::RouteFor(target->route).path), 101);
        if (target->route == api::RouteId::kSignalKStream) {
          StartSignalKSession(std::move(stream_), std::move(req), std::move(*target), state_,
                              client_ == peer_ip_ ? peer_ : client_, request_id_);
          return;
        }
        StartWebSocketSession(std::move(stream_), std::move(req), std::move(*target), state_,
                              client_ == peer_ip_ ? peer_ : client_, request_id_);
        return;
      }
      close_after_ = true;
      return Send(std::get<HttpResponse>(std::move(resolved)), version, false);
    }
    request.body = std::move(req.body());
    HttpResponse out = state_.router.Handle(request);
    if (out.status == 200 && !head_ && out.route == api::RouteFor(api::RouteId::kNmeaTwin).path) {
      // The NMEA stream takes the connection over (server/nmea_stream.h).
      state_.metrics.CountRequest(method_, out.route, 200);
      NmeaStreamOptions options = NmeaHttpOptions(request, version, origin_, request_id_,
                                                  client_ == peer_ip_ ? peer_ : client_, state_);
      stream_.expires_never();
      return StartNmeaStream(stream_.release_socket(), std::move(options), state_);
    }
    if (out.deferred) {
      auto job = std::move(out.deferred);
      std::string route = out.route;
      if (out.cancel) WatchForHangUp(out.cancel);
      state_.run_blocking(
          [self = shared_from_this(), job = std::move(job), route, version, keep_alive]() mutable {
            HttpResponse answer = job();
            answer.route = route;
            net::post(self->stream_.get_executor(),
                      [self, answer = std::move(answer), version, keep_alive]() mutable {
                        self->watching_ = false;
                        beast::error_code ignored;
                        self->stream_.socket().cancel(ignored);  // the hang-up watch
                        self->Send(std::move(answer), version, keep_alive);
                      });
          });
      return;
    }
    Send(std::move(out), version, keep_alive);
  }

  // While a deferred job runs nothing reads the socket: wait for it to become readable. End of
  // stream or an error there means the client has gone, and the job is told to stop; bytes of a
  // pipelined next request are left for the next read.
  void WatchForHangUp(const std::shared_ptr<std::atomic<bool>>& cancel) {
    watching_ = true;
    stream_.socket().async_wait(
        tcp::socket::wait_read, [self = shared_from_this(), cancel](beast::error_code ec) {
          if (!self->watching_ || ec == net::error::operation_aborted) return;
          char byte;
          const ssize_t n =
              ::recv(self->stream_.socket().native_handle(), &byte, 1, MSG_PEEK | MSG_DONTWAIT);
          if (ec || n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) {
            cancel->store(true);
          }
        });
  }

  // Reserves the answer's bytes in the server-wide budget (--max-answer-bytes) until it is
  // written; an answer that does not fit becomes a 503 (the built body is freed at once).
  std::shared_ptr<QueuedBytes> Reserve(HttpResponse& out) {
    auto& queued = state_.metrics.http_answer_bytes_queued;
    auto bytes = [&] { return head_ ? int64_t{0} : static_cast<int64_t>(out.body.size()); };
    int64_t n = bytes();
    const int64_t before = queued.fetch_add(n);
    if (n > 0 && before + n > state_.config.max_answer_bytes) {
      queued.fetch_sub(n);
      state_.metrics.http_answers_refused_total.fetch_add(1, std::memory_order_relaxed);
      std::string route = std::move(out.route);
      out = Router::ProblemResponse(api::MakeProblem(
          503, "the server holds " + std::to_string(before) +
                   " bytes of answers its clients have not read yet; this one (" +
                   std::to_string(n) + " bytes) would pass --max-answer-bytes (" +
                   std::to_string(state_.config.max_answer_bytes) + "); retry shortly"));
      out.route = std::move(route);
      out.headers.emplace_back("Retry-After", "1");
      n = bytes();
      queued.fetch_add(n);
    }
    auto& most = state_.metrics.http_answer_bytes_queued_max;
    for (int64_t seen = most.load(); n > seen && !most.compare_exchange_weak(seen, n);) {
    }
    return std::make_shared<QueuedBytes>(queued, n);
  }

  void Send(HttpResponse out, unsigned version, bool keep_alive) {
    const bool keep = keep_alive && !close_after_ && !shutdown_ && !state_.draining.load();
    std::shared_ptr<QueuedBytes> reserved = Reserve(out);
    reserved->hold = std::move(out.hold);
    auto res = std::make_shared<http::response<http::string_body>>();
    res->version(version);
    res->result(static_cast<unsigned>(out.status));
    res->set(http::field::server, "shiptwin-server");
    res->set("X-Request-Id", request_id_);
    res->set("X-Content-Type-Options", "nosniff");
    if (!out.content_type.empty()) res->set(http::field::content_type, out.content_type);
    for (auto& [name, value] : out.headers) {
      if (beast::iequals(name, "Allow")) value = AllowWithHead(value);
      res->set(name, value);
    }
    if (out.route == "static") {
      for (const auto& [name, value] : DashboardSecurityHeaders()) res->set(name, value);
    }
    if (!origin_.empty() && out.route != "preflight") {
      for (const auto& [name, value] : state_.security.CorsHeaders(origin_)) res->set(name, value);
    }
    res->body() = std::move(out.body);
    res->keep_alive(keep);
    res->prepare_payload();

    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
    state_.metrics.CountRequest(method_, out.route, out.status);
    state_.metrics.http_request_duration.Observe(seconds);
    const LogLevel level = IsProbe(out.route) && out.status < 400 ? LogLevel::kDebug
                           : out.status >= 500                    ? LogLevel::kError
                                                                  : LogLevel::kInfo;
    state_.log.Log(level, "request",
                   {{"request_id", request_id_},
                    {"method", method_},
                    {"target", target_},
                    {"route", out.route},
                    {"status", out.status},
                    {"duration_ms", seconds * 1e3},
                    {"peer", peer_},
                    {"client", client_}});

    // A client that does not read its answer within --request-timeout-s is closed (the
    // deadline covers the whole write, not each chunk of it).
    stream_.expires_after(Seconds(state_.config.request_timeout_s));
    if (head_) {
      const auto length = res->body().size();
      auto head = std::make_shared<http::response<http::empty_body>>(std::move(res->base()));
      head->content_length(length);
      return Write(std::move(head), std::move(reserved), keep);
    }
    Write(std::move(res), std::move(reserved), keep);
  }

  template <class Message>
  void Write(std::shared_ptr<Message> res, std::shared_ptr<QueuedBytes> reserved, bool keep) {
    http::async_write(stream_, *res,
                      [self = shared_from_this(), res, reserved = std::move(reserved), keep](
                          beast::error_code ec, std::size_t) mutable {
                        reserved.reset();  // written (or given up): the bytes are freed
                        if (ec || !keep) return self->DoClose();
                        self->DoRead();
                      });
  }

  void DoClose() {
    busy_ = false;
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.close();
  }

  TcpStream stream_;
  ServerState& state_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::string peer_;     // ip:port
  std::string peer_ip_;  // ip
  std::string client_;   // the client's address (X-Forwarded-For from a trusted proxy)
  std::string origin_;   // Origin of the request being answered
  std::string request_id_;
  std::string method_;
  std::string target_;
  std::chrono::steady_clock::time_point started_;
  uint64_t tracker_id_ = 0;
  bool busy_ = false;
  bool shutdown_ = false;
  bool close_after_ = false;
  bool watching_ = false;  // a hang-up watch is pending (WatchForHangUp)
  bool head_ = false;      // the request being answered is a HEAD
};

}  // namespace

void StartHttpSession(StrandSocket&& socket, ServerState& state) {
  std::make_shared<HttpSession>(std::move(socket), state)->Run();
}

}  // namespace shiptwin::server
