/*
 * Encode+decode throughput of the C protocol codec (firmware/common).
 * Prints one line: "c_codec frames=N seconds=S frames_per_s=R" for a mix of the
 * frame types of one 30 Hz cycle (1 valve command, 1 valve state, 1 status,
 * 12 sensor frames). Run by tools/bench_protocol.py.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "protocol.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
  long cycles = argc > 1 ? atol(argv[1]) : 400000;
  snk_frame_t f;
  snk_msg_t m;
  long frames = 0;
  unsigned long check = 0;
  double t0 = now_s();
  for (long c = 0; c < cycles; ++c) {
    snk_valve_t v = {{(int16_t)(c % 1000), (int16_t)(-(c % 997)), 3, -4}, (uint8_t)c};
    snk_encode_valve_cmd(&v, &f);
    check += (unsigned)(snk_decode(&f, &m) == SNK_OK) + (unsigned)m.u.valve.duty[0];
    snk_encode_valve_state(&v, &f);
    check += (unsigned)(snk_decode(&f, &m) == SNK_OK);
    snk_status_t st = {1, 1, (uint8_t)c, 0, 0, (uint8_t)c};
    snk_encode_status(&st, &f);
    check += (unsigned)(snk_decode(&f, &m) == SNK_OK);
    for (uint8_t i = 0; i < SNK_NUM_SENSORS; ++i) {
      snk_sensor_data_t s = {i, (int16_t)c, (int16_t)(c >> 3), (int16_t)(-c), (uint8_t)(c & 63), 0};
      snk_encode_sensor_data(&s, &f);
      check += (unsigned)(snk_decode(&f, &m) == SNK_OK) + (unsigned)m.u.sensor.z;
    }
    frames += 3 + SNK_NUM_SENSORS;
  }
  double dt = now_s() - t0;
  printf("c_codec frames=%ld seconds=%.4f frames_per_s=%.0f check=%lu\n", frames, dt,
         (double)frames / dt, check);
  return 0;
}
