// SPDX-License-Identifier: Apache-2.0
// Authentication of LCM messages: signed_message_t envelopes (HMAC-SHA256 with OpenSSL's
// libcrypto over the wrapped message, its type, the key id, a timestamp and a random nonce),
// the key file, and the verifier that refuses forged, replayed, stale and wrong-key envelopes.
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <unordered_set>
#include <vector>

#include "daemon/lcm_messages.h"
#include "solver/status.h"

namespace plumb::plumbd {

constexpr int kMinKeyBytes = 16;
constexpr int kMaxKeyBytes = 4096;
constexpr int kMacBytes = 32;    // HMAC-SHA256.
constexpr int kNonceBytes = 16;  // Random, against replay.

// A shared HMAC key and its id (hex of the first 8 bytes of SHA-256 of the key: names the key
// without revealing it, so that a message of another key is told from a forged one).
struct HmacKey {
  std::string id;
  std::vector<uint8_t> bytes;
};
HmacKey MakeKey(std::vector<uint8_t> bytes);
// 32 random bytes (RAND_bytes): the process-local key of role `all`, whose capture threads
// sign the observations its own solver reads.
StatusOr<HmacKey> RandomKey();
// HMAC-SHA256 of `data` with `key` (kMacBytes into `mac`); false when OpenSSL fails.
bool ComputeMac(const HmacKey& key, const std::vector<uint8_t>& data, uint8_t* mac);
// Lower-case hex of `n` bytes.
std::string HexBytes(const uint8_t* p, size_t n);

// Reads a key file: its bytes, trailing whitespace removed (so that `openssl rand -hex 32 > f`
// makes one), at least kMinKeyBytes. Refused (naming the file and the fix) when it is not a
// regular file or when group or others may read or write it. A path starting with
// "$CREDENTIALS_DIRECTORY/" is taken in systemd's credentials directory (LoadCredential=).
StatusOr<HmacKey> LoadKeyFile(const std::string& path);

// The bytes the MAC covers: "plumb-signed-message-v1\0", type_fingerprint, key_id (int32
// length + bytes), timestamp_ns, nonce, payload_size, payload; integers big-endian.
std::vector<uint8_t> MacInput(const signed_message_t& m);

// Wraps `payload` (an encoded LCM message; its first 8 bytes are its fingerprint) in an
// envelope signed with `key` at `timestamp_ns`, with a fresh random nonce. Encoded.
StatusOr<std::vector<uint8_t>> SignMessage(const HmacKey& key, const std::vector<uint8_t>& payload,
                                           int64_t timestamp_ns);

// Why an LCM message was refused.
enum class Refusal : int8_t {
  kNone,
  kUnsigned,      // Unsigned where only signed messages are accepted (counted by the caller).
  kBadSignature,  // The MAC does not match.
  kWrongKey,      // Another key id.
  kReplayed,      // Its nonce was seen before.
  kStale,         // Its timestamp is outside the replay window.
  kMalformed,     // Not a signed_message_t, or its payload is not of the expected type.
};
const char* RefusalName(Refusal r);

struct VerifierOptions {
  double replay_window_s = 30.0;  // |timestamp - now| above this: stale.
  int nonce_cache_size = 100000;  // Nonces remembered (the newest of the window).
  Status Check() const;
};

struct VerifyResult {
  Refusal refusal = Refusal::kNone;
  std::string why;               // For the warning, when refused.
  std::vector<uint8_t> payload;  // The wrapped message, when accepted.
};

// Verifies envelopes in this order: decoding and the payload's type (malformed), key id (wrong
// key), MAC with CRYPTO_memcmp (bad signature), timestamp window (stale), nonce (replayed); only
// an authentic message enters the nonce cache. The cache is bounded: when it is full, the
// oldest nonce leaves it and every message signed at or before that nonce's timestamp is
// refused as stale from then on, so an evicted nonce can never be replayed.
class Verifier {
 public:
  Verifier(HmacKey key, VerifierOptions options);
  VerifyResult Verify(const void* data, int size, int64_t expected_fingerprint, int64_t now_ns);
  // The checks after decoding, for an authenticated message in another wire format (the live
  // page's POST /api/command, daemon/http_command.h): key id, the 32-byte `mac` of `mac_input`,
  // timestamp window, the 16-byte `nonce`; the same order, refusals and nonce cache as Verify.
  // `payload` is returned in the result when accepted.
  VerifyResult Authenticate(const std::string& key_id, const std::vector<uint8_t>& mac_input,
                            const uint8_t* mac, int64_t timestamp_ns, const uint8_t* nonce,
                            int64_t now_ns, std::vector<uint8_t> payload);
  const HmacKey& key() const { return key_; }

 private:
  struct Seen {
    int64_t timestamp_ns;
    std::string nonce;
  };
  HmacKey key_;
  VerifierOptions options_;
  std::unordered_set<std::string> nonces_;
  std::deque<Seen> order_;        // Insertion order, for the eviction.
  int64_t floor_ns_ = INT64_MIN;  // Messages signed at or before this are refused as stale.
};

int64_t NowNanos();  // CLOCK_REALTIME, nanoseconds since the epoch.

}  // namespace plumb::plumbd
