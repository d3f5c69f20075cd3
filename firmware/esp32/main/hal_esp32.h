/* ESP-IDF implementations of the snake HAL tables (see ../README.md). */
#pragma once
#include "hal.h"

void snk_esp32_init_i2c(snk_i2c_t *out);
void snk_esp32_init_clock(snk_clock_t *out);
void snk_esp32_init_pwm(snk_pwm_t *out, const int gpio[SNK_PWM_CHANNELS]);
void snk_esp32_init_twai(snk_link_t *out, int tx_gpio, int rx_gpio);
/* WiFi STA must already be connected; binds UDP `port`, replies to the last sender. */
void snk_esp32_init_udp(snk_link_t *out, int port);
