/*
 * ESP32 (WROOM-32, no PSRAM) pin rules for the snake nodes, after the ESP-IDF
 * GPIO reference for the ESP32 (docs/en/api-reference/peripherals/gpio/esp32.inc,
 * v5.3-v5.5): pins that may drive a valve or the CAN transmitter must not be
 *   - a strapping pin (GPIO0, 2, 5, 12, 15: a driver holding one at the wrong
 *     level at reset changes the boot mode or the flash voltage),
 *   - a pin that toggles during boot (GPIO1/3 UART0 log and flashing, GPIO5,
 *     14 and 15 output signals before the application runs),
 *   - a JTAG pin (GPIO12..15),
 *   - a flash/PSRAM pin (GPIO6..11, 16, 17),
 *   - an input-only pin (GPIO34..39), or a GPIO the chip does not have.
 * The CAN receive line may use an input-only pin. No pin may be used twice.
 * The pins are Kconfig options (main/Kconfig.projbuild); the glue checks the
 * configured map at boot and refuses to drive anything when it is not clean.
 */
#ifndef SNAKE_FIRMWARE_PIN_MAP_H
#define SNAKE_FIRMWARE_PIN_MAP_H

#include <stddef.h>

#include "hal.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  int valve[SNK_PWM_CHANNELS]; /* PWM channel order (hal.h) */
  int can_tx, can_rx;
  int i2c_sda, i2c_scl;
} snk_pin_map_t;

/* 1 when `gpio` may be an output that must stay quiet through reset and boot. */
int snk_pin_quiet_output(int gpio);
/* 1 when `gpio` may be a plain input (CAN RX). */
int snk_pin_input(int gpio);

/* 0 when the map is clean; otherwise -1 and a reason (e.g. "valve 4: GPIO12 is
 * a strapping pin") in why[0..n). */
int snk_pin_map_check(const snk_pin_map_t *map, char *why, size_t n);

#ifdef __cplusplus
}
#endif

#endif /* SNAKE_FIRMWARE_PIN_MAP_H */
