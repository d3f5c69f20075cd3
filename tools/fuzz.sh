#!/usr/bin/env bash
# Fuzz the protocol decoders: the C one with libFuzzer (Debian clang) and the
# Python one with atheris, RUNS inputs each (default 1,000,000). Seeds are the
# golden frames (firmware/common/golden_frames.txt), so mutations start from
# valid CRCs. Fails on any crash, sanitizer report or round-trip mismatch.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
RUNS=${RUNS:-1000000}
OUT=build/fuzz
mkdir -p "$OUT/corpus_c" "$OUT/corpus_py"

# seed corpus from the golden vectors: each frame raw, and all of them as one datagram
"$PYTHON" - "$OUT" <<'PY'
import re
import sys
from pathlib import Path
out = Path(sys.argv[1])
frames = []
for line in Path("firmware/common/golden_frames.txt").read_text().splitlines():
    parts = line.split("#")[0].split()
    if parts[:1] == ["ok"]:
        frames.append((int(parts[2], 16), bytes.fromhex(parts[3])))
for i, (cid, data) in enumerate(frames):
    raw = bytes((cid & 0xFF, cid >> 8, len(data))) + data
    for d in ("corpus_c", "corpus_py"):
        (out / d / f"frame{i:02d}").write_bytes(raw)
version = int(re.search(r"#define SNK_UDP_VERSION (\d+)",
                        Path("firmware/common/protocol.h").read_text()).group(1))
dgram = bytes((0x53, 0x4B, version, len(frames))) + b"".join(
    bytes((c & 0xFF, c >> 8, len(d))) + d for c, d in frames)
for d in ("corpus_c", "corpus_py"):
    (out / d / "datagram").write_bytes(dgram)
PY

CLANG=${CLANG:-clang}
echo "== libFuzzer (C decoder), $RUNS runs =="
"$CLANG" -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -I firmware/common firmware/common/protocol.c tests/fuzz/fuzz_protocol.c -o "$OUT/fuzz_protocol"
start=$(date +%s.%N)
"$OUT/fuzz_protocol" -runs="$RUNS" -max_len=400 -seed=1 -print_final_stats=1 \
  "$OUT/corpus_c" 2>"$OUT/libfuzzer.log" || { tail -40 "$OUT/libfuzzer.log"; exit 1; }
end=$(date +%s.%N)
grep -E "stat::number_of_executed_units|Done" "$OUT/libfuzzer.log" | tail -2
echo "libFuzzer: $(awk "BEGIN{print $end-$start}") s"

echo "== atheris (Python decoder), $RUNS runs =="
start=$(date +%s.%N)
"$PYTHON" tests/fuzz/fuzz_protocol_py.py -runs="$RUNS" -max_len=400 -seed=1 \
  -print_final_stats=1 "$OUT/corpus_py" 2>"$OUT/atheris.log" || { tail -40 "$OUT/atheris.log"; exit 1; }
end=$(date +%s.%N)
grep -E "stat::number_of_executed_units|Done" "$OUT/atheris.log" | tail -2
echo "atheris: $(awk "BEGIN{print $end-$start}") s"

# Authenticated datagrams (firmware/common/secoc.c with mbedTLS, snake.hw.secoc with
# hmac): seeds are the golden authenticated datagrams, without their MAC so that the
# sealed variant of each is valid. HMAC per input: RUNS_SECOC (default RUNS / 5).
RUNS_SECOC=${RUNS_SECOC:-$((RUNS / 5))}
mkdir -p "$OUT/corpus_secoc"
"$PYTHON" - "$OUT/corpus_secoc" <<'PY'
import sys
from pathlib import Path
out = Path(sys.argv[1])
for i, line in enumerate(Path("firmware/common/golden_secoc.txt").read_text().splitlines()):
    parts = line.split()
    if parts[:1] == ["ok"]:
        (out / f"dgram{i:02d}").write_bytes(bytes.fromhex(parts[8])[:-16])
PY
echo "== libFuzzer (C authenticated decoder), $RUNS_SECOC runs =="
"$CLANG" -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -I firmware/common firmware/common/protocol.c firmware/common/secoc.c tests/fuzz/fuzz_secoc.c \
  -lmbedcrypto -o "$OUT/fuzz_secoc"
"$OUT/fuzz_secoc" -runs="$RUNS_SECOC" -max_len=400 -seed=1 -print_final_stats=1 \
  "$OUT/corpus_secoc" 2>"$OUT/libfuzzer_secoc.log" || { tail -40 "$OUT/libfuzzer_secoc.log"; exit 1; }
grep -E "stat::number_of_executed_units|Done" "$OUT/libfuzzer_secoc.log" | tail -2
echo "== atheris (Python authenticated decoder), $RUNS_SECOC runs =="
"$PYTHON" tests/fuzz/fuzz_secoc_py.py -runs="$RUNS_SECOC" -max_len=400 -seed=1 \
  -print_final_stats=1 "$OUT/corpus_secoc" 2>"$OUT/atheris_secoc.log" \
  || { tail -40 "$OUT/atheris_secoc.log"; exit 1; }
grep -E "stat::number_of_executed_units|Done" "$OUT/atheris_secoc.log" | tail -2

# The robot's session rules (runtime/udp_link.c): sequences of raw and sealed datagrams
# against the epoch / age / session / window / reply-address invariants.
echo "== libFuzzer (C session rules of the UDP link), $RUNS_SECOC runs =="
"$CLANG" -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -I firmware/common -I firmware/hal -I firmware/runtime firmware/common/protocol.c \
  firmware/common/secoc.c firmware/runtime/udp_link.c tests/fuzz/fuzz_udp_link.c \
  -lmbedcrypto -o "$OUT/fuzz_udp_link"
mkdir -p "$OUT/corpus_udp_link"
"$OUT/fuzz_udp_link" -runs="$RUNS_SECOC" -max_len=600 -seed=1 -print_final_stats=1 \
  "$OUT/corpus_udp_link" 2>"$OUT/libfuzzer_udp_link.log" \
  || { tail -40 "$OUT/libfuzzer_udp_link.log"; exit 1; }
grep -E "stat::number_of_executed_units|Done" "$OUT/libfuzzer_udp_link.log" | tail -2
