// SPDX-License-Identifier: Apache-2.0
// signed_message_t envelopes: HMAC-SHA256 (OpenSSL libcrypto), the key file, replay protection.
#include "daemon/signed_message.h"

#include <fcntl.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>
#include <openssl/sha.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include "daemon/lcm_messages.h"

namespace plumb::plumbd {
namespace {

constexpr char kMacContext[] = "plumb-signed-message-v1";  // With its NUL.

void PutBigEndian(uint64_t v, int bytes, std::vector<uint8_t>* out) {
  for (int i = bytes - 1; i >= 0; --i) out->push_back(static_cast<uint8_t>(v >> (8 * i)));
}

int64_t Fingerprint(const std::vector<uint8_t>& payload) {
  uint64_t f = 0;
  for (size_t i = 0; i < 8 && i < payload.size(); ++i) f = (f << 8) | payload[i];
  return static_cast<int64_t>(f);
}

// The path of a key file, with "$CREDENTIALS_DIRECTORY/" taken from the environment.
StatusOr<std::string> ResolveKeyPath(const std::string& path) {
  const std::string prefix = "$CREDENTIALS_DIRECTORY/";
  if (path.rfind(prefix, 0) != 0) return path;
  const char* dir = std::getenv("CREDENTIALS_DIRECTORY");
  if (dir == nullptr || *dir == '\0') {
    return FailedPrecondition("key file " + path +
                              ": $CREDENTIALS_DIRECTORY is not set (LoadCredential= in the unit "
                              "sets it; outside systemd name the file itself)");
  }
  return std::string(dir) + "/" + path.substr(prefix.size());
}

}  // namespace

std::string HexBytes(const uint8_t* p, size_t n) {
  static const char kDigits[] = "0123456789abcdef";
  std::string s;
  for (size_t i = 0; i < n; ++i) {
    s += kDigits[p[i] >> 4];
    s += kDigits[p[i] & 15];
  }
  return s;
}

bool ComputeMac(const HmacKey& key, const std::vector<uint8_t>& input, uint8_t* mac) {
  unsigned int length = 0;
  const unsigned char* out =
      HMAC(EVP_sha256(), key.bytes.data(), static_cast<int>(key.bytes.size()), input.data(),
           input.size(), mac, &length);
  return out != nullptr && static_cast<int>(length) == kMacBytes;
}

HmacKey MakeKey(std::vector<uint8_t> bytes) {
  HmacKey key;
  uint8_t digest[SHA256_DIGEST_LENGTH];
  SHA256(bytes.data(), bytes.size(), digest);
  key.id = HexBytes(digest, 8);
  key.bytes = std::move(bytes);
  return key;
}

StatusOr<HmacKey> RandomKey() {
  std::vector<uint8_t> bytes(32);
  if (RAND_bytes(bytes.data(), static_cast<int>(bytes.size())) != 1) {
    return Internal("RAND_bytes failed: no random key");
  }
  return MakeKey(std::move(bytes));
}

StatusOr<HmacKey> LoadKeyFile(const std::string& configured) {
  PLUMB_ASSIGN_OR_RETURN(const std::string path, ResolveKeyPath(configured));
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
  if (fd < 0) return NotFound("key file " + path + ": " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return InvalidArgument("key file " + path + ": not a regular file");
  }
  if ((st.st_mode & 077) != 0) {
    ::close(fd);
    char mode[8];
    std::snprintf(mode, sizeof(mode), "%04o", static_cast<unsigned>(st.st_mode & 07777));
    return FailedPrecondition("key file " + path + " has mode " + mode +
                              ": group or others may read or write it; refused (chmod 600 " + path +
                              ", owned by the user plumbd runs as)");
  }
  std::vector<uint8_t> bytes(static_cast<size_t>(kMaxKeyBytes) + 1);
  size_t n = 0;
  while (n < bytes.size()) {
    const ssize_t r = ::read(fd, bytes.data() + n, bytes.size() - n);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      return IoError("key file " + path + ": " + why);
    }
    if (r == 0) break;
    n += static_cast<size_t>(r);
  }
  ::close(fd);
  if (n > static_cast<size_t>(kMaxKeyBytes)) {
    return InvalidArgument("key file " + path + ": longer than " + std::to_string(kMaxKeyBytes) +
                           " bytes (is it the right file?)");
  }
  bytes.resize(n);
  while (!bytes.empty() && std::isspace(bytes.back()) != 0) bytes.pop_back();
  if (bytes.size() < static_cast<size_t>(kMinKeyBytes)) {
    return InvalidArgument("key file " + path + ": " + std::to_string(bytes.size()) +
                           " bytes of key, at least " + std::to_string(kMinKeyBytes) +
                           " needed (make one with `openssl rand -hex 32 > " + path +
                           "; chmod 600 " + path + "`)");
  }
  return MakeKey(std::move(bytes));
}

std::vector<uint8_t> MacInput(const signed_message_t& m) {
  std::vector<uint8_t> in(kMacContext, kMacContext + sizeof(kMacContext));
  in.reserve(in.size() + 48 + m.key_id.size() + m.payload.size());
  PutBigEndian(static_cast<uint64_t>(m.type_fingerprint), 8, &in);
  PutBigEndian(static_cast<uint32_t>(m.key_id.size()), 4, &in);
  in.insert(in.end(), m.key_id.begin(), m.key_id.end());
  PutBigEndian(static_cast<uint64_t>(m.timestamp_ns), 8, &in);
  in.insert(in.end(), m.nonce, m.nonce + kNonceBytes);
  PutBigEndian(static_cast<uint32_t>(m.payload_size), 4, &in);
  in.insert(in.end(), m.payload.begin(), m.payload.end());
  return in;
}

StatusOr<std::vector<uint8_t>> SignMessage(const HmacKey& key, const std::vector<uint8_t>& payload,
                                           int64_t timestamp_ns) {
  if (payload.size() < 8 || payload.size() > static_cast<size_t>(kMaxSignedPayload)) {
    return InvalidArgument("a signed payload has 8 to " + std::to_string(kMaxSignedPayload) +
                           " bytes, got " + std::to_string(payload.size()));
  }
  signed_message_t m;
  m.type_fingerprint = Fingerprint(payload);
  m.key_id = key.id;
  m.timestamp_ns = timestamp_ns;
  if (RAND_bytes(m.nonce, static_cast<int>(kNonceBytes)) != 1) {
    return Internal("RAND_bytes failed: no nonce");
  }
  m.payload_size = static_cast<int32_t>(payload.size());
  m.payload = payload;
  if (!ComputeMac(key, MacInput(m), m.mac)) return Internal("HMAC-SHA256 failed");
  return Encode(m);
}

const char* RefusalName(Refusal r) {
  switch (r) {
    case Refusal::kNone:
      return "accepted";
    case Refusal::kUnsigned:
      return "unsigned";
    case Refusal::kBadSignature:
      return "bad signature";
    case Refusal::kWrongKey:
      return "wrong key";
    case Refusal::kReplayed:
      return "replayed";
    case Refusal::kStale:
      return "stale";
    case Refusal::kMalformed:
      return "malformed";
  }
  return "?";
}

Status VerifierOptions::Check() const {
  if (!(replay_window_s > 0 && replay_window_s <= 3600)) {
    return InvalidArgument("replay_window_s must be in (0, 3600] s, got " +
                           std::to_string(replay_window_s));
  }
  if (nonce_cache_size < 16 || nonce_cache_size > 10000000) {
    return InvalidArgument("nonce_cache_size must be in [16, 10000000], got " +
                           std::to_string(nonce_cache_size));
  }
  return Status::Ok();
}

Verifier::Verifier(HmacKey key, VerifierOptions options)
    : key_(std::move(key)), options_(options) {}

VerifyResult Verifier::Verify(const void* data, int size, int64_t expected_fingerprint,
                              int64_t now_ns) {
  VerifyResult r;
  auto refuse = [&r](Refusal why, std::string text) {
    r.refusal = why;
    r.why = std::move(text);
    return r;
  };
  auto m = DecodeSignedMessage(data, size);
  if (!m.ok()) return refuse(Refusal::kMalformed, m.status().message());
  if (m->type_fingerprint != expected_fingerprint ||
      Fingerprint(m->payload) != m->type_fingerprint) {
    return refuse(Refusal::kMalformed,
                  "signed_message_t: the payload is not of the channel's type");
  }
  const std::vector<uint8_t> mac_input = MacInput(*m);  // Before the payload moves.
  return Authenticate(m->key_id, mac_input, m->mac, m->timestamp_ns, m->nonce, now_ns,
                      std::move(m->payload));
}

VerifyResult Verifier::Authenticate(const std::string& key_id,
                                    const std::vector<uint8_t>& mac_input, const uint8_t* mac_in,
                                    int64_t timestamp_ns, const uint8_t* nonce_in, int64_t now_ns,
                                    std::vector<uint8_t> payload) {
  VerifyResult r;
  auto refuse = [&r](Refusal why, std::string text) {
    r.refusal = why;
    r.why = std::move(text);
    return r;
  };
  if (key_id != key_.id) {
    return refuse(Refusal::kWrongKey,
                  "signed with key '" + key_id + "', this daemon's is '" + key_.id + "'");
  }
  uint8_t mac[kMacBytes];
  if (!ComputeMac(key_, mac_input, mac) || CRYPTO_memcmp(mac, mac_in, kMacBytes) != 0) {
    return refuse(Refusal::kBadSignature, "the HMAC does not match (forged or damaged)");
  }
  const double age_s = (static_cast<double>(now_ns) - static_cast<double>(timestamp_ns)) * 1e-9;
  if (std::fabs(age_s) > options_.replay_window_s || timestamp_ns <= floor_ns_) {
    return refuse(Refusal::kStale, "signed " + std::to_string(age_s) +
                                       " s ago, outside the replay window of " +
                                       std::to_string(options_.replay_window_s) + " s");
  }
  std::string nonce(reinterpret_cast<const char*>(nonce_in), kNonceBytes);
  if (nonces_.count(nonce) != 0) return refuse(Refusal::kReplayed, "its nonce was seen before");
  // Forget what the window no longer admits, then the oldest while the cache is full; each
  // forgotten nonce raises the floor.
  const int64_t window_ns = static_cast<int64_t>(options_.replay_window_s * 1e9);
  auto forget_front = [this] {
    floor_ns_ = std::max(floor_ns_, order_.front().timestamp_ns);
    nonces_.erase(order_.front().nonce);
    order_.pop_front();
  };
  while (!order_.empty() && order_.front().timestamp_ns < now_ns - window_ns) forget_front();
  while (static_cast<int>(order_.size()) >= options_.nonce_cache_size) forget_front();
  nonces_.insert(nonce);
  order_.push_back(Seen{timestamp_ns, std::move(nonce)});
  r.payload = std::move(payload);
  return r;
}

int64_t NowNanos() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

}  // namespace plumb::plumbd
