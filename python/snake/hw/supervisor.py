"""Link supervision of the host loop: is the robot answering, are its sensors fresh?

:class:`LinkSupervisor` is called once per control period by
:class:`snake.hw.loop.HostLoop`. The link is *healthy* while all three are fresh:

* the ``VALVE_STATE`` echo of a command (the head applies our commands),
* the head's ``STATUS`` heartbeat (sent with every echo and every 100 ms when idle),
* every sensor frame (on UDP the head forwards all 12 with each echo; on CAN they
  are on the bus), i.e. the reflex is fed with current contact.

Each is fresh when younger than ``timeout_s`` (default 0.2 s: six periods at 30 Hz,
twice the head's 100 ms watchdog). While not healthy the loop sends the safe state
(all chambers vented) instead of the policy's command and warns once; when the link
is healthy again it resumes. The run stops when the robot never answered within
``first_reply_s`` or a loss lasted longer than ``max_loss_s``; ``snake run`` then
exits non-zero. The counters (loss periods and time, stale-sensor time, vented time
from the STATUS ``SAFE`` flag, watchdog trips from the head's STATUS counter) go into
the run's summary.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from snake.hw import protocol as p

log = logging.getLogger(__name__)

#: The head's valve-command watchdog [s] (``SNK_WATCHDOG_MS``, firmware/head_node).
HEAD_WATCHDOG_S = 0.1


@dataclass
class SupervisionStats:
    """Counters of a :class:`LinkSupervisor` (times in seconds)."""

    loss_periods: int = 0
    lost_s: float = 0.0
    longest_loss_s: float = 0.0
    stale_sensor_s: float = 0.0
    vented_s: float = 0.0
    watchdog_trips: int = 0
    never_answered: bool = False
    stopped: str = ""


class LinkSupervisor:
    """Freshness of echoes, heartbeats and sensor frames; decides drive / vent / stop.

    Parameters
    ----------
    timeout_s : float
        Age [s] beyond which an echo, heartbeat or sensor frame is stale.
    max_loss_s : float
        A loss longer than this [s] stops the run.
    first_reply_s : float
        The robot must have answered within this long [s] of the start.
    """

    def __init__(self, timeout_s: float = 0.2, max_loss_s: float = 2.0,
                 first_reply_s: float = 1.0) -> None:
        if not (timeout_s > 0 and max_loss_s > 0 and first_reply_s > 0):
            raise ValueError("supervision times must be positive")
        self.timeout_s = float(timeout_s)
        self.max_loss_s = float(max_loss_s)
        self.first_reply_s = float(first_reply_s)
        self.stats = SupervisionStats()
        self._t0: float | None = None
        self._last: float | None = None
        self._lost_since: float | None = None
        self._wdt0: int | None = None

    def problems(self, state, now: float) -> list[str]:
        """What is stale now (empty: healthy)."""
        out = []
        for name, stamp in (("valve echo", state.echo_stamp), ("STATUS", state.status_stamp)):
            if not now - stamp <= self.timeout_s:  # nan (never) is stale too
                out.append(name)
        age = now - state.sensor_stamp
        stale = ~(age <= self.timeout_s)
        if np.any(stale):
            out.append(f"sensors {np.flatnonzero(stale).tolist()}")
        return out

    def check(self, state, now: float) -> bool:
        """Account the period ending ``now``; True = drive, False = send the safe state.

        Sets ``stats.stopped`` (and returns False) when the run must end.
        """
        st = self.stats
        if self._t0 is None:
            self._t0 = self._last = now
        dt = now - self._last
        self._last = now
        head = state.body_status.get(1)
        if head is not None:
            if self._wdt0 is None:
                self._wdt0 = head.err_count
            st.watchdog_trips = (head.err_count - self._wdt0) & 0xFFFF
        if state.head_flags & p.STATUS_SAFE and not math.isnan(state.status_stamp):
            st.vented_s += dt
        age = now - state.sensor_stamp
        if np.any(~(age <= self.timeout_s)):
            st.stale_sensor_s += dt
        problems = self.problems(state, now)
        if math.isnan(state.echo_stamp):
            if now - self._t0 > self.first_reply_s:
                st.never_answered = True
                st.stopped = f"the robot never answered within {self.first_reply_s:g} s"
                st.stopped += f" ({state.silence})" if getattr(state, "silence", "") else ""
            return not problems and not st.stopped
        if not problems:
            if self._lost_since is not None:
                log.warning("link back after %.2f s: driving again", now - self._lost_since)
                self._lost_since = None
            return True
        if self._lost_since is None:
            self._lost_since = now
            st.loss_periods += 1
            log.warning("link lost (%s stale > %.0f ms): venting every chamber until it is back",
                        ", ".join(problems), self.timeout_s * 1e3)
        st.lost_s += dt
        lost = now - self._lost_since
        st.longest_loss_s = max(st.longest_loss_s, lost)
        if lost > self.max_loss_s:
            st.stopped = f"link lost for {lost:.2f} s (> {self.max_loss_s:g} s allowed)"
        return False
