/* Authenticated datagrams; see secoc.h for the layout and the rules. */
#include "secoc.h"

#include <string.h>

#include "mbedtls/md.h"

int snk_auth_mac(const uint8_t key[SNK_AUTH_KEY_LEN], const uint8_t *buf, size_t n,
                 uint8_t mac[SNK_AUTH_MAC_LEN]) {
  const mbedtls_md_info_t *info = mbedtls_md_info_from_type(MBEDTLS_MD_SHA256);
  if (info == NULL) return SNK_ERR_ARG;
  uint8_t full[32];
  if (mbedtls_md_hmac(info, key, SNK_AUTH_KEY_LEN, buf, n, full) != 0) return SNK_ERR_ARG;
  memcpy(mac, full, SNK_AUTH_MAC_LEN);
  memset(full, 0, sizeof(full));
  return SNK_OK;
}

static void put_u64(uint8_t *p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = (uint8_t)(v >> (8 * i));
}

static uint64_t get_u64(const uint8_t *p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= (uint64_t)p[i] << (8 * i);
  return v;
}

static int flags_ok(uint8_t sender, uint8_t flags) {
  uint8_t allowed = sender == SNK_SENDER_HOST    ? (uint8_t)SNK_AUTH_FLAGS_HOST
                    : sender == SNK_SENDER_ROBOT ? (uint8_t)SNK_AUTH_FLAGS_ROBOT
                                                 : 0u;
  return (flags & (uint8_t)~allowed) == 0;
}

int snk_auth_pack(const uint8_t key[SNK_AUTH_KEY_LEN], const snk_auth_hdr_t *hdr,
                  const snk_frame_t *frames, size_t n, uint8_t *buf, size_t cap) {
  if (n > SNK_UDP_MAX_FRAMES || cap < SNK_AUTH_HEADER_LEN + SNK_AUTH_MAC_LEN ||
      hdr->freshness == 0 || !flags_ok(hdr->sender, hdr->flags))
    return SNK_ERR_ARG;
  /* the frames end where the MAC begins (cap >= header + MAC checked above) */
  int end = snk_udp_write_frames(frames, n, buf, SNK_AUTH_HEADER_LEN, cap - SNK_AUTH_MAC_LEN);
  if (end < 0) return end;
  size_t pos = (size_t)end;
  buf[0] = SNK_UDP_MAGIC0;
  buf[1] = SNK_UDP_MAGIC1;
  buf[2] = SNK_UDP_VERSION_AUTH;
  buf[3] = (uint8_t)n;
  buf[4] = hdr->sender;
  buf[5] = hdr->flags;
  put_u64(buf + 6, hdr->epoch);
  put_u64(buf + 14, hdr->session);
  put_u64(buf + 22, hdr->freshness);
  put_u64(buf + 30, hdr->echo);
  if (snk_auth_mac(key, buf, pos, buf + pos) != SNK_OK) return SNK_ERR_ARG;
  return (int)(pos + SNK_AUTH_MAC_LEN);
}

int snk_auth_unpack(const uint8_t key[SNK_AUTH_KEY_LEN], uint8_t sender, const uint8_t *buf,
                    size_t n, snk_frame_t *frames, size_t cap, snk_auth_hdr_t *hdr) {
  /* a plain datagram where an authenticated one is required */
  if (n >= 3 && buf[0] == SNK_UDP_MAGIC0 && buf[1] == SNK_UDP_MAGIC1 && buf[2] == SNK_UDP_VERSION)
    return SNK_ERR_MAC;
  if (n < SNK_AUTH_HEADER_LEN + SNK_AUTH_MAC_LEN || n > SNK_AUTH_MAX_LEN ||
      buf[0] != SNK_UDP_MAGIC0 || buf[1] != SNK_UDP_MAGIC1 || buf[2] != SNK_UDP_VERSION_AUTH)
    return SNK_ERR_FORMAT;
  /* the MAC first: nothing of an unauthenticated datagram is parsed further */
  size_t body = n - SNK_AUTH_MAC_LEN;
  uint8_t mac[SNK_AUTH_MAC_LEN];
  if (snk_auth_mac(key, buf, body, mac) != SNK_OK) return SNK_ERR_MAC;
  uint8_t diff = 0;
  for (size_t i = 0; i < SNK_AUTH_MAC_LEN; ++i) diff |= (uint8_t)(mac[i] ^ buf[body + i]);
  if (diff != 0 || buf[4] != sender) return SNK_ERR_MAC;
  if (!flags_ok(sender, buf[5])) return SNK_ERR_FORMAT;
  int count = snk_udp_parse_frames(buf, SNK_AUTH_HEADER_LEN, body, buf[3], frames, cap);
  if (count < 0) return count;
  hdr->sender = buf[4];
  hdr->flags = buf[5];
  hdr->epoch = get_u64(buf + 6);
  hdr->session = get_u64(buf + 14);
  hdr->freshness = get_u64(buf + 22);
  hdr->echo = get_u64(buf + 30);
  return count;
}

static int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

int snk_auth_key_from_hex(const char *hex, uint8_t key[SNK_AUTH_KEY_LEN]) {
  uint8_t k[SNK_AUTH_KEY_LEN];
  uint8_t any = 0;
  for (size_t i = 0; i < SNK_AUTH_KEY_LEN; ++i) {
    int hi = hex_digit(hex[2 * i]);
    int lo = hi < 0 ? -1 : hex_digit(hex[2 * i + 1]); /* stops at a NUL: never reads past it */
    if (lo < 0) return SNK_ERR_ARG;
    k[i] = (uint8_t)(hi << 4 | lo);
    any |= k[i];
  }
  if (hex[2 * SNK_AUTH_KEY_LEN] != '\0' || !any) return SNK_ERR_ARG;
  memcpy(key, k, sizeof(k));
  memset(k, 0, sizeof(k));
  return SNK_OK;
}

static int is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

int snk_auth_key_file_parse(const char *text, size_t n, uint8_t key[SNK_AUTH_KEY_LEN]) {
  if (n > SNK_KEY_FILE_MAX) return SNK_ERR_ARG;
  for (size_t i = 0; i < n; ++i) {
    unsigned char c = (unsigned char)text[i];
    if (!(c == '\t' || c == '\r' || c == '\n' || (c >= 0x20 && c < 0x7F))) return SNK_ERR_ARG;
  }
  char hex[2 * SNK_AUTH_KEY_LEN + 1];
  int keys = 0;
  for (size_t pos = 0; pos < n;) {
    size_t end = pos;
    while (end < n && text[end] != '\n') ++end;
    size_t a = pos, b = end;
    while (a < b && is_blank(text[a])) ++a;
    while (b > a && is_blank(text[b - 1])) --b;
    pos = end + 1;
    if (a == b || text[a] == '#') continue;
    if (++keys > 1 || b - a != 2 * SNK_AUTH_KEY_LEN) return SNK_ERR_ARG;
    memcpy(hex, text + a, 2 * SNK_AUTH_KEY_LEN);
    hex[2 * SNK_AUTH_KEY_LEN] = '\0';
  }
  if (keys != 1) return SNK_ERR_ARG;
  int rc = snk_auth_key_from_hex(hex, key); /* hex digits only, not all zero */
  memset(hex, 0, sizeof(hex));
  return rc;
}

void snk_replay_init(snk_replay_t *w, uint64_t floor) {
  w->high = floor;
  w->seen = floor ? 1u : 0u; /* the floor itself counts as seen */
}

int snk_replay_check(const snk_replay_t *w, uint64_t freshness) {
  if (freshness == 0) return SNK_ERR_REPLAY;
  if (freshness > w->high) return SNK_OK;
  uint64_t back = w->high - freshness;
  if (back >= SNK_AUTH_WINDOW) return SNK_ERR_REPLAY;
  return (w->seen >> back) & 1u ? SNK_ERR_REPLAY : SNK_OK;
}

void snk_replay_accept(snk_replay_t *w, uint64_t freshness) {
  if (freshness > w->high) {
    uint64_t shift = freshness - w->high;
    w->seen = shift >= SNK_AUTH_WINDOW ? 0u : w->seen << shift;
    w->seen |= 1u;
    w->high = freshness;
  } else {
    w->seen |= (uint64_t)1u << (w->high - freshness);
  }
}
