#include "link_drain.h"

unsigned snk_link_drain(const snk_link_t *link, unsigned max_frames, snk_frame_handler_t handle,
                        void *ctx, int *rc_out) {
  unsigned n = 0;
  int rc = 1;
  while (n < max_frames) {
    snk_frame_t f;
    rc = link->recv(link->ctx, &f);
    if (rc <= 0) break;
    handle(ctx, &f);
    ++n;
  }
  if (rc_out) *rc_out = rc;
  return n;
}
