// Protocol codec: golden vectors shared with pytest, round trips, bit errors, UDP framing.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

extern "C" {
#include "protocol.h"
}

namespace {

std::vector<uint8_t> from_hex(const std::string &h) {
  std::vector<uint8_t> out;
  for (size_t i = 0; i + 1 < h.size(); i += 2) out.push_back((uint8_t)std::stoul(h.substr(i, 2), nullptr, 16));
  return out;
}

snk_frame_t make_frame(uint16_t id, const std::vector<uint8_t> &d) {
  snk_frame_t f{};
  f.id = id;
  f.len = (uint8_t)d.size();
  for (size_t i = 0; i < d.size() && i < SNK_MAX_LEN; ++i) f.data[i] = d[i];
  return f;
}

std::map<std::string, long> fields_of(const snk_msg_t &m) {
  std::map<std::string, long> f;
  switch (m.type) {
    case SNK_MSG_ESTOP: f = {{"engage", m.u.estop.engage}, {"seq", m.u.estop.seq}}; break;
    case SNK_MSG_VALVE_CMD:
    case SNK_MSG_VALVE_STATE:
      for (int i = 0; i < SNK_NUM_LINKS; ++i) f["duty" + std::to_string(i)] = m.u.valve.duty[i];
      f["seq"] = m.u.valve.seq;
      break;
    case SNK_MSG_SENSOR_CONFIG: {
      const auto &c = m.u.config;
      f = {{"target", c.target}, {"gain_sel", c.gain_sel}, {"hallconf", c.hallconf},
           {"res_x", c.res_x},   {"res_y", c.res_y},       {"res_z", c.res_z},
           {"osr", c.osr},       {"osr2", c.osr2},         {"dig_filt", c.dig_filt},
           {"burst_data_rate", c.burst_data_rate},         {"seq", c.seq}};
      break;
    }
    case SNK_MSG_SENSOR_DATA: {
      const auto &s = m.u.sensor;
      f = {{"sensor", s.sensor}, {"x", s.x}, {"y", s.y}, {"z", s.z}, {"seq", s.seq}, {"flags", s.flags}};
      break;
    }
    case SNK_MSG_STATUS: {
      const auto &s = m.u.status;
      f = {{"body", s.body},           {"flags", s.flags},         {"last_cmd_seq", s.last_cmd_seq},
           {"bad_frames", s.bad_frames}, {"err_count", s.err_count}, {"seq", s.seq}};
      break;
    }
  }
  return f;
}

const char *kind_of(snk_msg_type_t t) {
  switch (t) {
    case SNK_MSG_ESTOP: return "estop";
    case SNK_MSG_VALVE_CMD: return "valve_cmd";
    case SNK_MSG_VALVE_STATE: return "valve_state";
    case SNK_MSG_SENSOR_CONFIG: return "sensor_config";
    case SNK_MSG_SENSOR_DATA: return "sensor_data";
    case SNK_MSG_STATUS: return "status";
  }
  return "?";
}

struct Golden {
  std::vector<std::pair<std::vector<uint8_t>, int>> crc;
  struct Ok {
    std::string kind;
    snk_frame_t frame;
    std::map<std::string, long> fields;
  };
  std::vector<Ok> ok;
  struct Reject {
    snk_frame_t frame;
    int code;
  };
  std::vector<Reject> reject;
};

Golden load_golden() {
  Golden g;
  std::ifstream in(SNK_GOLDEN_FILE);
  EXPECT_TRUE(in.good()) << SNK_GOLDEN_FILE;
  std::string line;
  while (std::getline(in, line)) {
    auto hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    std::istringstream ss(line);
    std::string tag;
    if (!(ss >> tag)) continue;
    if (tag == "crc8") {
      std::string in_hex, crc_hex;
      ss >> in_hex >> crc_hex;
      g.crc.push_back({from_hex(in_hex), (int)std::stoul(crc_hex, nullptr, 16)});
    } else if (tag == "ok") {
      Golden::Ok o;
      std::string id, data, kv;
      ss >> o.kind >> id >> data;
      o.frame = make_frame((uint16_t)std::stoul(id, nullptr, 16), from_hex(data));
      while (ss >> kv) {
        auto eq = kv.find('=');
        o.fields[kv.substr(0, eq)] = std::stol(kv.substr(eq + 1));
      }
      g.ok.push_back(o);
    } else if (tag == "reject") {
      std::string id, data;
      int code;
      ss >> id >> data >> code;
      g.reject.push_back({make_frame((uint16_t)std::stoul(id, nullptr, 16), from_hex(data)), code});
    } else {
      ADD_FAILURE() << "unknown golden line: " << line;
    }
  }
  return g;
}

}  // namespace

TEST(Protocol, Crc8MatchesCatalogueCheckValue) {
  const uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(snk_crc8(check, sizeof(check)), 0xDF);  // CRC-8/AUTOSAR catalogue value
  Golden g = load_golden();
  ASSERT_GE(g.crc.size(), 3u);
  for (auto &c : g.crc) EXPECT_EQ(snk_crc8(c.first.data(), c.first.size()), c.second);
}

TEST(Protocol, GoldenFramesDecodeAndReencodeBitExactly) {
  Golden g = load_golden();
  ASSERT_GE(g.ok.size(), 15u);
  for (auto &o : g.ok) {
    snk_msg_t m{};
    ASSERT_EQ(snk_decode(&o.frame, &m), SNK_OK) << o.kind;
    EXPECT_STREQ(kind_of(m.type), o.kind.c_str());
    EXPECT_EQ(fields_of(m), o.fields) << o.kind;
    snk_frame_t re{};
    ASSERT_EQ(snk_encode(&m, &re), SNK_OK);
    EXPECT_EQ(re.id, o.frame.id);
    ASSERT_EQ(re.len, o.frame.len);
    for (int i = 0; i < re.len; ++i) EXPECT_EQ(re.data[i], o.frame.data[i]) << o.kind << " byte " << i;
  }
}

TEST(Protocol, GoldenRejectsGiveTheDocumentedCode) {
  Golden g = load_golden();
  ASSERT_GE(g.reject.size(), 10u);
  for (auto &r : g.reject) {
    snk_msg_t m{};
    EXPECT_EQ(snk_decode(&r.frame, &m), r.code) << "id " << r.frame.id;
  }
}

// Every single-bit error anywhere in a frame - 11 id bits, 4 length bits, all
// payload bits - must be rejected (CRC covers id, length and payload).
TEST(Protocol, EverySingleBitErrorIsRejected) {
  Golden g = load_golden();
  long flips = 0;
  for (auto &o : g.ok) {
    for (int bit = 0; bit < 11; ++bit) {
      snk_frame_t f = o.frame;
      f.id = (uint16_t)(f.id ^ (1u << bit));
      snk_msg_t m;
      EXPECT_NE(snk_decode(&f, &m), SNK_OK) << o.kind << " id bit " << bit;
      ++flips;
    }
    for (int bit = 0; bit < 4; ++bit) {
      snk_frame_t f = o.frame;
      f.len = (uint8_t)(f.len ^ (1u << bit));
      snk_msg_t m;
      EXPECT_NE(snk_decode(&f, &m), SNK_OK) << o.kind << " len bit " << bit;
      ++flips;
    }
    for (int bit = 0; bit < 8 * o.frame.len; ++bit) {
      snk_frame_t f = o.frame;
      f.data[bit / 8] = (uint8_t)(f.data[bit / 8] ^ (1u << (bit % 8)));
      snk_msg_t m;
      EXPECT_EQ(snk_decode(&f, &m), SNK_ERR_CRC) << o.kind << " data bit " << bit;
      ++flips;
    }
  }
  EXPECT_GT(flips, 1000);
}

// The same over the UDP record encoding: flip every bit of a datagram holding
// all golden frames; no flip may yield the original set of valid messages.
TEST(Protocol, EverySingleBitErrorInADatagramIsDetected) {
  Golden g = load_golden();
  std::vector<snk_frame_t> frames;
  for (auto &o : g.ok) frames.push_back(o.frame);
  uint8_t buf[SNK_UDP_MAX_LEN];
  int n = snk_udp_pack(frames.data(), frames.size(), buf, sizeof(buf));
  ASSERT_GT(n, 0);
  for (int bit = 0; bit < 8 * n; ++bit) {
    uint8_t copy[SNK_UDP_MAX_LEN];
    memcpy(copy, buf, (size_t)n);
    copy[bit / 8] = (uint8_t)(copy[bit / 8] ^ (1u << (bit % 8)));
    snk_frame_t out[SNK_UDP_MAX_FRAMES];
    int count = snk_udp_unpack(copy, (size_t)n, out, SNK_UDP_MAX_FRAMES);
    if (count < 0) continue;  // datagram rejected as a whole
    int valid = 0;
    for (int i = 0; i < count; ++i) {
      snk_msg_t m;
      valid += snk_decode(&out[i], &m) == SNK_OK;
    }
    EXPECT_LT(valid, (int)frames.size()) << "bit " << bit << " went unnoticed";
  }
}

TEST(Protocol, UdpRoundTripAndMalformedDatagrams) {
  snk_frame_t f[3];
  snk_valve_t v = {{10, -20, 30, -40}, 9};
  snk_encode_valve_cmd(&v, &f[0]);
  snk_estop_t e = {1, 2};
  snk_encode_estop(&e, &f[1]);
  snk_sensor_data_t s = {11, -5, 6, -7, 8, SNK_SENSOR_FLAG_STALE};
  snk_encode_sensor_data(&s, &f[2]);
  uint8_t buf[128];
  int n = snk_udp_pack(f, 3, buf, sizeof(buf));
  EXPECT_EQ(n, 4 + 3 * 3 + 8 + 3 + 8);
  snk_frame_t out[4];
  ASSERT_EQ(snk_udp_unpack(buf, (size_t)n, out, 4), 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(out[i].id, f[i].id);
    EXPECT_EQ(out[i].len, f[i].len);
    EXPECT_EQ(memcmp(out[i].data, f[i].data, f[i].len), 0);
  }
  EXPECT_EQ(snk_udp_unpack(buf, (size_t)n - 1, out, 4), SNK_ERR_FORMAT);  // truncated
  EXPECT_EQ(snk_udp_unpack(buf, (size_t)n, out, 2), SNK_ERR_FORMAT);      // more than capacity
  uint8_t extra[129];
  memcpy(extra, buf, (size_t)n);
  extra[n] = 0;
  EXPECT_EQ(snk_udp_unpack(extra, (size_t)n + 1, out, 4), SNK_ERR_FORMAT);  // trailing byte
  buf[2] = SNK_UDP_VERSION + 1;
  EXPECT_EQ(snk_udp_unpack(buf, (size_t)n, out, 4), SNK_ERR_FORMAT);  // version
  EXPECT_EQ(snk_udp_unpack(buf, 3, out, 4), SNK_ERR_FORMAT);
  EXPECT_EQ(snk_udp_pack(f, SNK_UDP_MAX_FRAMES + 1, buf, sizeof(buf)), SNK_ERR_ARG);
  EXPECT_EQ(snk_udp_pack(f, 3, buf, 20), SNK_ERR_ARG);  // buffer too small
}

TEST(Protocol, EncodersRejectOutOfRangeValues) {
  snk_frame_t f;
  snk_valve_t v = {{1001, 0, 0, 0}, 0};
  EXPECT_EQ(snk_encode_valve_cmd(&v, &f), SNK_ERR_ARG);
  v.duty[0] = -1001;
  EXPECT_EQ(snk_encode_valve_state(&v, &f), SNK_ERR_ARG);
  snk_sensor_data_t s = {12, 0, 0, 0, 0, 0};
  EXPECT_EQ(snk_encode_sensor_data(&s, &f), SNK_ERR_ARG);
  s.sensor = 0;
  s.seq = 64;
  EXPECT_EQ(snk_encode_sensor_data(&s, &f), SNK_ERR_ARG);
  snk_status_t st = {0, 0, 0, 0, 0, 0};
  EXPECT_EQ(snk_encode_status(&st, &f), SNK_ERR_ARG);
  snk_estop_t e = {2, 0};
  EXPECT_EQ(snk_encode_estop(&e, &f), SNK_ERR_ARG);
  snk_sensor_config_t c = {6, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(snk_encode_sensor_config(&c, &f), SNK_ERR_ARG);
  // over-long frames are rejected without reading past the buffer
  snk_frame_t big{};
  big.id = SNK_ID_VALVE_CMD;
  big.len = 9;
  snk_msg_t m;
  EXPECT_EQ(snk_decode(&big, &m), SNK_ERR_LEN);
}

TEST(Protocol, SequenceAdvanceWindowWrapsAt256) {
  EXPECT_TRUE(snk_seq_advances(0, 1));
  EXPECT_TRUE(snk_seq_advances(255, 0));
  EXPECT_TRUE(snk_seq_advances(10, 137));   // +127: still forward
  EXPECT_FALSE(snk_seq_advances(10, 138));  // +128: treated as old
  EXPECT_FALSE(snk_seq_advances(5, 5));     // repeat
  EXPECT_FALSE(snk_seq_advances(5, 4));     // replayed older frame
}

TEST(Protocol, DutyPackingIsTwelveBitTwosComplementLittleEndian) {
  snk_valve_t v = {{-1, 0, 0, 0}, 0};
  snk_frame_t f;
  ASSERT_EQ(snk_encode_valve_cmd(&v, &f), SNK_OK);
  EXPECT_EQ(f.data[0], 0xFF);
  EXPECT_EQ(f.data[1], 0x0F);
  EXPECT_EQ(f.data[2], 0x00);
  v = {{0, 1, 0, 0}, 0};
  snk_encode_valve_cmd(&v, &f);
  EXPECT_EQ(f.data[1], 0x10);  // link 2 starts at bit 12
}
