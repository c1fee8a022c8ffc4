// SPDX-License-Identifier: Apache-2.0
// Tests of the signed LCM envelopes: an authentic message is accepted once; a forged (any byte
// changed), wrong-key, replayed, stale or malformed one is refused with its reason, also when
// the nonce cache is full; key files readable by others are refused.
#include "daemon/signed_message.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace plumb::plumbd {
namespace {

constexpr int64_t kNow = 1765000000000000000;  // Nanoseconds since the epoch (2025-12).
constexpr int64_t kSecond = 1000000000;

HmacKey TestKey(char fill = 'k') { return MakeKey(std::vector<uint8_t>(32, fill)); }

std::vector<uint8_t> CommandBytes(int64_t request_id = 9) {
  command_t c;
  c.utime = 1;
  c.request_id = request_id;
  c.target = "plumbd";
  c.command = command_t::START;
  c.argument = "2";
  return Encode(c);
}

std::vector<uint8_t> Signed(const HmacKey& key, const std::vector<uint8_t>& payload,
                            int64_t timestamp_ns = kNow) {
  auto envelope = SignMessage(key, payload, timestamp_ns);
  EXPECT_TRUE(envelope.ok()) << envelope.status().ToString();
  return envelope.ok() ? *envelope : std::vector<uint8_t>{};
}

VerifyResult VerifyCommand(Verifier* v, const std::vector<uint8_t>& bytes, int64_t now = kNow) {
  return v->Verify(bytes.data(), static_cast<int>(bytes.size()), command_t::getHash(), now);
}

TEST(SignedMessageTest, AnAuthenticMessageIsAcceptedOnceWithItsPayload) {
  Verifier v(TestKey(), VerifierOptions{});
  const std::vector<uint8_t> envelope = Signed(TestKey(), CommandBytes());
  const VerifyResult first = VerifyCommand(&v, envelope);
  EXPECT_EQ(first.refusal, Refusal::kNone) << first.why;
  EXPECT_EQ(first.payload, CommandBytes());
  const VerifyResult again = VerifyCommand(&v, envelope);
  EXPECT_EQ(again.refusal, Refusal::kReplayed) << again.why;
  // The same command signed again has a fresh nonce: accepted.
  EXPECT_EQ(VerifyCommand(&v, Signed(TestKey(), CommandBytes())).refusal, Refusal::kNone);
}

TEST(SignedMessageTest, EveryChangedByteIsRefused) {
  const std::vector<uint8_t> envelope = Signed(TestKey(), CommandBytes());
  auto decoded = DecodeSignedMessage(envelope.data(), static_cast<int>(envelope.size()));
  ASSERT_TRUE(decoded.ok());
  // Every byte after the envelope's own fingerprint is covered (the fingerprint itself and the
  // length fields make it undecodable), so each change is refused, never accepted.
  for (size_t i = 0; i < envelope.size(); ++i) {
    std::vector<uint8_t> forged = envelope;
    forged[i] ^= 0x01;
    Verifier v(TestKey(), VerifierOptions{});
    const VerifyResult r = VerifyCommand(&v, forged);
    EXPECT_NE(r.refusal, Refusal::kNone) << "byte " << i << " changed and still accepted";
    EXPECT_NE(r.refusal, Refusal::kReplayed) << "byte " << i;
  }
  // A changed payload or MAC with everything else intact: a bad signature.
  Verifier v(TestKey(), VerifierOptions{});
  std::vector<uint8_t> forged = envelope;
  forged[forged.size() - 1] ^= 0x80;  // The MAC's last byte.
  EXPECT_EQ(VerifyCommand(&v, forged).refusal, Refusal::kBadSignature);
  forged = envelope;
  forged[forged.size() - 32 - 2] ^= 0x01;  // The argument's text, inside the payload.
  EXPECT_EQ(VerifyCommand(&v, forged).refusal, Refusal::kBadSignature);
}

TEST(SignedMessageTest, AnotherKeyIsWrongKeyAndAForgedKeyIdABadSignature) {
  Verifier v(TestKey('a'), VerifierOptions{});
  const VerifyResult other = VerifyCommand(&v, Signed(TestKey('b'), CommandBytes()));
  EXPECT_EQ(other.refusal, Refusal::kWrongKey) << other.why;
  // An attacker who names our key id but has another key.
  const std::vector<uint8_t> theirs = Signed(TestKey('b'), CommandBytes());
  auto m = DecodeSignedMessage(theirs.data(), static_cast<int>(theirs.size()));
  ASSERT_TRUE(m.ok());
  m->key_id = TestKey('a').id;
  EXPECT_EQ(VerifyCommand(&v, Encode(*m)).refusal, Refusal::kBadSignature);
  EXPECT_EQ(TestKey('a').id.size(), 16u);
  EXPECT_NE(TestKey('a').id, TestKey('b').id);
}

TEST(SignedMessageTest, TimestampsOutsideTheWindowAreStale) {
  VerifierOptions options;
  options.replay_window_s = 30;
  Verifier v(TestKey(), options);
  EXPECT_EQ(VerifyCommand(&v, Signed(TestKey(), CommandBytes(), kNow - 31 * kSecond)).refusal,
            Refusal::kStale);
  EXPECT_EQ(VerifyCommand(&v, Signed(TestKey(), CommandBytes(), kNow + 31 * kSecond)).refusal,
            Refusal::kStale);
  EXPECT_EQ(VerifyCommand(&v, Signed(TestKey(), CommandBytes(), kNow - 29 * kSecond)).refusal,
            Refusal::kNone);
  EXPECT_EQ(VerifyCommand(&v, Signed(TestKey(), CommandBytes(), kNow + 29 * kSecond)).refusal,
            Refusal::kNone);
}

TEST(SignedMessageTest, AFullNonceCacheNeverLetsAReplayThrough) {
  VerifierOptions options;
  options.nonce_cache_size = 16;
  Verifier v(TestKey(), options);
  std::vector<std::vector<uint8_t>> sent;
  for (int i = 0; i < 40; ++i) {
    sent.push_back(Signed(TestKey(), CommandBytes(i), kNow + i * 1000));
    ASSERT_EQ(VerifyCommand(&v, sent.back(), kNow + 40 * 1000).refusal, Refusal::kNone) << i;
  }
  // Every one of them again: the 16 newest are in the cache, the older ones below its floor.
  for (int i = 0; i < 40; ++i) {
    const Refusal r = VerifyCommand(&v, sent[static_cast<size_t>(i)], kNow + 40 * 1000).refusal;
    EXPECT_EQ(r, i >= 40 - 16 ? Refusal::kReplayed : Refusal::kStale) << i;
  }
  // A new message signed after the floor is still accepted.
  EXPECT_EQ(VerifyCommand(&v, Signed(TestKey(), CommandBytes(), kNow + 41 * 1000), kNow + 41 * 1000)
                .refusal,
            Refusal::kNone);
}

TEST(SignedMessageTest, GarbageAndOtherTypesAreMalformed) {
  Verifier v(TestKey(), VerifierOptions{});
  const std::vector<uint8_t> garbage(100, 0x5a);
  EXPECT_EQ(VerifyCommand(&v, garbage).refusal, Refusal::kMalformed);
  EXPECT_EQ(VerifyCommand(&v, CommandBytes()).refusal, Refusal::kMalformed);  // Unwrapped.
  // A signed command offered where an observation is expected.
  const std::vector<uint8_t> envelope = Signed(TestKey(), CommandBytes());
  EXPECT_EQ(v.Verify(envelope.data(), static_cast<int>(envelope.size()),
                     bead_observation_t::getHash(), kNow)
                .refusal,
            Refusal::kMalformed);
  // A payload whose fingerprint is not the declared type.
  auto m = DecodeSignedMessage(envelope.data(), static_cast<int>(envelope.size()));
  ASSERT_TRUE(m.ok());
  m->payload[0] ^= 1;
  EXPECT_EQ(VerifyCommand(&v, Encode(*m)).refusal, Refusal::kMalformed);
  // Nothing to sign.
  EXPECT_FALSE(SignMessage(TestKey(), {1, 2, 3}, kNow).ok());
}

TEST(SignedMessageTest, KeyFilesReadableByOthersAreRefused) {
  const std::string dir =
      ::testing::TempDir() + "/signed_message_keys_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/plumbd.key";
  std::ofstream(path) << "0123456789abcdef0123456789abcdef\n";
  ASSERT_EQ(::chmod(path.c_str(), 0640), 0);
  auto key = LoadKeyFile(path);
  ASSERT_FALSE(key.ok());
  EXPECT_NE(key.status().message().find("mode 0640"), std::string::npos) << key.status().message();
  EXPECT_NE(key.status().message().find("chmod 600"), std::string::npos);
  ASSERT_EQ(::chmod(path.c_str(), 0604), 0);
  EXPECT_FALSE(LoadKeyFile(path).ok());
  ASSERT_EQ(::chmod(path.c_str(), 0600), 0);
  key = LoadKeyFile(path);
  ASSERT_TRUE(key.ok()) << key.status().ToString();
  EXPECT_EQ(key->bytes.size(), 32u);  // The newline is not part of the key.
  EXPECT_EQ(key->id, MakeKey(std::vector<uint8_t>(key->bytes)).id);

  std::ofstream(dir + "/short.key") << "too short\n";
  ASSERT_EQ(::chmod((dir + "/short.key").c_str(), 0600), 0);
  auto short_key = LoadKeyFile(dir + "/short.key");
  ASSERT_FALSE(short_key.ok());
  EXPECT_NE(short_key.status().message().find("at least 16"), std::string::npos);
  EXPECT_EQ(LoadKeyFile(dir + "/missing.key").status().code(), StatusCode::kNotFound);
  EXPECT_FALSE(LoadKeyFile(dir).ok());  // A folder.
}

}  // namespace
}  // namespace plumb::plumbd
