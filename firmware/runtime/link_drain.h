/*
 * The receive loop of every node: read frames until the link has none left,
 * a driver error, or `max_frames` (so a flooded link cannot starve the rest of
 * the pass; what is left is read on the next pass).
 */
#ifndef SNAKE_FIRMWARE_LINK_DRAIN_H
#define SNAKE_FIRMWARE_LINK_DRAIN_H

#include "hal.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A 1 ms pass at 500 kbit/s sees at most ~4 CAN frames and a 30 Hz uplink one
 * or two datagrams of <= 32 frames; 256 covers a full TWAI queue (32) plus
 * the whole lwIP mailbox (6 x 32) in one pass. */
#define SNK_DRAIN_MAX_FRAMES 256

typedef void (*snk_frame_handler_t)(void *ctx, const snk_frame_t *f);

/* Returns the number of frames handled; *rc_out (may be NULL) gets the last
 * recv result (0 = drained, < 0 = driver error, 1 = stopped at max_frames). */
unsigned snk_link_drain(const snk_link_t *link, unsigned max_frames, snk_frame_handler_t handle,
                        void *ctx, int *rc_out);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_LINK_DRAIN_H */
