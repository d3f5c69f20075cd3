"""Benchmarks of the robot link (issue targets: codec >= 1 M frames/s, p99 <= 5 ms).

Measured in one run and printed (no pass/fail here; tests never time anything):

* C codec: encode+decode frames/s of firmware/common/protocol.c (``snk_bench_protocol``);
* Python codec: encode+decode frames/s of snake.hw.protocol (the per-frame codec);
* control-loop latency at 30 Hz (send VALVE_CMD -> VALVE_STATE echo received), p50/p99,
  over loopback UDP to the ``snk_fw_sim`` process and over python-can ``virtual`` to the
  ctypes firmware bridge.

Usage: ``python tools/bench_protocol.py [--steps 300] [--build-dir DIR]``
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np

from snake.hw import fwsim
from snake.hw import protocol as p
from snake.hw.link import CanTransport, RobotLink, open_link

ROOT = Path(__file__).resolve().parents[1]


def bench_c(build: Path) -> dict:
    """Run the C codec benchmark executable."""
    out = subprocess.run([str(build / "snk_bench_protocol"), "400000"], check=True,
                         capture_output=True, text=True, timeout=120).stdout
    fields = dict(kv.split("=") for kv in out.split()[1:])
    return {"frames": int(fields["frames"]), "frames_per_s": float(fields["frames_per_s"])}


def bench_python(cycles: int = 20000) -> dict:
    """Encode+decode one 30 Hz cycle worth of frames ``cycles`` times."""
    msgs = [p.ValveCommand((100, -200, 300, -400), 1), p.ValveState((100, -200, 300, -400), 1),
            p.Status(1, 1, 1, 0, 0, 3)]
    msgs += [p.SensorData(i, 10 * i, -i, 1500, i) for i in range(p.NUM_SENSORS)]
    t0 = time.perf_counter()
    for _ in range(cycles):
        for m in msgs:
            f = p.encode(m)
            p.decode(f.can_id, f.data)
    dt = time.perf_counter() - t0
    n = cycles * len(msgs)
    return {"frames": n, "frames_per_s": n / dt}


def _loop(link: RobotLink, steps: int) -> dict:
    stats = link.run(lambda _s, t: np.rint(800 * np.sin(2 * np.pi * 1.0 * t + np.arange(4))),
                     steps)
    lat = stats.latency_percentiles((50, 99, 100))
    return {"steps": steps, "replies": stats.replies, "reply_timeouts": stats.reply_timeouts,
            "deadline_misses": stats.deadline_misses, "bad": stats.bad_total,
            "p50_ms": lat[50], "p99_ms": lat[99], "max_ms": lat[100]}


def bench_udp(build: Path, steps: int) -> dict:
    """30 Hz loop against the UDP firmware simulator on loopback."""
    with fwsim.UdpFirmwareSim(build, max_seconds=steps / 30.0 + 30) as sim:
        link = open_link(sim.url)
        try:
            return _loop(link, steps)
        finally:
            link.close()


def bench_can(build: Path, steps: int) -> dict:
    """30 Hz loop over python-can ``virtual`` to the in-process firmware bridge."""
    import can

    ch = f"bench-{uuid.uuid4().hex[:8]}"
    host, robot = can.Bus(interface="virtual", channel=ch), can.Bus(interface="virtual", channel=ch)
    try:
        with fwsim.CanFirmwareSim(robot, build, max_seconds=steps / 30.0 + 30):
            link = RobotLink(CanTransport(host, own_bus=False))
            try:
                return _loop(link, steps)
            finally:
                link.close()
    finally:
        robot.shutdown()
        host.shutdown()


def main(argv: list[str] | None = None) -> int:
    """Run all benchmarks and print the results (JSON with --json)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300, help="30 Hz loop steps per transport")
    ap.add_argument("--build-dir", type=Path, default=None)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    build = fwsim.build_firmware(args.build_dir, source_dir=ROOT / "firmware")
    if not (build / "snk_bench_protocol").is_file():
        subprocess.run(["cmake", "--build", str(build), "--target", "snk_bench_protocol"],
                       check=True, capture_output=True, timeout=300)
    res = {
        "c_codec": bench_c(build),
        "python_codec": bench_python(),
        "udp_loopback": bench_udp(build, args.steps),
        "can_virtual": bench_can(build, args.steps),
    }
    if args.json:
        sys.stdout.write(json.dumps(res, indent=2) + "\n")
    else:
        for name, r in res.items():
            cells = (f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in r.items())
            sys.stdout.write(f"{name:14s} " + " ".join(cells) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
