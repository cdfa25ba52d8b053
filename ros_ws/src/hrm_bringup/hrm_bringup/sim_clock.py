"""Pacing of the lockstep clock: when a granted instant may be released in wall time.

Pacing never changes a result, only when it is seen: the lockstep decides *which* instant comes
next, the pacer *when* (wall time) it may be granted.

    release(instant) = wall_at_anchor + (instant - sim_at_anchor) / real_time_factor

`real_time_factor` 0 means unpaced: every instant is released at once (as fast as the machine
allows). Every change (pause, resume, a new factor) re-anchors at the current instant, so
simulated time never jumps; a graph slower than the factor re-anchors when it falls more than
`max_lag_s` behind (it runs as fast as it can, it does not rush to catch up).
"""

from __future__ import annotations

import math

from hrm_msgs_py.errors import ConfigError

MAX_REAL_TIME_FACTOR = 1000.0
UNPACED = 0.0


def check_real_time_factor(real_time_factor: float) -> float:
    """The factor as a float when it is 0 (unpaced) or in (0, MAX_REAL_TIME_FACTOR]."""
    if (
        isinstance(real_time_factor, bool)
        or not isinstance(real_time_factor, int | float)
        or not (
            math.isfinite(real_time_factor) and 0.0 <= real_time_factor <= MAX_REAL_TIME_FACTOR
        )
    ):
        raise ConfigError(
            'real_time_factor',
            real_time_factor,
            f'0 (unpaced) or a number in (0, {MAX_REAL_TIME_FACTOR}]',
        )
    return float(real_time_factor)


class Pacer:
    """Maps granted instants to the wall times at which they may be released."""

    def __init__(
        self, real_time_factor: float, paused: bool = False, max_lag_s: float = 0.2
    ) -> None:
        self._rtf = check_real_time_factor(real_time_factor)
        self.paused = bool(paused)
        self.max_lag_s = max_lag_s
        self._anchor: tuple[float, float] | None = None  # (sim_s, wall_s)

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second (0: unpaced)."""
        return self._rtf

    def release_wall_s(self, instant_s: float, wall_s: float) -> float | None:
        """Wall time at which `instant_s` may be granted (None while paused)."""
        if self.paused:
            return None
        if self._rtf == UNPACED:
            return wall_s
        if self._anchor is None:
            self._anchor = (instant_s, wall_s)
        sim_anchor, wall_anchor = self._anchor
        release = wall_anchor + (instant_s - sim_anchor) / self._rtf
        if wall_s - release > self.max_lag_s:
            self._anchor = (instant_s, wall_s)
            return wall_s
        return release

    def set_real_time_factor(self, real_time_factor: float) -> None:
        """A new factor from the next instant on (re-anchored there)."""
        self._rtf = check_real_time_factor(real_time_factor)
        self._anchor = None

    def pause(self) -> None:
        """No instant is released until resume()."""
        self.paused = True

    def resume(self) -> None:
        """Release instants again, paced from the next one on."""
        self.paused = False
        self._anchor = None
