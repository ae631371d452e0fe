// The connection types every session uses: a socket and a Beast stream whose executor is the
// connection's strand as its concrete type. Beast's tcp_stream type-erases its executor
// (any_io_executor), and Boost 1.74's any_executor allocates whenever it is made from a strand,
// which the WebSocket write path did about five times per delivered frame (heaptrack;
// docs/performance.md, fan-out). With the concrete strand no copy allocates.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core/tcp_stream.hpp>

namespace shiptwin::server {

using StrandExecutor = boost::asio::strand<boost::asio::io_context::executor_type>;
using StrandSocket = boost::asio::basic_stream_socket<boost::asio::ip::tcp, StrandExecutor>;
using TcpStream = boost::beast::basic_stream<boost::asio::ip::tcp, StrandExecutor>;

}  // namespace shiptwin::server
