#include "failsafe.h"

#include <string.h>

unsigned snk_vent_all(const snk_pwm_t *pwm) {
  unsigned failed = 0;
  for (unsigned ch = 0; ch < SNK_PWM_CHANNELS; ++ch)
    if (pwm->set_duty(pwm->ctx, ch, 0) != 0) ++failed;
  return failed;
}

unsigned snk_failsafe_init(snk_failsafe_t *fs, const snk_pwm_t *pwm, const snk_oneshot_t *timer,
                           uint32_t timeout_ms) {
  memset(fs, 0, sizeof(*fs));
  fs->pwm = pwm;
  fs->timer = timer;
  fs->timeout_ms = timeout_ms;
  unsigned failed = snk_vent_all(pwm);
  fs->vent_errors += failed;
  return failed;
}

int snk_failsafe_feed(snk_failsafe_t *fs) {
  if (fs->timer->arm(fs->timer->ctx, fs->timeout_ms) != 0) {
    ++fs->arm_errors;
    return -1;
  }
  return 0;
}

void snk_failsafe_expire(snk_failsafe_t *fs) {
  fs->vent_errors += snk_vent_all(fs->pwm);
  fs->fired = fs->fired + 1u;
}

int snk_failsafe_take_fired(snk_failsafe_t *fs) {
  uint32_t f = fs->fired;
  if (f == fs->fired_seen) return 0;
  fs->fired_seen = f;
  return 1;
}
