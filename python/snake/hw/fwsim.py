"""Start the host build of the robot firmware (``firmware/sim``) for the host link.

Two ways to reach the same C firmware logic (head node + 4 body nodes with
MLX90393 chip models, see ``firmware/sim/sim_robot.h``):

* :class:`UdpFirmwareSim` runs the ``snk_fw_sim`` executable as a separate
  process bound to a loopback UDP port (the head's WiFi link);
* :class:`CanFirmwareSim` loads ``libsnake_fwsim.so`` with ctypes and bridges it
  to a python-can bus in a background thread (python-can's ``virtual``
  interface is in-process, so the bridge lives in the test's process).

:func:`build_firmware` compiles both with CMake from ``firmware/`` when no build
is given (``SNAKE_FW_BUILD_DIR`` or an existing ``build/*/firmware``).
"""

from __future__ import annotations

import ctypes
import logging
import os
import select
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import snake
from snake import _core

log = logging.getLogger(__name__)

REPO_ROOT = Path(__file__).resolve().parents[3]
#: The firmware sources: the repository's ``firmware/`` in a checkout, else the copy
#: installed with the package (``snake/_firmware``, next to the compiled ``_core``).
FIRMWARE_DIR = REPO_ROOT / "firmware"
if not (FIRMWARE_DIR / "CMakeLists.txt").is_file():
    FIRMWARE_DIR = Path(_core.__file__).resolve().parent / "_firmware"


def default_build_dir() -> Path:
    """Where :func:`build_firmware` builds by default.

    ``build/fwsim`` of the repository checkout; in an installed package the user's
    cache (``$XDG_CACHE_HOME`` or ``~/.cache``) ``/snake/fwsim-VERSION``.
    """
    if (REPO_ROOT / "firmware" / "CMakeLists.txt").is_file():
        return REPO_ROOT / "build" / "fwsim"
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return cache / "snake" / f"fwsim-{snake.__version__}"


def _has_artifacts(d: Path) -> bool:
    return (d / "snk_fw_sim").is_file() and (d / "libsnake_fwsim.so").is_file()


def _older_than_sources(build: Path, src: Path) -> bool:
    built = (build / "snk_fw_sim").stat().st_mtime
    return any(f.stat().st_mtime > built for f in src.rglob("*") if f.suffix in (".c", ".h"))


def build_firmware(
    build_dir: str | os.PathLike | None = None,
    source_dir: str | os.PathLike | None = None,
    timeout_s: float = 300.0,
) -> Path:
    """Return a directory holding ``snk_fw_sim`` and ``libsnake_fwsim.so``, building if needed.

    Looks at ``build_dir``, then ``$SNAKE_FW_BUILD_DIR``, then the CMake trees
    ``build/ctest/firmware`` and ``build/hw-ctest/firmware`` of the repository;
    and :func:`default_build_dir`; otherwise configures ``source_dir`` (default
    :data:`FIRMWARE_DIR`: the checkout's or the installed copy) standalone into
    ``build_dir`` (default :func:`default_build_dir`) and builds the two targets.
    ``timeout_s`` bounds each CMake call [s].
    """
    candidates = []
    if build_dir is not None:
        candidates.append(Path(build_dir))
    if os.environ.get("SNAKE_FW_BUILD_DIR"):
        candidates.append(Path(os.environ["SNAKE_FW_BUILD_DIR"]))
    candidates += [REPO_ROOT / "build" / name / "firmware" for name in ("ctest", "hw-ctest")]
    src = Path(source_dir) if source_dir is not None else FIRMWARE_DIR
    own = default_build_dir()
    if _has_artifacts(own) and _older_than_sources(own, src):
        log.info("the firmware sources changed since %s was built: rebuilding", own)
    else:
        candidates.append(own)
    for c in candidates:
        if _has_artifacts(c):
            return c
    if not (src / "CMakeLists.txt").is_file():
        raise FileNotFoundError(f"firmware sources not found at {src}")
    out = Path(build_dir) if build_dir is not None else default_build_dir()
    log.info("building the firmware simulator from %s in %s (once)", src, out)
    for cmd in (["cmake", "-S", str(src), "-B", str(out), "-DCMAKE_BUILD_TYPE=Release"],
                ["cmake", "--build", str(out), "--target", "snk_fw_sim", "snake_fwsim",
                 "-j", "2"]):
        try:
            subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=timeout_s)
        except FileNotFoundError:
            raise FileNotFoundError("cmake not found: the firmware simulator is built with "
                                    "CMake and a C compiler (and libmbedtls-dev)") from None
        except subprocess.CalledProcessError as err:
            last = (err.stderr or err.stdout or "").strip().splitlines()[-3:]
            raise ChildProcessError(f"building the firmware simulator failed: "
                                    f"{' | '.join(last)}") from None
    if not _has_artifacts(out):
        raise FileNotFoundError(f"build in {out} did not produce the simulator")
    return out


class UdpFirmwareSim:
    """The ``snk_fw_sim`` process on a UDP port (loopback by default).

    Every start is a new boot of the robot: a new random session epoch (``epoch``).
    The ESTOP latch is kept in ``state_file`` across :meth:`restart` (NVS on the ESP32).

    Parameters
    ----------
    build_dir : path, optional
        Passed to :func:`build_firmware`.
    max_seconds : float
        The process exits by itself after this long [s] (bounded network loop).
    key_file : path, optional
        Link key file (``snake keygen``): only authenticated datagrams are accepted.
        Without it the simulator runs insecure (plain datagrams, local tests only).
    listen : str
        ``HOST:PORT`` to bind (``[::1]:0`` for IPv6; port 0 = a free one).
    state_file : path, optional
        Where the head keeps its ESTOP latch; default: a file in a private temporary
        directory that lives as long as this object.
    """

    def __init__(
        self, build_dir: str | os.PathLike | None = None, max_seconds: float = 60.0,
        key_file: str | os.PathLike | None = None, listen: str = "127.0.0.1:0",
        state_file: str | os.PathLike | None = None,
    ) -> None:
        self._exe = build_firmware(build_dir) / "snk_fw_sim"
        self._auth = ["--key", str(key_file)] if key_file is not None else ["--insecure"]
        self._tmp = None
        if state_file is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="snk-fwsim-")
            state_file = Path(self._tmp.name) / "estop.state"
        self.state_file = Path(state_file)
        self.max_seconds = float(max_seconds)
        self.log = ""
        self.boots = 0
        self._start(listen)

    def _start(self, listen: str) -> None:
        self.proc = subprocess.Popen(
            [str(self._exe), "--listen", listen, *self._auth, "--state", str(self.state_file),
             "--max-seconds", str(self.max_seconds)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, bufsize=0,  # unbuffered: select
        )
        line = self.proc.stdout.readline().decode(errors="replace")
        if not line.startswith("port "):
            err = self.stop().strip()
            raise ChildProcessError(f"snk_fw_sim did not start: {err or line!r}")
        self.port = int(line.split()[1])
        # the session epoch follows at once; a simulator built before sessions prints
        # nothing more (and would not understand this host): refuse it
        ready, _, _ = select.select([self.proc.stdout], [], [], 5.0)
        epoch = self.proc.stdout.readline().decode(errors="replace").split() if ready else []
        if len(epoch) != 2 or epoch[0] != "epoch":
            self.stop()
            raise ChildProcessError(f"{self._exe} prints no session epoch: built from older "
                                    "firmware sources; delete its build directory to rebuild")
        self.epoch = int(epoch[1], 16)
        host = listen.rpartition(":")[0]
        self._listen_host = host
        self.host = host if host not in ("", "0.0.0.0") else "127.0.0.1"
        if host == "[::]":
            self.host = "[::1]"
        self.boots += 1

    def restart(self) -> str:
        """Reboot the robot: stop the process, start it again on the same port.

        Returns the stopped run's stderr (its final counters).
        """
        log_text = self._terminate(5.0)
        self._start(f"{self._listen_host}:{self.port}")
        return log_text

    @property
    def url(self) -> str:
        """``udp://HOST:PORT`` for :func:`snake.hw.link.open_link`."""
        return f"udp://{self.host}:{self.port}"

    def _terminate(self, timeout: float) -> str:
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            _, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
        self.log = (err or b"").decode(errors="replace")
        return self.log

    def stop(self, timeout: float = 5.0) -> str:
        """Terminate the process (and drop a default state file); returns its stderr."""
        log_text = self._terminate(timeout)
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
        return log_text

    def __enter__(self) -> UdpFirmwareSim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


class FirmwareLib:
    """ctypes binding of ``libsnake_fwsim.so`` (``firmware/sim/sim_robot.h``)."""

    def __init__(self, build_dir: str | os.PathLike | None = None) -> None:
        lib = ctypes.CDLL(str(build_firmware(build_dir) / "libsnake_fwsim.so"))
        u8p = ctypes.POINTER(ctypes.c_uint8)
        lib.snk_sim_create.restype = ctypes.c_void_p
        lib.snk_sim_create.argtypes = [ctypes.c_int, ctypes.c_uint32]
        lib.snk_sim_destroy.argtypes = [ctypes.c_void_p]
        lib.snk_sim_step.argtypes = [ctypes.c_void_p, ctypes.c_uint32]
        lib.snk_sim_push.argtypes = [ctypes.c_void_p, ctypes.c_uint16, ctypes.c_uint8, u8p]
        lib.snk_sim_pop.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint16), u8p, u8p]
        lib.snk_sim_pwm.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint16)]
        lib.snk_sim_head_counters.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint32)]
        lib.snk_sim_set_bus_state.argtypes = [ctypes.c_void_p, ctypes.c_int]
        lib.snk_sim_inject_i2c_failures.argtypes = [
            ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_uint32]
        self.lib = lib


class CanFirmwareSim:
    """The firmware (CAN variant) bridged to a python-can bus in a thread.

    Parameters
    ----------
    bus : can.BusABC
        The robot's end of the bus (e.g. a second ``virtual`` bus on the same
        channel as the host's).
    build_dir : path, optional
        Passed to :func:`build_firmware`.
    max_seconds : float
        The bridge thread stops by itself after this long [s].
    """

    COUNTER_NAMES = ("accepted", "seq_rejects", "bad_frames", "wdt_trips", "bus_off_events",
                     "reports_sent", "safe", "synced")

    def __init__(self, bus, build_dir: str | os.PathLike | None = None,
                 max_seconds: float = 60.0) -> None:
        import can

        self._can = can
        self.bus = bus
        self._lib = FirmwareLib(build_dir).lib
        self._sim = self._lib.snk_sim_create(0, 0)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._max_seconds = max_seconds
        self._thread = threading.Thread(target=self._loop, name="fwsim-can", daemon=True)
        self._t0 = time.monotonic()
        self._thread.start()

    def _now_ms(self) -> int:
        return int((time.monotonic() - self._t0) * 1000) & 0xFFFFFFFF

    def _loop(self) -> None:
        lib, sim = self._lib, self._sim
        cid = ctypes.c_uint16()
        ln = ctypes.c_uint8()
        buf = (ctypes.c_uint8 * 8)()
        deadline = self._t0 + self._max_seconds
        while not self._stop.is_set() and time.monotonic() < deadline:
            msg = self.bus.recv(timeout=0.001)  # 1 ms scheduler tick
            with self._lock:
                for _ in range(64):
                    if msg is None:
                        break
                    if not msg.is_error_frame and not msg.is_extended_id:
                        data = bytes(msg.data)[:8]
                        arr = (ctypes.c_uint8 * 8).from_buffer_copy(data.ljust(8, b"\0"))
                        lib.snk_sim_push(sim, msg.arbitration_id, len(msg.data), arr)
                    msg = self.bus.recv(timeout=0)
                lib.snk_sim_step(sim, self._now_ms())
                out = []
                while lib.snk_sim_pop(sim, ctypes.byref(cid), ctypes.byref(ln), buf):
                    out.append((cid.value, bytes(buf[: ln.value])))
            for can_id, data in out:
                try:
                    self.bus.send(self._can.Message(arbitration_id=can_id, data=data,
                                                    is_extended_id=False))
                except self._can.CanError as err:
                    log.debug("fwsim CAN send failed: %s", err)

    def counters(self) -> dict[str, int]:
        """Head-node counters (accepted commands, watchdog trips, ...)."""
        arr = (ctypes.c_uint32 * 8)()
        with self._lock:
            self._lib.snk_sim_head_counters(self._sim, arr)
        return dict(zip(self.COUNTER_NAMES, list(arr), strict=True))

    def pwm(self) -> list[int]:
        """Per-mille duty of the 8 valve channels (2i = left, 2i+1 = right of link i)."""
        arr = (ctypes.c_uint16 * 8)()
        with self._lock:
            self._lib.snk_sim_pwm(self._sim, arr)
        return list(arr)

    def set_bus_off(self, off: bool) -> None:
        """Simulate CAN bus-off seen by the head (True) or recovery (False)."""
        with self._lock:
            self._lib.snk_sim_set_bus_state(self._sim, 2 if off else 0)

    def stop(self) -> None:
        """Stop the thread and free the simulator (the bus is left open)."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        with self._lock:
            if self._sim:
                self._lib.snk_sim_destroy(self._sim)
                self._sim = None

    def __enter__(self) -> CanFirmwareSim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
