#include "pin_map.h"

#include <stdio.h>

static int exists(int g) { return (g >= 0 && g <= 19) || (g >= 21 && g <= 23) || (g >= 25 && g <= 27) || (g >= 32 && g <= 39); }

/* why a pin is unfit as a quiet output, or NULL */
static const char *output_problem(int g) {
  if (!exists(g)) return "not a GPIO of the ESP32";
  if (g == 0 || g == 2 || g == 5 || g == 12 || g == 15) return "a strapping pin";
  if (g == 1 || g == 3) return "UART0 (boot log, flashing)";
  if (g == 14) return "driven during boot";
  if (g == 13) return "a JTAG pin";
  if ((g >= 6 && g <= 11) || g == 16 || g == 17) return "a flash/PSRAM pin";
  if (g >= 34) return "input-only";
  return NULL;
}

int snk_pin_quiet_output(int gpio) { return output_problem(gpio) == NULL; }

int snk_pin_input(int gpio) { return snk_pin_quiet_output(gpio) || (gpio >= 34 && gpio <= 39); }

int snk_pin_map_check(const snk_pin_map_t *map, char *why, size_t n) {
  int pins[SNK_PWM_CHANNELS + 4];
  char names[SNK_PWM_CHANNELS + 4][12];
  int k = 0;
  for (int i = 0; i < SNK_PWM_CHANNELS; ++i, ++k) {
    pins[k] = map->valve[i];
    snprintf(names[k], sizeof(names[k]), "valve %d", i);
  }
  pins[k] = map->can_tx;
  snprintf(names[k++], sizeof(names[0]), "CAN TX");
  pins[k] = map->i2c_sda;
  snprintf(names[k++], sizeof(names[0]), "I2C SDA");
  pins[k] = map->i2c_scl;
  snprintf(names[k++], sizeof(names[0]), "I2C SCL");
  pins[k] = map->can_rx;
  snprintf(names[k++], sizeof(names[0]), "CAN RX");
  for (int i = 0; i < k; ++i) {
    const char *p = i == k - 1 ? (snk_pin_input(pins[i]) ? NULL : output_problem(pins[i]))
                               : output_problem(pins[i]);
    if (p) {
      if (why && n) snprintf(why, n, "%s: GPIO%d is %s", names[i], pins[i], p);
      return -1;
    }
    for (int j = 0; j < i; ++j)
      if (pins[j] == pins[i]) {
        if (why && n) snprintf(why, n, "%s: GPIO%d is also %s", names[i], pins[i], names[j]);
        return -1;
      }
  }
  if (why && n) why[0] = '\0';
  return 0;
}
