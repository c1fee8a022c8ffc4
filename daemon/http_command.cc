// SPDX-License-Identifier: Apache-2.0
// POST /api/command: the HTTP key, the parsing and authentication of a request, the mailbox to
// the main loop.
#include "daemon/http_command.h"

#include <nlohmann/json.hpp>

namespace plumb::plumbd {
namespace {

constexpr char kHttpMacContext[] = "plumb-http-command-v1";      // With its NUL.
constexpr char kHttpKeyContext[] = "plumb-http-command-key-v1";  // Without.

// `hex` of exactly `n` bytes into `out`; false when it is not.
bool ParseHex(const std::string& hex, size_t n, uint8_t* out) {
  if (hex.size() != 2 * n) return false;
  auto digit = [](char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  for (size_t i = 0; i < n; ++i) {
    const int hi = digit(hex[2 * i]);
    const int lo = digit(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) return false;
    out[i] = static_cast<uint8_t>(hi * 16 + lo);
  }
  return true;
}

AuthenticatedCommand Malformed(const std::string& why) {
  AuthenticatedCommand a;
  a.refusal = Refusal::kMalformed;
  a.why = why;
  a.reply = HttpRefusal(400, "malformed", why);
  return a;
}

}  // namespace

HmacKey DeriveHttpKey(const HmacKey& command_key) {
  std::vector<uint8_t> derived(kMacBytes);
  const std::string text = kHttpKeyContext;
  const std::vector<uint8_t> context(text.begin(), text.end());
  // HMAC-SHA256 fails only without memory; an all-zero key then matches no browser's.
  if (!ComputeMac(command_key, context, derived.data())) derived.assign(kMacBytes, 0);
  return MakeKey(std::move(derived));
}

std::vector<uint8_t> HttpMacInput(const std::string& body) {
  const std::string context(kHttpMacContext, sizeof(kHttpMacContext));  // With its NUL.
  std::vector<uint8_t> in(context.begin(), context.end());
  in.insert(in.end(), body.begin(), body.end());
  return in;
}

HttpReply HttpRefusal(int status, const std::string& refused, const std::string& why) {
  const nlohmann::json j = {{"ok", false}, {"refused", refused}, {"why", why}};
  return HttpReply{status, j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)};
}

AuthenticatedCommand AuthenticateHttpCommand(const HttpCommandRequest& request, Verifier* verifier,
                                             int64_t now_ns) {
  uint8_t mac[kMacBytes];
  if (!ParseHex(request.mac_hex, kMacBytes, mac)) {
    return Malformed(std::string("header ") + kHttpMacHeader + " must be 64 hex digits");
  }
  const nlohmann::json j = nlohmann::json::parse(request.body, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return Malformed("the body is not a JSON object");
  auto string_field = [&j](const char* key) -> std::optional<std::string> {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_string()) return std::nullopt;
    return it->get<std::string>();
  };
  const std::optional<std::string> name = string_field("command");
  const std::optional<std::string> nonce_hex = string_field("nonce");
  const auto time = j.find("time_ms");
  if (!name) return Malformed("\"command\" (start, stop, solve or reset) is missing");
  uint8_t nonce[kNonceBytes];
  if (!nonce_hex || !ParseHex(*nonce_hex, kNonceBytes, nonce)) {
    return Malformed("\"nonce\" must be 32 hex digits");
  }
  // Whole milliseconds since the epoch, at most 9e12 (year 2255: no overflow in nanoseconds).
  if (time == j.end() || !time->is_number_unsigned() || time->get<uint64_t>() > 9000000000000ULL) {
    return Malformed("\"time_ms\" must be an integer: milliseconds since the epoch");
  }
  const auto time_ms = static_cast<int64_t>(time->get<uint64_t>());
  command_t m;
  m.utime = time_ms * 1000;
  m.request_id = time_ms;
  m.command = ParseCommandName(*name);
  m.argument = string_field("argument").value_or("");
  if (m.command < 0 || m.command == command_t::STATUS) {
    return Malformed("unknown command \"" + name->substr(0, 32) +
                     "\" (start, stop, solve or reset)");
  }
  VerifyResult v = verifier->Authenticate(request.key_id, HttpMacInput(request.body), mac,
                                          time_ms * 1000000, nonce, now_ns, {});
  AuthenticatedCommand a;
  if (v.refusal != Refusal::kNone) {
    a.refusal = v.refusal;
    a.why = v.why;
    a.reply = HttpRefusal(403, RefusalName(v.refusal), v.why);
    return a;
  }
  a.command = std::move(m);
  return a;
}

HttpReply HttpCommandMailbox::Submit(HttpCommandRequest request,
                                     std::chrono::milliseconds timeout) {
  auto slot = std::make_shared<Slot>();
  slot->request = std::move(request);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) return HttpRefusal(503, "unavailable", "plumbd is stopping or reloading");
    pending_.push_back(slot);
  }
  wake_();
  std::unique_lock<std::mutex> lock(mutex_);
  if (!answered_.wait_for(lock, timeout, [&] { return slot->reply.has_value(); })) {
    for (auto it = pending_.begin(); it != pending_.end(); ++it) {
      if (*it == slot) {
        pending_.erase(it);
        return HttpRefusal(503, "unavailable", "plumbd's main loop did not take the command");
      }
    }
    return HttpRefusal(503, "unavailable",
                       "plumbd did not answer in time; the command may have been applied");
  }
  return *slot->reply;
}

void HttpCommandMailbox::Serve(const std::function<HttpReply(const HttpCommandRequest&)>& handle) {
  std::deque<std::shared_ptr<Slot>> taken;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    taken.swap(pending_);
  }
  for (const auto& slot : taken) {
    HttpReply reply = handle(slot->request);
    std::lock_guard<std::mutex> lock(mutex_);
    slot->reply = std::move(reply);
  }
  if (!taken.empty()) answered_.notify_all();
}

void HttpCommandMailbox::Close() {
  std::lock_guard<std::mutex> lock(mutex_);
  closed_ = true;
  for (const auto& slot : pending_) {
    slot->reply = HttpRefusal(503, "unavailable", "plumbd is stopping or reloading");
  }
  pending_.clear();
  answered_.notify_all();
}

}  // namespace plumb::plumbd
