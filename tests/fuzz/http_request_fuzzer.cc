// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: the bytes of one connection to plumbd's live page (daemon/http_server.h),
// parsed by cpp-httplib and answered by plumbd's limits, routes and error handler exactly as
// the listening server does (ServeRawRequests). Every request gets an answer with a status line;
// the server never answers a non-GET/HEAD method with 2xx: POST /api/command goes through the
// real parsing and authentication (daemon/http_command.h) with a key the input cannot know, so
// a 2xx would be a forged command accepted.
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "daemon/http_command.h"
#include "daemon/http_server.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

const plumb::plumbd::HttpContent& Content() {
  static const plumb::plumbd::HttpContent kContent = [] {
    plumb::plumbd::HttpContent c;
    c.page_html = "<!doctype html><script>const s = /*PLUMB_INITIAL_STATUS*/null;</script>";
    c.status_json = R"({"state":"collecting","cameras":[{"id":"cam0</script>"}]})";
    c.report_path = plumb::fuzz::ScratchDir() + "/report.html";
    const std::string report = "<!doctype html><title>report</title>";
    plumb::fuzz::WriteFile(c.report_path, reinterpret_cast<const uint8_t*>(report.data()),
                           report.size());
    return c;
  }();
  return kContent;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  plumb::fuzz::QuietLogs();
  static plumb::plumbd::Verifier verifier(
      plumb::plumbd::DeriveHttpKey(plumb::plumbd::MakeKey(std::vector<uint8_t>(32, 'k'))),
      plumb::plumbd::VerifierOptions{});
  plumb::plumbd::HttpServerOptions options;
  options.max_request_bytes = 1024;  // The smallest allowed: the limits are reached often.
  options.command_handler = [](const plumb::plumbd::HttpCommandRequest& request) {
    const auto a =
        plumb::plumbd::AuthenticateHttpCommand(request, &verifier, 1700000000000LL * 1000000);
    return a.command ? plumb::plumbd::HttpReply{200, "{}"} : a.reply;
  };
  const std::string in(reinterpret_cast<const char*>(data), size);
  const std::string out = plumb::plumbd::ServeRawRequests(options, Content(), in, 4);
  if (out.empty()) return 0;  // Nothing parsable arrived before the end (the client hung up).
  PLUMB_FUZZ_CHECK(out.size() >= 12 && out.rfind("HTTP/1.1 ", 0) == 0);
  int status = 0;
  for (size_t i = 9; i < 12; ++i) {
    PLUMB_FUZZ_CHECK(out[i] >= '0' && out[i] <= '9');
    status = status * 10 + (out[i] - '0');
  }
  PLUMB_FUZZ_CHECK(status >= 200 && status < 600);
  // Only GET (and HEAD) are served; a request whose method (the request line's first word, as
  // the library splits it: blanks and tabs around it) is another one is refused.
  const size_t start = std::min(in.find_first_not_of(" \t"), in.size());
  const size_t end = std::min(in.find_first_of(" \t\r\n", start), in.size());
  const std::string method = in.substr(start, end - start);
  const bool read_method = method == "GET" || method == "HEAD";
  if (!read_method) PLUMB_FUZZ_CHECK(status >= 400);
  return 0;
}
