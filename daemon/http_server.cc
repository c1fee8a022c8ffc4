// SPDX-License-Identifier: Apache-2.0
// The web server of plumbd on cpp-httplib: three GET routes, POST /api/command (handed to the
// command handler, or 403 without one), every other method 405, oversized requests 413/431,
// unknown paths 404; the content is a snapshot under a mutex.
#include "daemon/http_server.h"

#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <mutex>
#include <thread>

#include "solver/io/text_file.h"

namespace plumb::plumbd {
namespace {

// Where the page wants the status of the moment it is served (it paints without waiting for
// its first poll).
constexpr char kInitialStatusMarker[] = "/*PLUMB_INITIAL_STATUS*/null";
// Where the page wants to know whether it may show the command buttons.
constexpr char kCommandsMarker[] = "/*PLUMB_COMMANDS*/false";

// JSON inside a <script> element: "</" would end the element early (a camera id or a warning
// could hold "</script>").
std::string ScriptSafe(const std::string& json) {
  std::string out;
  out.reserve(json.size());
  for (size_t i = 0; i < json.size(); ++i) {
    out += json[i];
    if (json[i] == '<' && i + 1 < json.size() && json[i + 1] == '/') out += '\\';
  }
  return out;
}

void SetText(httplib::Response& res, int status, const std::string& text) {
  res.status = status;
  res.set_content(text + "\n", "text/plain; charset=utf-8");
}

// The library's server with its per-connection request handling (parsing, pre-routing, routes,
// error handler, response writing) callable on any Stream: ServeRawRequests feeds it bytes.
class RawServer : public httplib::Server {
 public:
  using httplib::Server::process_request;
};

// One connection's bytes in, the server's bytes out.
class MemoryStream : public httplib::Stream {
 public:
  explicit MemoryStream(const std::string& in) : in_(in) {}
  bool is_readable() const override { return true; }
  bool is_writable() const override { return true; }
  ssize_t read(char* ptr, size_t size) override {
    const size_t n = std::min(size, in_.size() - pos_);
    std::memcpy(ptr, in_.data() + pos_, n);
    pos_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, size_t size) override {
    out_.append(ptr, size);
    return static_cast<ssize_t>(size);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 40000;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 8470;
  }
  socket_t socket() const override { return INVALID_SOCKET; }
  bool AtEnd() const { return pos_ >= in_.size(); }
  const std::string& out() const { return out_; }

 private:
  const std::string& in_;
  size_t pos_ = 0;
  std::string out_;
};

}  // namespace

Status HttpServerOptions::Check() const {
  if (address.empty()) return InvalidArgument("http.address is empty");
  if (port < 0 || port > 65535) return InvalidArgument("http.port must be in [0, 65535]");
  if (threads < 1) return InvalidArgument("http.threads must be >= 1");
  if (max_request_bytes < 1024) return InvalidArgument("http.max_request_bytes must be >= 1024");
  if (!(timeout_s > 0) || !std::isfinite(timeout_s)) {
    return InvalidArgument("http.timeout_s must be > 0");
  }
  return Status::Ok();
}

class HttpServer::Impl {
 public:
  explicit Impl(const HttpServerOptions& options) : options_(options) {}
  ~Impl() {
    server_.stop();
    if (thread_.joinable()) thread_.join();
  }

  void Configure();
  void Serve() {
    thread_ = std::thread([this] { server_.listen_after_bind(); });
  }

  RawServer server_;
  HttpServerOptions options_;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::shared_ptr<const HttpContent> content_ = std::make_shared<HttpContent>();
  std::atomic<int64_t> requests_{0};
  std::atomic<int64_t> refused_{0};

 private:
  std::shared_ptr<const HttpContent> Content() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return content_;
  }
  void Routes();
};

void HttpServer::Impl::Configure() {
  const auto sec = static_cast<time_t>(options_.timeout_s);
  const auto usec = static_cast<time_t>((options_.timeout_s - static_cast<double>(sec)) * 1e6);
  server_.set_read_timeout(sec, usec);
  server_.set_write_timeout(sec, usec);
  // A polling page keeps its connection; a short keep-alive frees the threads for others.
  server_.set_keep_alive_timeout(2);
  server_.set_keep_alive_max_count(100);
  server_.set_payload_max_length(static_cast<size_t>(options_.max_request_bytes));
  const int threads = options_.threads;
  server_.new_task_queue = [threads] {
    return new httplib::ThreadPool(static_cast<size_t>(threads));
  };
  // Request target and headers together within max_request_bytes (the library's own limit is
  // per line); the body is held to it by set_payload_max_length (413).
  server_.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    size_t bytes = req.method.size() + req.target.size() + req.version.size();
    for (const auto& [key, value] : req.headers) bytes += key.size() + value.size() + 4;
    if (bytes > static_cast<size_t>(options_.max_request_bytes)) {
      SetText(res, 431,
              "431 request headers too large (" + std::to_string(bytes) + " bytes > " +
                  std::to_string(options_.max_request_bytes) + ")");
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  server_.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    if (res.status == 404) {
      SetText(res, 404,
              "404 not found: " + req.path + " (this server has /, /api/status, /report)");
    } else if (res.status == 413) {
      SetText(res, 413, "413 request body too large");
    } else {
      SetText(res, res.status, std::to_string(res.status) + " bad request");
    }
  });
  server_.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, const std::exception_ptr&) {
        SetText(res, 500, "500 internal error");
      });
  server_.set_logger([this](const httplib::Request&, const httplib::Response& res) {
    if (res.status >= 400) {
      ++refused_;
    } else {
      ++requests_;
    }
  });
  Routes();
}

void HttpServer::Impl::Routes() {
  server_.Get("/", [this](const httplib::Request&, httplib::Response& res) {
    const auto c = Content();
    std::string page = c->page_html;
    const size_t at = page.find(kInitialStatusMarker);
    if (at != std::string::npos && !c->status_json.empty()) {
      page.replace(at, sizeof(kInitialStatusMarker) - 1, ScriptSafe(c->status_json));
    }
    const size_t commands = page.find(kCommandsMarker);
    if (commands != std::string::npos && options_.command_handler) {
      page.replace(commands, sizeof(kCommandsMarker) - 1, "true");
    }
    res.set_header("Cache-Control", "no-store");
    res.set_content(page, "text/html; charset=utf-8");
  });
  server_.Get("/api/status", [this](const httplib::Request&, httplib::Response& res) {
    const auto c = Content();
    res.set_header("Cache-Control", "no-store");
    res.set_content(c->status_json.empty() ? "{}" : c->status_json, "application/json");
  });
  server_.Get("/report", [this](const httplib::Request&, httplib::Response& res) {
    const auto c = Content();
    StatusOr<std::string> html =
        c->report_path.empty() ? NotFound("none") : io::ReadTextFile(c->report_path);
    if (!html.ok()) {
      SetText(res, 404,
              c->report_path.empty() ? "404 no report yet: it is written after a solve"
                                     : "404 the report " + c->report_path + " cannot be read");
      return;
    }
    res.set_header("Cache-Control", "no-store");
    res.set_content(*html, "text/html; charset=utf-8");
  });
  server_.Post("/api/command", [this](const httplib::Request& req, httplib::Response& res) {
    HttpReply reply;
    if (!options_.command_handler) {
      reply = HttpRefusal(403, "commands off",
                          "plumbd has no security.key_file: the live page is read-only (commands "
                          "go through plumb ctl)");
    } else {
      reply = options_.command_handler(HttpCommandRequest{
          req.get_header_value(kHttpKeyIdHeader), req.get_header_value(kHttpMacHeader), req.body});
    }
    res.status = reply.status;
    res.set_header("Cache-Control", "no-store");
    res.set_content(reply.json + "\n", "application/json");
  });
  // Read-only otherwise: every other method is refused on every path.
  auto refuse = [](const httplib::Request& req, httplib::Response& res) {
    res.set_header("Allow", "GET, HEAD");
    SetText(res, 405,
            "405 method " + req.method +
                " not allowed: this server is read-only (commands: "
                "POST /api/command)");
  };
  server_.Post(".*", refuse);
  server_.Put(".*", refuse);
  server_.Patch(".*", refuse);
  server_.Delete(".*", refuse);
  server_.Options(".*", refuse);
}

StatusOr<std::unique_ptr<HttpServer>> HttpServer::Start(const HttpServerOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  auto impl = std::make_unique<Impl>(options);
  impl->Configure();
  int port = options.port;
  if (port == 0) {
    port = impl->server_.bind_to_any_port(options.address);
    if (port <= 0) port = -1;
  } else if (!impl->server_.bind_to_port(options.address, port)) {
    port = -1;
  }
  if (port < 0) {
    return Unavailable("http: cannot listen on " + options.address + ":" +
                       std::to_string(options.port) +
                       " (address in use or not of this host; set http.port, or http.enabled: "
                       "false)");
  }
  impl->Serve();
  return std::unique_ptr<HttpServer>(new HttpServer(std::move(impl), port, options.address));
}

HttpServer::HttpServer(std::unique_ptr<Impl> impl, int port, std::string address)
    : impl_(std::move(impl)), port_(port), address_(std::move(address)) {}
HttpServer::~HttpServer() = default;

std::string HttpServer::Url() const {
  return "http://" + address_ + ":" + std::to_string(port_) + "/";
}

void HttpServer::Publish(HttpContent content) {
  auto shared = std::make_shared<const HttpContent>(std::move(content));
  std::lock_guard<std::mutex> lock(impl_->mutex_);
  impl_->content_ = std::move(shared);
}

std::string ServeRawRequests(const HttpServerOptions& options, const HttpContent& content,
                             const std::string& request_bytes, int max_requests) {
  HttpServer::Impl impl(options);
  impl.Configure();
  impl.content_ = std::make_shared<const HttpContent>(content);
  MemoryStream stream(request_bytes);
  bool closed = false;
  for (int i = 0; i < max_requests && !closed && !stream.AtEnd(); ++i) {
    const bool last = i + 1 == max_requests;
    if (!impl.server_.process_request(stream, last, closed, [](httplib::Request&) {})) break;
  }
  return stream.out();
}

HttpCounters HttpServer::counters() const {
  return HttpCounters{impl_->requests_.load(), impl_->refused_.load()};
}

}  // namespace plumb::plumbd
