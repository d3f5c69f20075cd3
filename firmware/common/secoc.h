/*
 * Authenticated UDP datagrams (AUTOSAR SecOC pattern) for the head's Wi-Fi
 * link: the ONE definition, mirrored by python/snake/hw/secoc.py and checked
 * by both against firmware/common/golden_secoc.txt.
 *
 * Threat model: an attacker on the Wi-Fi LAN can read, drop, delay, replay and
 * forge datagrams. The CAN bus inside the robot is trusted (no MAC on CAN).
 *
 * Layout (all integers little-endian):
 *
 *     0   'S' 'K' SNK_UDP_VERSION_AUTH count           (as a plain datagram)
 *     4   sender      SNK_SENDER_HOST / SNK_SENDER_ROBOT (no reflection)
 *     5   freshness   u64, strictly increasing per sender and key
 *     13  echo        u64, robot: highest host freshness it accepted (binds
 *                     its data to the host's session); host: 0
 *     21  count records  id_lo id_hi len data[len]
 *     end-16  MAC  = HMAC-SHA256(psk, bytes[0 .. end-16])[0..15]
 *
 * The pre-shared key is 256 bits. The robot accepts a host datagram only with
 * a valid MAC, sender HOST, and a freshness inside a 64-value sliding window
 * that was not seen before (RFC 4303-style bitmap); only such a datagram may
 * set the reply address. The host accepts robot datagrams only with a valid
 * MAC, sender ROBOT, echo >= the first freshness of its own session, and
 * (echo, freshness) strictly increasing.
 *
 * The MAC uses mbedTLS (ESP-IDF's copy on the ESP32, Debian's libmbedtls-dev on
 * the host build).
 */
#ifndef SNAKE_FIRMWARE_SECOC_H
#define SNAKE_FIRMWARE_SECOC_H

#include <stddef.h>
#include <stdint.h>

#include "protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SNK_UDP_VERSION_AUTH 3
#define SNK_SENDER_HOST 0x01
#define SNK_SENDER_ROBOT 0x02
#define SNK_AUTH_HEADER_LEN 21
#define SNK_AUTH_MAC_LEN 16
#define SNK_AUTH_KEY_LEN 32
#define SNK_AUTH_WINDOW 64
#define SNK_AUTH_MAX_LEN (SNK_AUTH_HEADER_LEN + SNK_UDP_MAX_FRAMES * (3 + SNK_MAX_LEN) + SNK_AUTH_MAC_LEN)

/* result codes beyond protocol.h's */
#define SNK_ERR_MAC (-7)    /* MAC mismatch, wrong sender or no key */
#define SNK_ERR_REPLAY (-8) /* freshness already seen or older than the window */

/* Truncated HMAC-SHA256 of buf[0..n-1] into mac[SNK_AUTH_MAC_LEN]; 0 or negative. */
int snk_auth_mac(const uint8_t key[SNK_AUTH_KEY_LEN], const uint8_t *buf, size_t n,
                 uint8_t mac[SNK_AUTH_MAC_LEN]);

/* Pack frames into an authenticated datagram; returns its length or SNK_ERR_ARG. */
int snk_auth_pack(const uint8_t key[SNK_AUTH_KEY_LEN], uint8_t sender, uint64_t freshness,
                  uint64_t echo, const snk_frame_t *frames, size_t n, uint8_t *buf, size_t cap);

/* Check format, sender and MAC (constant-time compare) and split the records
 * (not yet CRC-checked). Returns the number of frames, SNK_ERR_FORMAT or
 * SNK_ERR_MAC (also for a plain, unauthenticated datagram). The freshness is NOT checked here (see snk_replay_*). */
int snk_auth_unpack(const uint8_t key[SNK_AUTH_KEY_LEN], uint8_t sender, const uint8_t *buf,
                    size_t n, snk_frame_t *frames, size_t cap, uint64_t *freshness,
                    uint64_t *echo);

/* Parse a key given as exactly 64 hex digits (Kconfig SNAKE_LINK_KEY, key files):
 * SNK_OK, or SNK_ERR_ARG for anything else (wrong length, non-hex, all-zero key). */
int snk_auth_key_from_hex(const char *hex, uint8_t key[SNK_AUTH_KEY_LEN]);

/* Sliding replay window over a peer's freshness values. */
typedef struct {
  uint64_t high; /* highest accepted freshness (0 = none yet) */
  uint64_t seen; /* bit i: high - i accepted */
} snk_replay_t;

void snk_replay_init(snk_replay_t *w, uint64_t floor);
/* SNK_OK when `freshness` is new and inside the window (does not record it). */
int snk_replay_check(const snk_replay_t *w, uint64_t freshness);
/* Record an accepted freshness (call only after snk_replay_check said OK). */
void snk_replay_accept(snk_replay_t *w, uint64_t freshness);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_SECOC_H */
