// SPDX-License-Identifier: Apache-2.0
// Tests of POST /api/command (daemon/http_command.h) through the server's own request handling
// (ServeRawRequests): a command signed with the HTTP key is accepted once; replayed, stale,
// forged, wrong-key and malformed ones are refused with the reason; without a key file the page
// has no buttons and every command is refused; the mailbox carries answers between threads.
#include "daemon/http_command.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "daemon/http_server.h"

namespace plumb::plumbd {
namespace {

HmacKey CommandKey(char fill) { return MakeKey(std::vector<uint8_t>(32, fill)); }

// A POST /api/command signed with `http_key`, as the page sends it.
std::string SignedRequest(const HmacKey& http_key, const std::string& body,
                          const std::string& mac_hex = "") {
  uint8_t mac[kMacBytes];
  EXPECT_TRUE(ComputeMac(http_key, HttpMacInput(body), mac));
  return "POST /api/command HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n" +
         std::string(kHttpKeyIdHeader) + ": " + http_key.id + "\r\n" + kHttpMacHeader + ": " +
         (mac_hex.empty() ? HexBytes(mac, kMacBytes) : mac_hex) +
         "\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

std::string Body(const std::string& command, int64_t time_ms, char nonce_fill) {
  return nlohmann::json{
      {"command", command}, {"time_ms", time_ms}, {"nonce", std::string(32, nonce_fill)}}
      .dump();
}

int Code(const std::string& response) {
  return response.size() >= 12 ? std::stoi(response.substr(9, 3)) : 0;
}

class HttpCommandTest : public ::testing::Test {
 protected:
  HttpCommandTest() : verifier_(DeriveHttpKey(CommandKey('k')), VerifierOptions{}) {
    content_.page_html = "<script>const c = /*PLUMB_COMMANDS*/false;</script>";
    options_.command_handler = [this](const HttpCommandRequest& request) {
      AuthenticatedCommand a = AuthenticateHttpCommand(request, &verifier_, now_ns_);
      if (!a.command) return a.reply;
      applied_.push_back(*a.command);
      return HttpReply{200, R"({"ok":true,"reply":"applied"})"};
    };
  }
  std::string Serve(const std::string& request) {
    return ServeRawRequests(options_, content_, request, 1);
  }

  Verifier verifier_;
  HttpServerOptions options_;
  HttpContent content_;
  int64_t now_ns_ = 1700000000000LL * 1000000;
  std::vector<command_t> applied_;
};

TEST_F(HttpCommandTest, ASignedCommandIsAppliedOnceAndEveryOtherIsRefusedWithTheReason) {
  const HmacKey http_key = DeriveHttpKey(CommandKey('k'));
  const int64_t now_ms = now_ns_ / 1000000;
  // The page offers the buttons.
  EXPECT_NE(Serve("GET / HTTP/1.1\r\n\r\n").find("const c = true;"), std::string::npos);

  const std::string start = SignedRequest(http_key, Body("start", now_ms - 2000, 'a'));
  const std::string ok = Serve(start);
  EXPECT_EQ(Code(ok), 200) << ok;
  ASSERT_EQ(applied_.size(), 1u);
  EXPECT_EQ(applied_[0].command, int8_t{command_t::START});
  EXPECT_EQ(applied_[0].request_id, now_ms - 2000);

  struct Case {
    std::string what, request;
    int code;
    std::string reason;
  };
  std::string forged_body = Body("start", now_ms, 'c');
  const std::string forged = SignedRequest(http_key, forged_body);
  const std::string tampered =
      std::string(forged).replace(forged.find("\"start\""), 7, "\"solve\"");
  const std::vector<Case> cases = {
      {"replayed", start, 403, "replayed"},
      {"stale", SignedRequest(http_key, Body("stop", now_ms - 31000, 'b')), 403, "stale"},
      {"ahead", SignedRequest(http_key, Body("stop", now_ms + 31000, 'b')), 403, "stale"},
      {"body changed after signing", tampered, 403, "bad signature"},
      {"MAC of zeros", SignedRequest(http_key, forged_body, std::string(64, '0')), 403,
       "bad signature"},
      // The command key itself is not the HTTP key, nor is another daemon's.
      {"command key", SignedRequest(CommandKey('k'), Body("stop", now_ms, 'd')), 403, "wrong key"},
      {"other key", SignedRequest(DeriveHttpKey(CommandKey('x')), Body("stop", now_ms, 'e')), 403,
       "wrong key"},
      {"no MAC header", "POST /api/command HTTP/1.1\r\nContent-Length: 2\r\n\r\n{}", 400,
       "X-Plumb-Mac"},
      {"not JSON", SignedRequest(http_key, "start"), 400, "not a JSON object"},
      {"unknown command", SignedRequest(http_key, Body("reboot", now_ms, 'f')), 400,
       "unknown command"},
      {"status is no button", SignedRequest(http_key, Body("status", now_ms, 'f')), 400,
       "unknown command"},
      {"short nonce", SignedRequest(http_key, R"({"command":"stop","time_ms":1,"nonce":"ab"})"),
       400, "nonce"},
      {"negative time",
       SignedRequest(http_key,
                     R"({"command":"stop","time_ms":-1,"nonce":")" + std::string(32, 'a') + "\"}"),
       400, "time_ms"},
  };
  for (const Case& c : cases) {
    const std::string r = Serve(c.request);
    EXPECT_EQ(Code(r), c.code) << c.what << ": " << r;
    EXPECT_NE(r.find(c.reason), std::string::npos) << c.what << ": " << r;
  }
  EXPECT_EQ(applied_.size(), 1u);  // None of them was applied.
  // A fresh nonce in the window is accepted again.
  EXPECT_EQ(Code(Serve(SignedRequest(http_key, Body("stop", now_ms + 1000, '9')))), 200);
  EXPECT_EQ(applied_.size(), 2u);
}

TEST_F(HttpCommandTest, WithoutAKeyFileThePageHasNoButtonsAndCommandsAreRefused) {
  options_.command_handler = nullptr;
  const std::string page = Serve("GET / HTTP/1.1\r\n\r\n");
  EXPECT_NE(page.find("const c = /*PLUMB_COMMANDS*/false;"), std::string::npos) << page;
  const std::string r = Serve(SignedRequest(DeriveHttpKey(CommandKey('k')), Body("start", 1, 'a')));
  EXPECT_EQ(Code(r), 403) << r;
  EXPECT_NE(r.find("no security.key_file"), std::string::npos) << r;
  EXPECT_TRUE(applied_.empty());
  // Other paths and methods stay refused as before.
  EXPECT_EQ(Code(Serve("POST /api/status HTTP/1.1\r\nContent-Length: 0\r\n\r\n")), 405);
}

TEST(HttpCommandMailboxTest, AnswersComeFromTheServingThreadAndCloseRefusesTheRest) {
  HttpCommandMailbox mailbox([] {});
  std::atomic<bool> stop{false};
  std::thread main_loop([&] {
    while (!stop) {
      mailbox.Serve([](const HttpCommandRequest& r) { return HttpReply{200, "answer " + r.body}; });
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  const HttpReply a = mailbox.Submit(HttpCommandRequest{"", "", "1"}, std::chrono::seconds(5));
  EXPECT_EQ(a.status, 200);
  EXPECT_EQ(a.json, "answer 1");
  stop = true;
  main_loop.join();
  // Nobody serves: a 503 after the timeout; closed: a 503 at once.
  EXPECT_EQ(mailbox.Submit(HttpCommandRequest{}, std::chrono::milliseconds(20)).status, 503);
  mailbox.Close();
  const HttpReply closed = mailbox.Submit(HttpCommandRequest{}, std::chrono::seconds(5));
  EXPECT_EQ(closed.status, 503);
  EXPECT_NE(closed.json.find("stopping"), std::string::npos);
}

}  // namespace
}  // namespace plumb::plumbd
