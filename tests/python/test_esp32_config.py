"""The ESP-IDF project's configuration, read as text (no ESP-IDF toolchain here).

The node role must reach the compiler (a Kconfig choice -> CONFIG_SNAKE_BODY in
sdkconfig.h), and the ESP32 build must compile the same firmware sources as the
host build that the tests run.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ESP = ROOT / "firmware" / "esp32"


def test_the_role_is_a_kconfig_choice_that_sets_the_body_number():
    kconfig = (ESP / "main" / "Kconfig.projbuild").read_text()
    choice = re.search(r"choice SNAKE_ROLE(.*?)endchoice", kconfig, re.S).group(1)
    roles = re.findall(r"config (SNAKE_ROLE_\w+)", choice)
    assert roles == ["SNAKE_ROLE_HEAD"] + [f"SNAKE_ROLE_BODY{b}" for b in range(2, 6)]
    body = re.search(r"config SNAKE_BODY\n\s+int\n((?:\s+default .*\n)+)", kconfig).group(1)
    mapping = dict(re.findall(r"default (\d) if (SNAKE_ROLE_\w+)", body))
    assert mapping == {str(b): r for b, r in zip(range(1, 6), roles, strict=True)}
    app = (ESP / "main" / "app_main.c").read_text()
    assert "#define SNK_BODY CONFIG_SNAKE_BODY" in app
    assert "#ifndef SNK_BODY" not in app  # no silent fallback to the head
    # a -DSNK_BODY on the idf.py line is refused instead of silently ignored
    top = (ESP / "CMakeLists.txt").read_text()
    assert re.search(r"if\(DEFINED SNK_BODY\)\s+message\(FATAL_ERROR", top)
    main = (ESP / "main" / "CMakeLists.txt").read_text()
    assert "SNK_BODY" not in main.split("idf_component_register")[1]
    for b, role in zip(range(1, 6), roles, strict=True):
        lines = [ln for ln in (ESP / "roles" / f"b{b}.defaults").read_text().splitlines()
                 if ln and not ln.startswith("#")]
        assert lines == [f"CONFIG_{role}=y"]


def test_the_esp32_build_compiles_the_host_tested_sources():
    host = (ROOT / "firmware" / "CMakeLists.txt").read_text()
    lib = re.search(r"add_library\(snake_fw STATIC(.*?)\)", host, re.S).group(1)
    runtime = re.search(r"set\(SNAKE_FW_RUNTIME_SOURCES(.*?)\)", host, re.S).group(1)
    host_srcs = set(re.findall(r"[\w/]+\.c", lib + runtime))
    esp = (ESP / "main" / "CMakeLists.txt").read_text()
    esp_srcs = {s.removeprefix("${fw}/") for s in re.findall(r'"(\$\{fw\}/[\w/]+\.c)"', esp)}
    assert host_srcs == esp_srcs
    assert "mbedtls" in re.search(r"REQUIRES(.*?)\)", esp, re.S).group(1).split()
    manifest = (ESP / "main" / "idf_component.yml").read_text()
    assert "espressif/mdns" in manifest


def test_head_only_settings_depend_on_the_head_role():
    kconfig = (ESP / "main" / "Kconfig.projbuild").read_text()
    for name in ("SNAKE_LINK_KEY", "SNAKE_MDNS_HOSTNAME", "SNAKE_WIFI_SSID", "SNAKE_UDP_PORT"):
        block = re.search(rf"config {name}\n(.*?)(?=\n    config |\n    menu |\nendmenu)", kconfig,
                          re.S).group(1)
        assert "depends on SNAKE_ROLE_HEAD" in block, name
    assert re.search(r"config SNAKE_UDP_PORT\n.*?default 9750", kconfig, re.S)
    defaults = (ESP / "sdkconfig.defaults").read_text()
    assert "SNAKE_LINK_KEY" not in defaults  # keys never go in a committed file
