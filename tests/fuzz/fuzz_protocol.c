/*
 * libFuzzer target for the C protocol decoder (built by tools/fuzz.sh with
 * Debian clang: -fsanitize=fuzzer,address,undefined). Each input is used twice:
 * as one raw frame (id_lo id_hi len data...) and as a UDP datagram. Besides
 * "no crash / no sanitizer report", every accepted frame must re-encode to the
 * identical bytes (decode is the exact inverse of encode on valid frames).
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "protocol.h"

static void check_frame(const snk_frame_t *f) {
  snk_msg_t m;
  if (snk_decode(f, &m) != SNK_OK) return;
  snk_frame_t re;
  if (snk_encode(&m, &re) != SNK_OK) abort();
  if (re.id != f->id || re.len != f->len || memcmp(re.data, f->data, f->len) != 0) abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size >= 3) {
    snk_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = (uint16_t)(data[0] | (data[1] << 8));
    f.len = data[2];
    size_t n = size - 3 < SNK_MAX_LEN ? size - 3 : SNK_MAX_LEN;
    memcpy(f.data, data + 3, n);
    check_frame(&f);
  }
  snk_frame_t frames[SNK_UDP_MAX_FRAMES];
  int count = snk_udp_unpack(data, size, frames, SNK_UDP_MAX_FRAMES);
  for (int i = 0; i < count; ++i) check_frame(&frames[i]);
  if (count >= 0) {
    uint8_t buf[SNK_UDP_MAX_LEN];
    int n = snk_udp_pack(frames, (size_t)count, buf, sizeof(buf));
    if (n != (int)size || memcmp(buf, data, size) != 0) abort();
  }
  return 0;
}
