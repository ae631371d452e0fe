// --probe URL: a minimal synchronous HTTP/1.1 GET for container health checks.
#include <chrono>
#include <ostream>
#include <string>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "server/server.h"

namespace shiptwin::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;

int RunProbe(const std::string& url, std::ostream& err) {
  const std::string scheme = "http://";
  if (url.rfind(scheme, 0) != 0) {
    err << "--probe: only http:// URLs, got '" << url << "'\n";
    return 1;
  }
  std::string rest = url.substr(scheme.size());
  const auto slash = rest.find('/');
  const std::string target = slash == std::string::npos ? "/" : rest.substr(slash);
  const std::string authority = rest.substr(0, slash);
  std::string host = authority;
  std::string port = "80";
  if (!authority.empty() && authority.front() == '[') {
    const auto close = authority.find(']');
    host = authority.substr(1, close - 1);
    if (close + 1 < authority.size() && authority[close + 1] == ':') {
      port = authority.substr(close + 2);
    }
  } else if (const auto colon = authority.rfind(':'); colon != std::string::npos) {
    host = authority.substr(0, colon);
    port = authority.substr(colon + 1);
  }
  try {
    net::io_context ioc;
    net::ip::tcp::resolver resolver(ioc);
    beast::tcp_stream stream(ioc);
    stream.expires_after(std::chrono::seconds(5));
    stream.connect(resolver.resolve(host, port));
    http::request<http::empty_body> req(http::verb::get, target, 11);
    req.set(http::field::host, authority);
    req.set(http::field::user_agent, "shiptwin-server --probe");
    http::write(stream, req);
    beast::flat_buffer buffer;
    http::response<http::string_body> res;
    http::read(stream, buffer, res);
    beast::error_code ec;
    stream.socket().shutdown(net::ip::tcp::socket::shutdown_both, ec);
    const unsigned status = res.result_int();
    if (status >= 200 && status < 300) return 0;
    err << "--probe " << url << ": HTTP " << status << "\n";
    return 1;
  } catch (const std::exception& e) {
    err << "--probe " << url << ": " << e.what() << "\n";
    return 1;
  }
}

}  // namespace shiptwin::server
