/* The head's link key and ESTOP latch in NVS (ESP-IDF; not built on the host).
 *
 * ESTOP latch: namespace "snake", u8 "estop" (1 latched, 0 released), written and
 * committed by the head node on every latch change (head_node.h); a missing
 * namespace or key reads as never written (SNK_STORE_EMPTY), any other error as
 * an error (the head then keeps the stop latched).
 * API: nvs.h (v5.3-v5.5): nvs_get_u8 returns ESP_ERR_NVS_NOT_FOUND for a missing
 * key; nvs_set_u8 changes storage only with nvs_commit; nvs_close does not commit.
 *
 * Link key: NVS first, then Kconfig.
 *
 * NVS: namespace "snake", key "psk", a 32-byte blob (nvs_partition_gen.py CSV
 * line `psk,data,hex2bin,<64 hex>` as printed by `snake keygen`). Kconfig:
 * CONFIG_SNAKE_LINK_KEY, 64 hex digits, parsed by snk_auth_key_from_hex
 * (common/secoc.c, host-tested). No valid key: an error, and the caller keeps
 * every valve vented (firmware never runs the link unauthenticated).
 * API: components/nvs_flash/include/nvs.h (v5.5): nvs_open returns
 * ESP_ERR_NVS_NOT_FOUND for a missing namespace in read-only mode;
 * nvs_get_blob takes the buffer size in *length and returns the stored size,
 * ESP_ERR_NVS_INVALID_LENGTH when the buffer is too small.
 */
#include "sdkconfig.h"
#if CONFIG_SNAKE_ROLE_HEAD /* head only: body nodes have no Wi-Fi link */
#include <string.h>

#include "esp_log.h"
#include "nvs.h"
#include "nvs_flash.h"
#include "sdkconfig.h"
#include "hal.h"
#include "hal_esp32.h"
#include "secoc.h"

static const char *TAG = "snk_key";

esp_err_t snk_esp32_init_nvs(void) {
  esp_err_t err = nvs_flash_init(); /* the Wi-Fi driver keeps calibration data in NVS too */
  if (err == ESP_ERR_NVS_NO_FREE_PAGES || err == ESP_ERR_NVS_NEW_VERSION_FOUND) {
    ESP_LOGW(TAG, "NVS partition full or from a newer IDF: erasing it");
    err = nvs_flash_erase();
    if (err == ESP_OK) err = nvs_flash_init();
  }
  return err;
}

esp_err_t snk_esp32_load_link_key(uint8_t key[SNK_AUTH_KEY_LEN]) {
  nvs_handle_t h;
  esp_err_t err = nvs_open("snake", NVS_READONLY, &h);
  if (err == ESP_OK) {
    uint8_t blob[SNK_AUTH_KEY_LEN];
    size_t len = sizeof(blob);
    err = nvs_get_blob(h, "psk", blob, &len);
    nvs_close(h);
    if (err == ESP_OK && len == SNK_AUTH_KEY_LEN) {
      memcpy(key, blob, sizeof(blob));
      memset(blob, 0, sizeof(blob));
      ESP_LOGI(TAG, "link key from NVS");
      return ESP_OK;
    }
    if (err == ESP_OK || err == ESP_ERR_NVS_INVALID_LENGTH) {
      ESP_LOGE(TAG, "NVS snake/psk is not a 32-byte blob: ignored");
    } else if (err != ESP_ERR_NVS_NOT_FOUND) {
      ESP_LOGE(TAG, "nvs_get_blob(snake/psk): %s", esp_err_to_name(err));
    }
  } else if (err != ESP_ERR_NVS_NOT_FOUND) {
    ESP_LOGE(TAG, "nvs_open(snake): %s", esp_err_to_name(err));
  }
  if (snk_auth_key_from_hex(CONFIG_SNAKE_LINK_KEY, key) == SNK_OK) {
    ESP_LOGI(TAG, "link key from sdkconfig");
    return ESP_OK;
  }
  ESP_LOGE(TAG, "no link key: run `snake keygen -o link.key` and provision it (docs/robot.md)");
  return ESP_ERR_NOT_FOUND;
}
static int estop_load(void *ctx, uint8_t *value) {
  (void)ctx;
  nvs_handle_t h;
  esp_err_t err = nvs_open("snake", NVS_READONLY, &h);
  if (err == ESP_ERR_NVS_NOT_FOUND) return SNK_STORE_EMPTY;
  if (err != ESP_OK) {
    ESP_LOGE(TAG, "nvs_open(snake): %s", esp_err_to_name(err));
    return -1;
  }
  err = nvs_get_u8(h, "estop", value);
  nvs_close(h);
  if (err == ESP_ERR_NVS_NOT_FOUND) return SNK_STORE_EMPTY;
  if (err != ESP_OK) {
    ESP_LOGE(TAG, "nvs_get_u8(snake/estop): %s", esp_err_to_name(err));
    return -1;
  }
  return SNK_OK;
}

static int estop_store(void *ctx, uint8_t value) {
  (void)ctx;
  nvs_handle_t h;
  esp_err_t err = nvs_open("snake", NVS_READWRITE, &h);
  if (err != ESP_OK) {
    ESP_LOGE(TAG, "nvs_open(snake, rw): %s", esp_err_to_name(err));
    return -1;
  }
  err = nvs_set_u8(h, "estop", value);
  if (err == ESP_OK) err = nvs_commit(h);
  nvs_close(h);
  if (err != ESP_OK) {
    ESP_LOGE(TAG, "storing the ESTOP latch: %s", esp_err_to_name(err));
    return -1;
  }
  return 0;
}

void snk_esp32_init_estop_store(snk_store_t *out) {
  out->ctx = NULL;
  out->load = estop_load;
  out->store = estop_store;
}
#endif /* CONFIG_SNAKE_ROLE_HEAD */
