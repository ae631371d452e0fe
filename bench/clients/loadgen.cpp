// shiptwin-loadgen: the load client of the benchmark suite (scripts/bench.sh, bench/suite.py).
// One thread and one io_context, so its CPU is at most one core and is reported beside the
// server's; it talks only to 127.0.0.1 and every phase stops by itself at a deadline.
//
//   shiptwin-loadgen create --port P --count N [--prefix b] [--conns 8] [--body JSON]
//       PUT /api/v1/twins/<prefix>-<i> for i in [0, N) over `conns` keep-alive connections; "{i}"
//       in the body becomes i (seed, name). Prints {created, failed, statuses, seconds, rate}.
//   shiptwin-loadgen stream --port P --count N [--prefix b] [--mode twin|fleet] [--conns K]
//       [--fanout] [--hz 10] [--warmup-s 3] [--seconds 30] [--stride 1] [--server-pid PID]
//       [--linger-s 0] [--binary]
//       twin:  one per-twin stream (GET /api/v1/twins/{id}/stream?hz=) per twin;
//       fleet: K fleet streams (GET /api/v1/stream) sharing the twins, or with --fanout each
//              subscribing to all N twins (one frame of a twin goes to every connection).
//       --binary offers the subprotocol shiptwin.bin.v1 (a connection the server answers
//              without it fails) and decodes the binary telemetry frames (api/telemetry_binary.h);
//              without it the stream is JSON as before.
//       Counts the telemetry frames received in the window [warmup, warmup + seconds) after
//       every connection is up, the tick -> client latency (receive wall clock minus the frame's
//       tick_wall_unix_ns, same host clock), seq gaps (a jump of more than `stride` seqs), and
//       the CPU of this process and of --server-pid over the same window (/proc/PID/stat).
//       "window-begin" / "window-end" lines on stderr mark the window for the suite.
#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <deque>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <sys/resource.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "api/telemetry_binary.h"

namespace shiptwin::bench {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;

int64_t WallNs() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// CPU seconds (user + system) of this process.
double SelfCpuS() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

// CPU seconds (utime + stime, fields 14 and 15 of /proc/PID/stat) of another process; < 0 when
// unreadable.
double ProcCpuS(int pid) {
  if (pid <= 0) return -1;
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t close = text.rfind(')');  // the command name may contain spaces
  if (close == std::string::npos) return -1;
  std::istringstream rest(text.substr(close + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// Busy and total jiffies of the whole machine (/proc/stat, first line).
std::pair<double, double> MachineJiffies() {
  std::ifstream in("/proc/stat");
  std::string cpu;
  in >> cpu;
  double total = 0, idle = 0, v = 0;
  for (int i = 0; i < 10 && in >> v; ++i) {
    total += v;
    if (i == 3 || i == 4) idle += v;  // idle, iowait
  }
  return {total - idle, total};
}

// Latency histogram in ns: 64 linear buckets below 64 ns, then 64 sub-buckets per power of two
// (bucket width <= 1/64 of its value: quantiles within 1.6 %).
class LogHistogram {
 public:
  void Add(int64_t value) {
    const uint64_t v = value < 0 ? 0 : static_cast<uint64_t>(value);
    ++counts_[Index(v)];
    ++count_;
    max_ = std::max(max_, v);
    sum_ += static_cast<double>(v);
  }
  uint64_t count() const { return count_; }
  double mean() const { return count_ ? sum_ / static_cast<double>(count_) : 0; }
  uint64_t max() const { return max_; }
  // Nearest rank; the bucket's midpoint.
  double Quantile(double q) const {
    if (count_ == 0) return 0;
    const uint64_t rank =
        std::max<uint64_t>(1, static_cast<uint64_t>(std::ceil(q * static_cast<double>(count_))));
    uint64_t seen = 0;
    for (size_t i = 0; i < counts_.size(); ++i) {
      seen += counts_[i];
      if (seen >= rank) return 0.5 * static_cast<double>(Lower(i) + Lower(i + 1));
    }
    return static_cast<double>(max_);
  }

 private:
  static constexpr size_t kSub = 64;
  static size_t Index(uint64_t v) {
    if (v < kSub) return static_cast<size_t>(v);
    const int msb = 63 - __builtin_clzll(v);  // >= 6
    const uint64_t sub = (v >> (msb - 6)) & (kSub - 1);
    return static_cast<size_t>(msb - 5) * kSub + static_cast<size_t>(sub);
  }
  static uint64_t Lower(size_t i) {
    if (i < kSub) return i;
    const size_t group = i / kSub;  // msb = group + 5
    const uint64_t sub = i % kSub;
    return (kSub + sub) << (group - 1);
  }
  std::array<uint64_t, 60 * kSub> counts_{};
  uint64_t count_ = 0;
  uint64_t max_ = 0;
  double sum_ = 0;
};

struct Options {
  std::string command;
  int port = 0;
  int count = 0;
  std::string prefix = "b";
  int conns = 8;
  std::string body = R"({"seed":{i},"sea":{"sea_state":5,"encounter_angle_deg":90}})";
  std::string mode = "twin";
  bool fanout = false;
  double hz = 10;
  double warmup_s = 3;
  double seconds = 30;
  uint64_t stride = 1;
  int server_pid = 0;
  int max_connecting = 256;
  double deadline_s = 0;  // whole-run bound; 0 = derived from the phase
  double linger_s = 0;    // stream: stay connected this long after the window
  bool binary = false;    // stream: negotiate shiptwin.bin.v1
};

tcp::endpoint Loopback(int port) {
  return tcp::endpoint(net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port));
}

std::string TwinId(const Options& o, int i) { return o.prefix + "-" + std::to_string(i); }

// ---------------------------------------------------------------------------------------------
// create

struct CreateRun {
  CreateRun(const Options& o, tcp::endpoint ep) : options(o), endpoint(ep) {}
  const Options& options;
  tcp::endpoint endpoint;
  int next = 0;
  int active = 0;  // connections still working
  int created = 0;
  int failed = 0;
  std::map<int, int> statuses;
  std::string first_error;
};

class Creator : public std::enable_shared_from_this<Creator> {
 public:
  Creator(net::io_context& ioc, CreateRun& run) : stream_(ioc), run_(run) {}

  void Start() {
    ++run_.active;
    stream_.expires_after(std::chrono::seconds(10));
    stream_.async_connect(run_.endpoint, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return self->Fail("connect: " + ec.message(), false);
      self->Next();
    });
  }

 private:
  void Next() {
    if (run_.next >= run_.options.count) {
      beast::error_code ec;
      stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
      --run_.active;
      return;
    }
    const int i = run_.next++;
    std::string body = run_.options.body;
    for (size_t at = body.find("{i}"); at != std::string::npos; at = body.find("{i}", at)) {
      body.replace(at, 3, std::to_string(i));
    }
    req_ = {};
    req_.method(http::verb::put);
    req_.target("/api/v1/twins/" + TwinId(run_.options, i));
    req_.version(11);
    req_.set(http::field::host, "127.0.0.1");
    req_.set(http::field::content_type, "application/json");
    req_.keep_alive(true);
    req_.body() = std::move(body);
    req_.prepare_payload();
    stream_.expires_after(std::chrono::seconds(30));
    http::async_write(stream_, req_, [self = shared_from_this()](beast::error_code ec, size_t) {
      if (ec) return self->Fail("write: " + ec.message());
      self->res_ = {};
      http::async_read(self->stream_, self->buffer_, self->res_,
                       [self](beast::error_code ec2, size_t) {
                         if (ec2) return self->Fail("read: " + ec2.message());
                         const int status = static_cast<int>(self->res_.result_int());
                         ++self->run_.statuses[status];
                         if (status == 201 || status == 200) {
                           ++self->run_.created;
                         } else {
                           ++self->run_.failed;
                           if (self->run_.first_error.empty()) {
                             self->run_.first_error = self->res_.body().substr(0, 300);
                           }
                         }
                         self->Next();
                       });
    });
  }

  // The connection stops; a request it had taken counts as failed.
  void Fail(const std::string& what, bool request_taken = true) {
    if (request_taken) ++run_.failed;
    if (run_.first_error.empty()) run_.first_error = what;
    --run_.active;
  }

  beast::tcp_stream stream_;
  CreateRun& run_;
  beast::flat_buffer buffer_;
  http::request<http::string_body> req_;
  http::response<http::string_body> res_;
};

int RunCreate(const Options& o) {
  net::io_context ioc(1);
  CreateRun run(o, Loopback(o.port));
  const double deadline_s = o.deadline_s > 0 ? o.deadline_s : 60.0 + o.count * 0.01;
  net::steady_timer deadline(ioc,
                             std::chrono::milliseconds(static_cast<int64_t>(deadline_s * 1e3)));
  bool timed_out = false;
  deadline.async_wait([&](beast::error_code ec) {
    if (!ec) {
      timed_out = true;
      ioc.stop();
    }
  });
  const int64_t t0 = SteadyNs();
  const double cpu0 = SelfCpuS();
  const double server_cpu0 = ProcCpuS(o.server_pid);
  std::vector<std::shared_ptr<Creator>> creators;
  for (int c = 0; c < std::max(1, o.conns); ++c) {
    creators.push_back(std::make_shared<Creator>(ioc, run));
    creators.back()->Start();
  }
  // Runs until every connection has finished (the work ran out or it failed), or the deadline.
  while (!timed_out && run.active > 0 && ioc.run_one()) {
  }
  const double seconds = static_cast<double>(SteadyNs() - t0) * 1e-9;
  json statuses = json::object();
  for (const auto& [code, n] : run.statuses) statuses[std::to_string(code)] = n;
  json out = {{"created", run.created},
              {"failed", run.failed},
              {"statuses", statuses},
              {"seconds", seconds},
              {"rate_per_s", seconds > 0 ? run.created / seconds : 0},
              {"timed_out", timed_out},
              {"loadgen_cpu_s", SelfCpuS() - cpu0}};
  if (o.server_pid > 0) out["server_cpu_s"] = ProcCpuS(o.server_pid) - server_cpu0;
  if (!run.first_error.empty()) out["first_error"] = run.first_error;
  std::cout << out.dump() << std::endl;
  return run.created == o.count ? 0 : 1;
}

// ---------------------------------------------------------------------------------------------
// stream

struct TwinTrack {
  uint64_t last_seq = 0;
  uint64_t frames_in_window = 0;
};

struct StreamRun {
  StreamRun(const Options& o, tcp::endpoint ep, net::io_context& io)
      : options(o), endpoint(ep), ioc(io) {}
  const Options& options;
  tcp::endpoint endpoint;
  net::io_context& ioc;
  // Connection set-up.
  std::deque<std::function<void()>> waiting;  // connections not started yet
  int connecting = 0;
  int connected = 0;
  int connect_failed = 0;
  int closed_early = 0;
  std::string first_error;
  int64_t all_connected_ns = 0;
  // Window (steady clock ns); 0 until every connection is up.
  int64_t window_begin_ns = 0;
  int64_t window_end_ns = 0;
  // Counts.
  uint64_t frames_total = 0;
  uint64_t frames_window = 0;
  uint64_t bytes_window = 0;
  uint64_t gaps_window = 0;
  uint64_t missing_window = 0;
  uint64_t hellos = 0, events = 0, errors = 0, others = 0;
  uint64_t malformed = 0;     // binary messages that are not a well-formed telemetry frame
  uint64_t wrong_format = 0;  // telemetry in the other format than the one negotiated
  std::string first_error_message;
  LogHistogram latency;
  std::unordered_map<std::string, TwinTrack> twins;  // by "<conn>/<twin>" in fanout, else id
};

// Reads an unsigned integer after `key` in `msg` (searching from `from`); nullopt if absent.
std::optional<uint64_t> FieldU64(std::string_view msg, std::string_view key, size_t from = 0) {
  const size_t at = msg.find(key, from);
  if (at == std::string_view::npos) return std::nullopt;
  const char* b = msg.data() + at + key.size();
  uint64_t v = 0;
  auto [p, ec] = std::from_chars(b, msg.data() + msg.size(), v);
  if (ec != std::errc()) return std::nullopt;
  return v;
}

class StreamConn : public std::enable_shared_from_this<StreamConn> {
 public:
  StreamConn(StreamRun& run, int index, std::string target, std::vector<std::string> subscribe)
      : run_(run),
        ws_(run.ioc),
        index_(index),
        target_(std::move(target)),
        subscribe_(std::move(subscribe)) {}

  void Start() {
    ++run_.connecting;
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(20));
    beast::get_lowest_layer(ws_).async_connect(run_.endpoint, [self = shared_from_this()](
                                                                  beast::error_code ec) {
      if (ec) return self->SetupFailed("connect: " + ec.message());
      self->ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::client));
      self->ws_.read_message_max(1 << 20);
      if (self->run_.options.binary) {
        self->ws_.set_option(websocket::stream_base::decorator([](websocket::request_type& req) {
          req.set(http::field::sec_websocket_protocol,
                  beast::string_view(api::kStreamProtocolBinary.data(),
                                     api::kStreamProtocolBinary.size()));
        }));
      }
      self->ws_.async_handshake(
          self->upgrade_, "127.0.0.1", self->target_, [self](beast::error_code ec2) {
            if (ec2) return self->SetupFailed("handshake: " + ec2.message());
            const auto field = self->upgrade_[http::field::sec_websocket_protocol];
            const std::string_view selected(field.data(), field.size());
            if (self->run_.options.binary && selected != api::kStreamProtocolBinary) {
              return self->SetupFailed("the server did not select shiptwin.bin.v1");
            }
            beast::get_lowest_layer(self->ws_).expires_never();
            self->SendSubscribe();
          });
    });
  }

 private:
  void SendSubscribe() {
    if (sub_index_ >= subscribe_.size()) {
      Connected();
      return;
    }
    ws_.text(true);
    ws_.async_write(net::buffer(subscribe_[sub_index_]),
                    [self = shared_from_this()](beast::error_code ec, size_t) {
                      if (ec) return self->SetupFailed("subscribe: " + ec.message());
                      ++self->sub_index_;
                      self->SendSubscribe();
                    });
    if (sub_index_ == 0) DoRead();  // read while subscribing (hellos arrive meanwhile)
  }

  void Connected() {
    --run_.connecting;
    ++run_.connected;
    if (subscribe_.empty()) DoRead();
    StartNext(run_);
  }

  void SetupFailed(const std::string& what) {
    --run_.connecting;
    ++run_.connect_failed;
    if (run_.first_error.empty()) run_.first_error = what;
    StartNext(run_);
  }

 public:
  static void StartNext(StreamRun& run) {
    while (!run.waiting.empty() && run.connecting < run.options.max_connecting) {
      auto start = std::move(run.waiting.front());
      run.waiting.pop_front();
      start();
    }
    if (run.waiting.empty() && run.connecting == 0 && run.window_begin_ns == 0) {
      run.all_connected_ns = SteadyNs();
      run.window_begin_ns = run.all_connected_ns + static_cast<int64_t>(run.options.warmup_s * 1e9);
      run.window_end_ns = run.window_begin_ns + static_cast<int64_t>(run.options.seconds * 1e9);
    }
  }

 private:
  void DoRead() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, size_t bytes) {
      if (ec) {
        ++self->run_.closed_early;
        if (self->run_.first_error.empty()) self->run_.first_error = "read: " + ec.message();
        return;
      }
      const auto data = self->buffer_.cdata();
      const std::string_view msg(static_cast<const char*>(data.data()), data.size());
      if (self->ws_.got_binary()) {
        self->HandleBinary(msg, bytes);
      } else {
        self->Handle(msg, bytes);
      }
      self->buffer_.consume(self->buffer_.size());
      self->DoRead();
    });
  }

  // A binary message: with shiptwin.bin.v1, a telemetry frame.
  void HandleBinary(std::string_view msg, size_t bytes) {
    if (!run_.options.binary) {
      ++run_.wrong_format;
      return;
    }
    const auto frame = api::DecodeTelemetryFrameBinary(msg);
    if (!frame) {
      ++run_.malformed;
      return;
    }
    Count(frame->twin, frame->seq, frame->tick_wall_unix_ns, bytes);
  }

  void Handle(std::string_view msg, size_t bytes) {
    static constexpr std::string_view kTelemetry = R"({"type":"telemetry","twin":")";
    if (!msg.starts_with(kTelemetry)) {
      if (msg.find(R"("type":"hello")") != std::string_view::npos) {
        ++run_.hellos;
      } else if (msg.find(R"("type":"event")") != std::string_view::npos) {
        ++run_.events;
      } else if (msg.find(R"("type":"error")") != std::string_view::npos) {
        ++run_.errors;
        if (run_.first_error_message.empty()) run_.first_error_message = msg.substr(0, 300);
      } else {
        ++run_.others;
      }
      return;
    }
    if (run_.options.binary) ++run_.wrong_format;
    const size_t id_end = msg.find('"', kTelemetry.size());
    const std::string_view twin = msg.substr(kTelemetry.size(), id_end - kTelemetry.size());
    const auto seq = FieldU64(msg, R"("seq":)", id_end);
    const size_t tick_at = msg.rfind(R"("tick_wall_unix_ns":)");
    const auto tick_ns = tick_at == std::string_view::npos
                             ? std::nullopt
                             : FieldU64(msg, R"("tick_wall_unix_ns":)", tick_at);
    Count(twin, seq,
          tick_ns ? std::optional<int64_t>(static_cast<int64_t>(*tick_ns)) : std::nullopt, bytes);
  }

  // One telemetry frame of `twin` (either format): window counts, gaps, latency.
  void Count(std::string_view twin, std::optional<uint64_t> seq, std::optional<int64_t> tick_ns,
             size_t bytes) {
    const int64_t now_wall = WallNs();
    const int64_t now = SteadyNs();
    ++run_.frames_total;
    key_.clear();
    if (run_.options.fanout) {
      key_ += std::to_string(index_);
      key_ += '/';
    }
    key_ += twin;
    TwinTrack& t = run_.twins[key_];
    const bool in_window =
        run_.window_begin_ns != 0 && now >= run_.window_begin_ns && now < run_.window_end_ns;
    if (seq && t.last_seq != 0 && *seq > t.last_seq + run_.options.stride && in_window) {
      ++run_.gaps_window;
      run_.missing_window += (*seq - t.last_seq) / run_.options.stride - 1;
    }
    if (seq) t.last_seq = *seq;
    if (!in_window) return;
    ++t.frames_in_window;
    ++run_.frames_window;
    run_.bytes_window += bytes;
    if (tick_ns) run_.latency.Add(now_wall - *tick_ns);
  }

  StreamRun& run_;
  websocket::stream<beast::tcp_stream> ws_;
  int index_;
  std::string target_;
  std::vector<std::string> subscribe_;
  size_t sub_index_ = 0;
  beast::flat_buffer buffer_;
  websocket::response_type upgrade_;  // the 101 (its Sec-WebSocket-Protocol)
  std::string key_;
};

int RunStream(const Options& o) {
  net::io_context ioc(1);
  StreamRun run(o, Loopback(o.port), ioc);
  std::vector<std::shared_ptr<StreamConn>> conns;
  const std::string hz = std::to_string(o.hz);
  auto subscribe_messages = [&](int from, int to) {
    std::vector<std::string> msgs;
    for (int b = from; b < to; b += 500) {
      json ids = json::array();
      for (int i = b; i < std::min(to, b + 500); ++i) ids.push_back(TwinId(o, i));
      msgs.push_back(json{{"op", "subscribe"}, {"twins", ids}, {"hz", o.hz}}.dump());
    }
    return msgs;
  };
  if (o.mode == "twin") {
    for (int i = 0; i < o.count; ++i) {
      conns.push_back(
          std::make_shared<StreamConn>(run, i, "/api/v1/twins/" + TwinId(o, i) + "/stream?hz=" + hz,
                                       std::vector<std::string>{}));
    }
  } else {
    const int k = std::max(1, o.conns);
    for (int c = 0; c < k; ++c) {
      const int from = o.fanout ? 0 : static_cast<int>(static_cast<int64_t>(o.count) * c / k);
      const int to =
          o.fanout ? o.count : static_cast<int>(static_cast<int64_t>(o.count) * (c + 1) / k);
      conns.push_back(std::make_shared<StreamConn>(run, c, "/api/v1/stream?hz=" + hz,
                                                   subscribe_messages(from, to)));
    }
  }
  for (auto& c : conns) run.waiting.push_back([c] { c->Start(); });

  const int64_t t0 = SteadyNs();
  const double setup_bound_s = 30.0 + static_cast<double>(conns.size()) * 0.005;
  const double deadline_s =
      o.deadline_s > 0 ? o.deadline_s : setup_bound_s + o.warmup_s + o.seconds + o.linger_s + 5.0;
  const int64_t deadline_ns = t0 + static_cast<int64_t>(deadline_s * 1e9);
  StreamConn::StartNext(run);

  // Samples CPU at the window's edges from a periodic timer.
  double cpu_begin = 0, cpu_end = 0, srv_begin = 0, srv_end = 0;
  std::pair<double, double> mach_begin{}, mach_end{};
  int64_t sampled_begin_ns = 0, sampled_end_ns = 0;
  bool done = false;
  net::steady_timer tick(ioc);
  std::function<void()> arm = [&] {
    tick.expires_after(std::chrono::milliseconds(5));
    tick.async_wait([&](beast::error_code ec) {
      if (ec) return;
      const int64_t now = SteadyNs();
      if (run.window_begin_ns != 0 && sampled_begin_ns == 0 && now >= run.window_begin_ns) {
        sampled_begin_ns = now;
        cpu_begin = SelfCpuS();
        srv_begin = ProcCpuS(o.server_pid);
        mach_begin = MachineJiffies();
        std::cerr << "window-begin" << std::endl;  // the suite samples the server here
      }
      if (!done && run.window_end_ns != 0 && now >= run.window_end_ns) {
        sampled_end_ns = now;
        cpu_end = SelfCpuS();
        srv_end = ProcCpuS(o.server_pid);
        mach_end = MachineJiffies();
        done = true;
        std::cerr << "window-end" << std::endl;
      }
      // Stay connected (reading, no longer counting) for --linger-s after the window, so the
      // suite's closing sample of the server still sees the subscribers.
      if (done && now >= sampled_end_ns + static_cast<int64_t>(o.linger_s * 1e9)) {
        ioc.stop();
        return;
      }
      if (now >= deadline_ns) {
        ioc.stop();
        return;
      }
      arm();
    });
  };
  arm();
  ioc.run();

  const double window_s =
      done ? static_cast<double>(sampled_end_ns - sampled_begin_ns) * 1e-9 : 0.0;
  uint64_t min_frames = UINT64_MAX, twins_with_frames = 0;
  for (const auto& [key, t] : run.twins) {
    min_frames = std::min(min_frames, t.frames_in_window);
    if (t.frames_in_window > 0) ++twins_with_frames;
  }
  const size_t expected_tracks =
      static_cast<size_t>(o.count) * (o.fanout ? static_cast<size_t>(std::max(1, o.conns)) : 1);
  if (run.twins.size() < expected_tracks) min_frames = 0;
  if (min_frames == UINT64_MAX) min_frames = 0;
  json out = {
      {"mode", o.mode},
      {"fanout", o.fanout},
      {"connections", conns.size()},
      {"connected", run.connected},
      {"connect_failed", run.connect_failed},
      {"closed_early", run.closed_early},
      {"setup_s",
       run.all_connected_ns ? static_cast<double>(run.all_connected_ns - t0) * 1e-9 : -1},
      {"completed", done},
      {"window_s", window_s},
      {"frames_window", run.frames_window},
      {"frames_per_s", window_s > 0 ? static_cast<double>(run.frames_window) / window_s : 0},
      {"bytes_per_s", window_s > 0 ? static_cast<double>(run.bytes_window) / window_s : 0},
      {"bytes_per_frame", run.frames_window > 0 ? static_cast<double>(run.bytes_window) /
                                                      static_cast<double>(run.frames_window)
                                                : 0},
      {"binary", o.binary},
      {"gaps", run.gaps_window},
      {"missing_frames", run.missing_window},
      {"tracks", run.twins.size()},
      {"tracks_expected", expected_tracks},
      {"tracks_with_frames", twins_with_frames},
      {"min_frames_per_track", min_frames},
      {"hellos", run.hellos},
      {"events", run.events},
      {"errors", run.errors},
      {"malformed", run.malformed},
      {"wrong_format", run.wrong_format},
      {"latency_us",
       {{"p50", run.latency.Quantile(0.50) * 1e-3},
        {"p90", run.latency.Quantile(0.90) * 1e-3},
        {"p99", run.latency.Quantile(0.99) * 1e-3},
        {"max", static_cast<double>(run.latency.max()) * 1e-3},
        {"mean", run.latency.mean() * 1e-3},
        {"count", run.latency.count()}}},
  };
  if (done) {
    out["loadgen_cpu_s"] = cpu_end - cpu_begin;
    out["loadgen_cores"] = (cpu_end - cpu_begin) / window_s;
    if (o.server_pid > 0) {
      out["server_cpu_s"] = srv_end - srv_begin;
      out["server_cores"] = (srv_end - srv_begin) / window_s;
    }
    const double total = mach_end.second - mach_begin.second;
    if (total > 0) {
      out["machine_busy_cores"] = (mach_end.first - mach_begin.first) / total *
                                  static_cast<double>(sysconf(_SC_NPROCESSORS_ONLN));
    }
  }
  if (!run.first_error.empty()) out["first_error"] = run.first_error;
  if (!run.first_error_message.empty()) out["first_error_message"] = run.first_error_message;
  std::cout << out.dump() << std::endl;
  return done && run.connect_failed == 0 ? 0 : 1;
}

// ---------------------------------------------------------------------------------------------

const char kUsage[] =
    "usage: shiptwin-loadgen create --port P --count N [--prefix b] [--conns 8] [--body JSON]\n"
    "       shiptwin-loadgen stream --port P --count N [--prefix b] [--mode twin|fleet]\n"
    "                        [--conns K] [--fanout] [--hz 10] [--warmup-s 3] [--seconds 30]\n"
    "                        [--stride 1] [--server-pid PID] [--max-connecting 256]\n"
    "                        [--linger-s 0] [--deadline-s S] [--binary]\n"
    "Talks to 127.0.0.1 only; prints one JSON object.\n";

std::optional<Options> Parse(int argc, char** argv) {
  if (argc < 2) return std::nullopt;
  Options o;
  o.command = argv[1];
  if (o.command != "create" && o.command != "stream") return std::nullopt;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    try {
      if (a == "--port") {
        o.port = std::stoi(value());
      } else if (a == "--count") {
        o.count = std::stoi(value());
      } else if (a == "--prefix") {
        o.prefix = value();
      } else if (a == "--conns") {
        o.conns = std::stoi(value());
      } else if (a == "--body") {
        o.body = value();
      } else if (a == "--mode") {
        o.mode = value();
      } else if (a == "--fanout") {
        o.fanout = true;
      } else if (a == "--binary") {
        o.binary = true;
      } else if (a == "--hz") {
        o.hz = std::stod(value());
      } else if (a == "--warmup-s") {
        o.warmup_s = std::stod(value());
      } else if (a == "--seconds") {
        o.seconds = std::stod(value());
      } else if (a == "--stride") {
        o.stride = std::max<uint64_t>(1, std::stoull(value()));
      } else if (a == "--server-pid") {
        o.server_pid = std::stoi(value());
      } else if (a == "--max-connecting") {
        o.max_connecting = std::max(1, std::stoi(value()));
      } else if (a == "--linger-s") {
        o.linger_s = std::clamp(std::stod(value()), 0.0, 60.0);
      } else if (a == "--deadline-s") {
        o.deadline_s = std::stod(value());
      } else {
        std::cerr << "unknown option " << a << "\n";
        return std::nullopt;
      }
    } catch (const std::exception&) {
      std::cerr << "bad value for " << a << "\n";
      return std::nullopt;
    }
  }
  if (o.port <= 0 || o.port > 65535 || o.count <= 0) return std::nullopt;
  if (o.mode != "twin" && o.mode != "fleet") return std::nullopt;
  if (!(o.seconds > 0 && o.seconds <= 3600 && o.warmup_s >= 0 && o.warmup_s <= 600)) {
    return std::nullopt;
  }
  return o;
}

}  // namespace
}  // namespace shiptwin::bench

int main(int argc, char** argv) {
  const auto options = shiptwin::bench::Parse(argc, argv);
  if (!options) {
    std::cerr << shiptwin::bench::kUsage;
    return 2;
  }
  return options->command == "create" ? shiptwin::bench::RunCreate(*options)
                                      : shiptwin::bench::RunStream(*options);
}
