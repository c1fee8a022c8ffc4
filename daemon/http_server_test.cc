// SPDX-License-Identifier: Apache-2.0
// Tests of the live page's request handling without a socket (ServeRawRequests, the HTTP fuzz
// target's entry point): the routes, the read-only refusal, the limits and malformed requests
// answer as the listening server does.
#include "daemon/http_server.h"

#include <gtest/gtest.h>

#include <string>

namespace plumb::plumbd {
namespace {

HttpContent SampleContent() {
  HttpContent c;
  c.page_html = "<html><script>const s = /*PLUMB_INITIAL_STATUS*/null;</script></html>";
  c.status_json = R"({"state":"idle","id":"</script>"})";
  return c;
}

std::string Serve(const std::string& request) {
  return ServeRawRequests(HttpServerOptions{}, SampleContent(), request);
}

TEST(HttpServerTest, RawRequestsGetTheRoutesAnswers) {
  const std::string page = Serve("GET / HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(page.rfind("HTTP/1.1 200", 0), 0u) << page;
  // The status of the moment is inlined, unable to close the script element.
  EXPECT_NE(page.find(R"(const s = {"state":"idle","id":"<\/script>"})"), std::string::npos)
      << page;
  const std::string json = Serve("GET /api/status HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_NE(json.find("application/json"), std::string::npos) << json;
  EXPECT_EQ(Serve("GET /report HTTP/1.1\r\n\r\n").rfind("HTTP/1.1 404", 0), 0u);
  EXPECT_NE(Serve("GET /x HTTP/1.1\r\n\r\n").find("404 not found: /x"), std::string::npos);
  // Two keep-alive requests on one connection: two answers.
  const std::string two =
      Serve("GET /api/status HTTP/1.1\r\n\r\nGET / HTTP/1.1\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(two.find("HTTP/1.1 200"), 0u);
  EXPECT_NE(two.find("HTTP/1.1 200", 1), std::string::npos) << two;
}

TEST(HttpServerTest, RawRequestsOutsideTheContractAreRefused) {
  const std::string post = Serve("POST /api/status HTTP/1.1\r\nContent-Length: 5\r\n\r\nstart");
  EXPECT_EQ(post.rfind("HTTP/1.1 405", 0), 0u) << post;
  EXPECT_NE(post.find("read-only"), std::string::npos);
  // Headers within the library's line limit but over max_request_bytes together: 431; one line
  // over the library's limit: 400 (its own refusal).
  const std::string headers = "X-A: " + std::string(3000, 'a') +
                              "\r\nX-B: " + std::string(3000, 'b') +
                              "\r\nX-C: " + std::string(3000, 'c');
  const std::string big = Serve("GET / HTTP/1.1\r\n" + headers + "\r\n\r\n");
  EXPECT_EQ(big.rfind("HTTP/1.1 431", 0), 0u) << big.substr(0, 200);
  const std::string line = Serve("GET / HTTP/1.1\r\nX: " + std::string(9000, 'a') + "\r\n\r\n");
  EXPECT_EQ(line.rfind("HTTP/1.1 400", 0), 0u) << line.substr(0, 200);
  const std::string body =
      Serve("POST / HTTP/1.1\r\nContent-Length: 20000\r\n\r\n" + std::string(20000, 'b'));
  EXPECT_EQ(body.rfind("HTTP/1.1 413", 0), 0u) << body.substr(0, 200);
  EXPECT_EQ(Serve("GARBAGE\r\n\r\n").rfind("HTTP/1.1 400", 0), 0u);
  EXPECT_EQ(Serve(""), "");  // A client that hangs up at once gets nothing.
}

}  // namespace
}  // namespace plumb::plumbd
