// SPDX-License-Identifier: Apache-2.0
// plumbd's web server (cpp-httplib): the live page at /, its data at /api/status, the HTML
// report of the last solve at /report, and, only when command authentication is configured,
// authenticated commands at POST /api/command. The request threads serve only what the main
// loop last published with Publish() (under a mutex) and hand commands to the options'
// command_handler; they never touch the daemon's state.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "daemon/http_command.h"
#include "solver/status.h"

namespace plumb::plumbd {

struct HttpServerOptions {
  std::string address = "127.0.0.1";
  int port = 8470;               // 0 = an ephemeral port (see HttpServer::port()).
  int threads = 2;               // Request threads.
  int max_request_bytes = 8192;  // Request target + headers + body.
  double timeout_s = 5.0;        // Read and write timeout of a connection.
  // Answers POST /api/command (daemon/http_command.h) on a request thread; empty = commands
  // are off (no security.key_file): POST /api/command is a 403 saying so and the page shows
  // no buttons.
  std::function<HttpReply(const HttpCommandRequest&)> command_handler;

  Status Check() const;
};

// What the server serves; replaced as a whole by the main loop.
struct HttpContent {
  std::string page_html;    // The live page (/), self-contained.
  std::string status_json;  // /api/status.
  std::string report_path;  // The file served at /report ("" = none yet: 404).
};

struct HttpCounters {
  int64_t requests = 0;  // Answered with 2xx.
  int64_t refused = 0;   // Answered with 4xx (bad method, path, size, malformed).
};

// Serves one connection's raw bytes (up to `max_requests` keep-alive requests) through the
// same cpp-httplib request parsing, limits, routes and error handling as a listening
// HttpServer with these options and this content, without a socket; returns the bytes the
// server wrote. The HTTP fuzz target's entry point (tests/fuzz/http_request_fuzzer.cc). Any
// thread.
std::string ServeRawRequests(const HttpServerOptions& options, const HttpContent& content,
                             const std::string& request_bytes, int max_requests = 8);

class HttpServer {
 public:
  // Binds and starts the request threads. Unavailable (naming the address) when the address
  // cannot be bound.
  static StatusOr<std::unique_ptr<HttpServer>> Start(const HttpServerOptions& options);
  ~HttpServer();  // Stops listening and joins the threads.
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  int port() const { return port_; }
  // "http://<address>:<port>/".
  std::string Url() const;

  // Replaces what is served (thread-safe).
  void Publish(HttpContent content);
  HttpCounters counters() const;

 private:
  class Impl;
  friend std::string ServeRawRequests(const HttpServerOptions&, const HttpContent&,
                                      const std::string&, int);
  explicit HttpServer(std::unique_ptr<Impl> impl, int port, std::string address);
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
  std::string address_;
};

}  // namespace plumb::plumbd
