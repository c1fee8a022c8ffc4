// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: signed_message_t envelopes as plumbd receives them on PLUMB_COMMAND_SIGNED
// and PLUMB_OBSERVATIONS_SIGNED (safe decoding, then the verification: key id, HMAC, replay
// window, nonce cache), with the fuzz key and clock below. With PLUMB_FUZZ_WRITE_SEEDS=DIR set,
// it writes its seed corpus (envelopes signed with that key at that time) into DIR and exits.
#include <openssl/hmac.h>

#include <algorithm>
#include <climits>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>

#include "daemon/signed_message.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

using namespace plumb::plumbd;

constexpr int64_t kFuzzNow = 1765000000000000000;  // The verifier's clock, ns.

const HmacKey& FuzzKey() {
  static const HmacKey kKey = [] {
    const std::string text = "plumb fuzz key 0123456789abcdef";
    return MakeKey(std::vector<uint8_t>(text.begin(), text.end()));
  }();
  return kKey;
}

// An envelope of `payload` with a fixed nonce (deterministic seeds), MAC by `key`.
std::vector<uint8_t> Envelope(const HmacKey& key, const std::vector<uint8_t>& payload,
                              int64_t timestamp_ns, uint8_t nonce_fill) {
  plumb::signed_message_t m;
  uint64_t f = 0;
  for (size_t i = 0; i < 8 && i < payload.size(); ++i) f = (f << 8) | payload[i];
  m.type_fingerprint = static_cast<int64_t>(f);
  m.key_id = key.id;
  m.timestamp_ns = timestamp_ns;
  std::fill(m.nonce, m.nonce + 16, nonce_fill);
  m.payload_size = static_cast<int32_t>(payload.size());
  m.payload = payload;
  const std::vector<uint8_t> input = MacInput(m);
  unsigned int length = 0;
  HMAC(EVP_sha256(), key.bytes.data(), static_cast<int>(key.bytes.size()), input.data(),
       input.size(), m.mac, &length);
  return Encode(m);
}

void WriteSeeds(const std::string& dir) {
  plumb::command_t c;
  c.utime = 1;
  c.request_id = 7;
  c.target = "plumbd";
  c.command = plumb::command_t::START;
  c.argument = "2";
  plumb::bead_observation_t o{};
  o.camera_id = "cam0";
  o.source = "capture-a";
  o.num_beads = 1;
  o.bead_index = {0};
  o.u = {100.5};
  o.v = {200.25};
  o.sigma_px = {0.1f};
  o.quality = {1.0f};
  const HmacKey other = MakeKey(std::vector<uint8_t>(32, 'x'));
  const std::vector<std::pair<std::string, std::vector<uint8_t>>> seeds = {
      {"command.bin", Envelope(FuzzKey(), Encode(c), kFuzzNow, 1)},
      {"observation.bin", Envelope(FuzzKey(), Encode(o), kFuzzNow - 1000, 2)},
      {"stale.bin", Envelope(FuzzKey(), Encode(c), kFuzzNow - 60000000000, 3)},
      {"wrong_key.bin", Envelope(other, Encode(c), kFuzzNow, 4)},
  };
  for (const auto& [name, bytes] : seeds) {
    std::ofstream(dir + "/" + name, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* seeds = std::getenv("PLUMB_FUZZ_WRITE_SEEDS");
  if (seeds != nullptr && *seeds != '\0') {
    WriteSeeds(seeds);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > INT_MAX) return 0;
  const int n = static_cast<int>(size);
  for (const int64_t type : {plumb::command_t::getHash(), plumb::bead_observation_t::getHash()}) {
    Verifier verifier(FuzzKey(), VerifierOptions{});
    const VerifyResult r = verifier.Verify(data, n, type, kFuzzNow);
    if (r.refusal != Refusal::kNone) continue;
    // Accepted: an authentic envelope of that type, whose payload is the packet's, and only
    // once.
    auto m = DecodeSignedMessage(data, n);
    PLUMB_FUZZ_CHECK(m.ok() && m->payload == r.payload && m->type_fingerprint == type);
    PLUMB_FUZZ_CHECK(m->key_id == FuzzKey().id);
    PLUMB_FUZZ_CHECK(verifier.Verify(data, n, type, kFuzzNow).refusal == Refusal::kReplayed);
    if (type == plumb::command_t::getHash()) {
      auto c = DecodeCommand(r.payload.data(), static_cast<int>(r.payload.size()));
      if (c.ok()) (void)CheckCommand(*c);
    } else {
      auto o = DecodeBeadObservation(r.payload.data(), static_cast<int>(r.payload.size()));
      if (o.ok()) (void)CheckObservation(*o, 0);
    }
  }
  // Whatever decodes as an envelope, signed again with the key, is accepted with its payload,
  // and with any byte changed, refused.
  auto m = DecodeSignedMessage(data, n);
  if (m.ok() && m->payload.size() >= 8) {
    auto envelope = SignMessage(FuzzKey(), m->payload, kFuzzNow);
    PLUMB_FUZZ_CHECK(envelope.ok());
    uint64_t f = 0;
    for (size_t i = 0; i < 8; ++i) f = (f << 8) | m->payload[i];
    Verifier verifier(FuzzKey(), VerifierOptions{});
    const VerifyResult r = verifier.Verify(envelope->data(), static_cast<int>(envelope->size()),
                                           static_cast<int64_t>(f), kFuzzNow);
    PLUMB_FUZZ_CHECK(r.refusal == Refusal::kNone && r.payload == m->payload);
    std::vector<uint8_t> changed = *envelope;
    changed[(static_cast<size_t>(m->timestamp_ns) & 0x7fffffff) % changed.size()] ^= 0x01;
    Verifier fresh(FuzzKey(), VerifierOptions{});
    PLUMB_FUZZ_CHECK(fresh
                         .Verify(changed.data(), static_cast<int>(changed.size()),
                                 static_cast<int64_t>(f), kFuzzNow)
                         .refusal != Refusal::kNone);
  }
  return 0;
}
