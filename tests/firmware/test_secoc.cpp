// Authenticated datagrams: the golden vectors shared with pytest (C = mbedTLS, Python = hmac).
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

extern "C" {
#include "secoc.h"
}

namespace {

std::vector<uint8_t> unhex(const std::string &h) {
  std::vector<uint8_t> out;
  for (size_t i = 0; i + 1 < h.size(); i += 2) out.push_back(uint8_t(std::stoul(h.substr(i, 2), nullptr, 16)));
  return out;
}

struct Line {
  std::string kind;
  std::vector<uint8_t> key, dgram;
  int sender = 0, code = 0;
  uint64_t fresh = 0, echo = 0;
};

std::vector<Line> load() {
  std::ifstream in(SNK_GOLDEN_SECOC_FILE);
  std::vector<Line> out;
  std::string text;
  while (std::getline(in, text)) {
    if (text.empty() || text[0] == '#') continue;
    std::istringstream ss(text);
    Line l;
    std::string key, dgram;
    ss >> l.kind >> key >> l.sender;
    if (l.kind == "ok") ss >> l.fresh >> l.echo >> dgram;
    else ss >> dgram >> l.code;
    l.key = unhex(key);
    l.dgram = unhex(dgram);
    out.push_back(l);
  }
  return out;
}

}  // namespace

TEST(SecocGolden, EveryVectorVerifiesAndRepacksBitExactly) {
  auto lines = load();
  int ok = 0;
  for (auto &l : lines) {
    if (l.kind != "ok") continue;
    ++ok;
    ASSERT_EQ(l.key.size(), size_t(SNK_AUTH_KEY_LEN));
    snk_frame_t frames[SNK_UDP_MAX_FRAMES];
    uint64_t fresh = 0, echo = 0;
    int n = snk_auth_unpack(l.key.data(), uint8_t(l.sender), l.dgram.data(), l.dgram.size(), frames,
                            SNK_UDP_MAX_FRAMES, &fresh, &echo);
    ASSERT_GE(n, 0);
    EXPECT_EQ(fresh, l.fresh);
    EXPECT_EQ(echo, l.echo);
    std::vector<uint8_t> re(SNK_AUTH_MAX_LEN);
    int m = snk_auth_pack(l.key.data(), uint8_t(l.sender), fresh, echo, frames, size_t(n), re.data(),
                          re.size());
    ASSERT_EQ(m, int(l.dgram.size()));
    re.resize(size_t(m));
    EXPECT_EQ(re, l.dgram);
  }
  EXPECT_EQ(ok, 5);
}

TEST(SecocGolden, EveryRejectGivesTheDocumentedCode) {
  int rejects = 0;
  for (auto &l : load()) {
    if (l.kind != "reject") continue;
    ++rejects;
    snk_frame_t frames[SNK_UDP_MAX_FRAMES];
    uint64_t fresh = 0, echo = 0;
    EXPECT_EQ(snk_auth_unpack(l.key.data(), uint8_t(l.sender), l.dgram.data(), l.dgram.size(), frames,
                              SNK_UDP_MAX_FRAMES, &fresh, &echo),
              l.code);
  }
  EXPECT_EQ(rejects, 9);
}

TEST(Secoc, PackRefusesZeroFreshnessTooManyFramesAndSmallBuffers) {
  uint8_t key[SNK_AUTH_KEY_LEN] = {};
  snk_frame_t f{};
  f.id = 0x10;
  f.len = 8;
  uint8_t buf[SNK_AUTH_MAX_LEN];
  EXPECT_EQ(snk_auth_pack(key, SNK_SENDER_HOST, 0, 0, &f, 1, buf, sizeof(buf)), SNK_ERR_ARG);
  EXPECT_EQ(snk_auth_pack(key, SNK_SENDER_HOST, 1, 0, &f, 1, buf, 40), SNK_ERR_ARG);
  std::vector<snk_frame_t> many(SNK_UDP_MAX_FRAMES + 1, f);
  EXPECT_EQ(snk_auth_pack(key, SNK_SENDER_HOST, 1, 0, many.data(), many.size(), buf, sizeof(buf)),
            SNK_ERR_ARG);
  EXPECT_EQ(snk_auth_pack(key, SNK_SENDER_HOST, 1, 0, many.data(), SNK_UDP_MAX_FRAMES, buf, sizeof(buf)),
            SNK_AUTH_MAX_LEN);
}

TEST(Secoc, KeyFromHexTakesExactly64HexDigits) {
  uint8_t key[SNK_AUTH_KEY_LEN];
  std::string good = "000102030405060708090a0b0c0d0e0f101112131415161718191A1B1C1D1E1F";
  ASSERT_EQ(snk_auth_key_from_hex(good.c_str(), key), SNK_OK);
  for (int i = 0; i < SNK_AUTH_KEY_LEN; ++i) EXPECT_EQ(key[i], i);
  EXPECT_EQ(snk_auth_key_from_hex("", key), SNK_ERR_ARG);  // Kconfig default: not provisioned
  EXPECT_EQ(snk_auth_key_from_hex(good.substr(0, 63).c_str(), key), SNK_ERR_ARG);
  EXPECT_EQ(snk_auth_key_from_hex((good + "0").c_str(), key), SNK_ERR_ARG);
  std::string bad = good;
  bad[10] = 'g';
  EXPECT_EQ(snk_auth_key_from_hex(bad.c_str(), key), SNK_ERR_ARG);
  EXPECT_EQ(snk_auth_key_from_hex(std::string(64, '0').c_str(), key), SNK_ERR_ARG);  // all zero
}
