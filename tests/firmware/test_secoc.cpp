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
  snk_auth_hdr_t hdr{};
  bool key_ok = false;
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
    ss >> l.kind;
    if (l.kind == "keyfile") {
      ss >> dgram >> key;  // the file's bytes, then the key or "refused"
      l.dgram = dgram == "-" ? std::vector<uint8_t>{} : unhex(dgram);
      l.key_ok = key != "refused";
      if (l.key_ok) l.key = unhex(key);
      out.push_back(l);
      continue;
    }
    ss >> key >> l.sender;
    if (l.kind == "ok") {
      unsigned flags = 0;
      ss >> flags >> l.hdr.epoch >> l.hdr.session >> l.hdr.freshness >> l.hdr.echo >> dgram;
      l.hdr.sender = uint8_t(l.sender);
      l.hdr.flags = uint8_t(flags);
    } else {
      ss >> dgram >> l.code;
    }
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
    snk_auth_hdr_t h{};
    int n = snk_auth_unpack(l.key.data(), uint8_t(l.sender), l.dgram.data(), l.dgram.size(), frames,
                            SNK_UDP_MAX_FRAMES, &h);
    ASSERT_GE(n, 0);
    EXPECT_EQ(h.flags, l.hdr.flags);
    EXPECT_EQ(h.epoch, l.hdr.epoch);
    EXPECT_EQ(h.session, l.hdr.session);
    EXPECT_EQ(h.freshness, l.hdr.freshness);
    EXPECT_EQ(h.echo, l.hdr.echo);
    std::vector<uint8_t> re(SNK_AUTH_MAX_LEN);
    int m = snk_auth_pack(l.key.data(), &h, frames, size_t(n), re.data(), re.size());
    ASSERT_EQ(m, int(l.dgram.size()));
    re.resize(size_t(m));
    EXPECT_EQ(re, l.dgram);
  }
  EXPECT_EQ(ok, 6);
}

TEST(SecocGolden, EveryRejectGivesTheDocumentedCode) {
  int rejects = 0;
  for (auto &l : load()) {
    if (l.kind != "reject") continue;
    ++rejects;
    snk_frame_t frames[SNK_UDP_MAX_FRAMES];
    snk_auth_hdr_t h{};
    EXPECT_EQ(snk_auth_unpack(l.key.data(), uint8_t(l.sender), l.dgram.data(), l.dgram.size(), frames,
                              SNK_UDP_MAX_FRAMES, &h),
              l.code);
  }
  EXPECT_EQ(rejects, 14);
}

TEST(SecocGolden, KeyFilesParseAsInPython) {
  int n = 0, accepted = 0;
  for (auto &l : load()) {
    if (l.kind != "keyfile") continue;
    ++n;
    uint8_t key[SNK_AUTH_KEY_LEN] = {};
    int rc = snk_auth_key_file_parse(reinterpret_cast<const char *>(l.dgram.data()), l.dgram.size(), key);
    if (l.key_ok) {
      ++accepted;
      ASSERT_EQ(rc, SNK_OK) << n;
      EXPECT_EQ(std::vector<uint8_t>(key, key + SNK_AUTH_KEY_LEN), l.key) << n;
    } else {
      EXPECT_EQ(rc, SNK_ERR_ARG) << n;
    }
  }
  EXPECT_EQ(n, 18);
  EXPECT_EQ(accepted, 5);
}

TEST(Secoc, PackRefusesZeroFreshnessForeignFlagsTooManyFramesAndSmallBuffers) {
  uint8_t key[SNK_AUTH_KEY_LEN] = {};
  snk_frame_t f{};
  f.id = 0x10;
  f.len = 8;
  uint8_t buf[SNK_AUTH_MAX_LEN];
  snk_auth_hdr_t h = {SNK_SENDER_HOST, 0, 1, 1, 0, 0};
  EXPECT_EQ(snk_auth_pack(key, &h, &f, 1, buf, sizeof(buf)), SNK_ERR_ARG);  // freshness 0
  h.freshness = 1;
  EXPECT_EQ(snk_auth_pack(key, &h, &f, 1, buf, 40), SNK_ERR_ARG);
  h.flags = SNK_AUTH_FLAG_STALE;  // a robot-only flag
  EXPECT_EQ(snk_auth_pack(key, &h, &f, 1, buf, sizeof(buf)), SNK_ERR_ARG);
  h.flags = 0;
  std::vector<snk_frame_t> many(SNK_UDP_MAX_FRAMES + 1, f);
  EXPECT_EQ(snk_auth_pack(key, &h, many.data(), many.size(), buf, sizeof(buf)), SNK_ERR_ARG);
  EXPECT_EQ(snk_auth_pack(key, &h, many.data(), SNK_UDP_MAX_FRAMES, buf, sizeof(buf)), SNK_AUTH_MAX_LEN);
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
