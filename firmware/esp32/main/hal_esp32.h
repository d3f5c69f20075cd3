/* ESP-IDF implementations of the snake HAL tables (ESP-IDF v5.3-v5.5, see
 * ../README.md). No decisions here: every policy lives in plain C behind
 * firmware/hal/hal.h and is host-tested; this file maps HAL calls to driver
 * calls and turns every driver error into a HAL error. */
#pragma once
#include "esp_err.h"
#include "failsafe.h"
#include "hal.h"

/* esp_timer clock; delays follow firmware/runtime/delay_plan.h. */
void snk_esp32_init_clock(snk_clock_t *out);

/* I2C master bus (driver/i2c_master.h), 400 kHz, external pull-ups. On error
 * the table is still filled and every transfer fails (sensors report FAULT). */
esp_err_t snk_esp32_init_i2c(snk_i2c_t *out, int sda_gpio, int scl_gpio);

/* 8 LEDC channels at `freq_hz`, all at duty 0 (vented) when this returns OK. */
esp_err_t snk_esp32_init_pwm(snk_pwm_t *out, const int gpio[SNK_PWM_CHANNELS], uint32_t freq_hz);

/* TWAI 500 kbit/s, 32-frame receive queue, bus-error alerts. A failed install
 * is returned and retried by the link's start() (driven by the CAN monitor). */
esp_err_t snk_esp32_init_twai(snk_link_t *out, int tx_gpio, int rx_gpio);

/* esp_timer one-shot whose expiry calls snk_failsafe_expire(fs). */
esp_err_t snk_esp32_init_oneshot(snk_oneshot_t *out, snk_failsafe_t *fs);

/* Datagram table; receives nothing until snk_esp32_open_udp succeeded. */
void snk_esp32_init_dgram(snk_dgram_t *out);
/* Bind UDP `port` on all interfaces (Wi-Fi must be up). */
esp_err_t snk_esp32_open_udp(int port);

/* The hardware RNG (esp_fill_random) for the session epoch: call after Wi-Fi is up. */
void snk_esp32_init_rng(snk_rng_t *out);

/* The ESTOP latch in NVS (link_key_esp32.c): namespace "snake", u8 "estop". */
void snk_esp32_init_estop_store(snk_store_t *out);

/* NVS flash init (erased and re-initialised when full / from a newer IDF). */
esp_err_t snk_esp32_init_nvs(void);
/* The link key (link_key_esp32.c): NVS snake/psk, else CONFIG_SNAKE_LINK_KEY. */
esp_err_t snk_esp32_load_link_key(uint8_t key[32]);
