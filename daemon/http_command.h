// SPDX-License-Identifier: Apache-2.0
// Commands from the live page: POST /api/command, authenticated like a signed LCM command
// (HMAC-SHA256, timestamp window, nonce against replay, checked by the same Verifier), and the
// mailbox that carries them from the HTTP request threads to plumbd's main loop.
//
// The request: body {"command": "start"|"stop"|"solve"|"reset", "argument": "<text>" (optional),
// "time_ms": <ms since the epoch>, "nonce": "<32 hex digits, random>"}, headers
// `X-Plumb-Key-Id: <id of the HTTP key>` and `X-Plumb-Mac: <64 hex digits>` = HMAC-SHA256 with
// the HTTP key of "plumb-http-command-v1\0" followed by the body's bytes as sent. The HTTP key
// is derived from the command key (security.key_file): HMAC-SHA256(key, "plumb-http-command-
// key-v1"), so a browser that holds it (the page keeps it in sessionStorage) can command this
// daemon over HTTP but cannot sign LCM commands or observations.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "daemon/lcm_messages.h"
#include "daemon/signed_message.h"

namespace plumb::plumbd {

constexpr char kHttpKeyIdHeader[] = "X-Plumb-Key-Id";
constexpr char kHttpMacHeader[] = "X-Plumb-Mac";

// The key that authenticates POST /api/command, derived from the command key.
HmacKey DeriveHttpKey(const HmacKey& command_key);

// The bytes the MAC of a POST /api/command covers.
std::vector<uint8_t> HttpMacInput(const std::string& body);

struct HttpCommandRequest {
  std::string key_id;   // X-Plumb-Key-Id.
  std::string mac_hex;  // X-Plumb-Mac.
  std::string body;
};

struct HttpReply {
  int status = 200;
  std::string json;  // {"ok": bool, "reply" | "refused" + "why": text}.
};
HttpReply HttpRefusal(int status, const std::string& refused, const std::string& why);

struct AuthenticatedCommand {
  std::optional<command_t> command;  // Set when accepted.
  Refusal refusal = Refusal::kNone;  // Why not, for the status counters (kMalformed: a 400).
  std::string why;                   // Its reason, for the warning.
  HttpReply reply;                   // The answer when refused.
};

// Parses and authenticates a POST /api/command with `verifier` (whose key is the HTTP key) at
// `now_ns`: a malformed body or header is a 400 naming the problem, a failed check a 403 naming
// the refusal (wrong key, bad signature, stale, replayed). The command's request_id is its
// time_ms. Only the thread that owns `verifier` may call it.
AuthenticatedCommand AuthenticateHttpCommand(const HttpCommandRequest& request, Verifier* verifier,
                                             int64_t now_ns);

// Carries requests from the HTTP request threads to the main loop and its answers back.
class HttpCommandMailbox {
 public:
  // `wake` makes the main loop call Serve() soon (any thread).
  explicit HttpCommandMailbox(std::function<void()> wake) : wake_(std::move(wake)) {}

  // Any thread: queues the request, wakes the main loop and waits for its answer; a 503 when
  // none came within `timeout` (the command may still be applied) or the mailbox is closed.
  HttpReply Submit(HttpCommandRequest request, std::chrono::milliseconds timeout);
  // The main loop: answers every queued request with `handle`.
  void Serve(const std::function<HttpReply(const HttpCommandRequest&)>& handle);
  // The main loop, before the server stops: refuses what is queued and every later request.
  void Close();

 private:
  struct Slot {
    HttpCommandRequest request;
    std::optional<HttpReply> reply;
  };
  std::function<void()> wake_;
  std::mutex mutex_;
  std::condition_variable answered_;
  std::deque<std::shared_ptr<Slot>> pending_;
  bool closed_ = false;
};

}  // namespace plumb::plumbd
