/*
 * libFuzzer target for the authenticated-datagram decoder (common/secoc.c, built
 * by tools/fuzz.sh with mbedTLS). Each input is used twice: as a datagram as
 * received (only its MAC check and header parsing are reachable: a random MAC
 * never verifies), and sealed with a valid MAC appended, which drives the
 * record parser behind the MAC. Every accepted datagram must re-pack to the
 * identical bytes; no crash or sanitizer report.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "secoc.h"

static const uint8_t kKey[SNK_AUTH_KEY_LEN] = {7, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15,
                                               16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31};

static void check(const uint8_t *buf, size_t n) {
  snk_frame_t frames[SNK_UDP_MAX_FRAMES];
  snk_auth_hdr_t hdr;
  int count = snk_auth_unpack(kKey, SNK_SENDER_HOST, buf, n, frames, SNK_UDP_MAX_FRAMES, &hdr);
  if (count < 0) return;
  uint8_t re[SNK_AUTH_MAX_LEN];
  int m = snk_auth_pack(kKey, &hdr, frames, (size_t)count, re, sizeof(re));
  /* freshness 0 is refused by the packer: such a datagram is never accepted by the window */
  if (hdr.freshness == 0) {
    if (m != SNK_ERR_ARG) abort();
    return;
  }
  if (m != (int)n || memcmp(re, buf, n) != 0) abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  check(data, size);
  if (size <= SNK_AUTH_MAX_LEN - SNK_AUTH_MAC_LEN) {
    uint8_t sealed[SNK_AUTH_MAX_LEN];
    memcpy(sealed, data, size);
    if (snk_auth_mac(kKey, sealed, size, sealed + size) != SNK_OK) abort();
    check(sealed, size + SNK_AUTH_MAC_LEN);
  }
  return 0;
}
