/* The head's link key (ESP-IDF; not built on the host): NVS first, then Kconfig.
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
#endif /* CONFIG_SNAKE_ROLE_HEAD */
