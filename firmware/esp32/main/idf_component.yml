## IDF Component Manager manifest: mDNS left ESP-IDF in v5.0 for the registry.
dependencies:
  espressif/mdns: "^1.2"
  idf:
    version: ">=5.3,<5.6"
