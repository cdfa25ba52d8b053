"""Simulated time source core: wall time -> simulated time, pause/resume, real-time factor.

    sim(wall) = sim_at_anchor + (wall - wall_at_anchor) * real_time_factor    (running)
    sim(wall) = sim_at_anchor                                                (paused)

Every change (pause, resume, a new real-time factor) re-anchors at the current wall time, so
simulated time is continuous and never goes backwards: a factor change bends the slope, it
never jumps. With `max_step_s`, one reading never advances more than that past the previous one:
when the publisher runs late (a starved host) simulated time slows down instead of jumping, so
the graph's timers skip no period and the real-time factor achieved shows the overload.
"""

from __future__ import annotations

import math

MAX_REAL_TIME_FACTOR = 1000.0


class SimClockError(Exception):
    """A clock setting out of range (carries the parameter name and value)."""

    def __init__(self, parameter: str, value: object, expected: str) -> None:
        self.parameter = parameter
        self.value = value
        self.expected = expected
        super().__init__(f'parameter {parameter}={value!r} is invalid: expected {expected}')


def check_real_time_factor(real_time_factor: float) -> float:
    """The factor as a float when it is in (0, MAX_REAL_TIME_FACTOR]; else SimClockError."""
    if isinstance(real_time_factor, bool) or not isinstance(real_time_factor, int | float) or not (
            math.isfinite(real_time_factor) and 0.0 < real_time_factor <= MAX_REAL_TIME_FACTOR):
        raise SimClockError('real_time_factor', real_time_factor,
                            f'a number in (0, {MAX_REAL_TIME_FACTOR}]')
    return float(real_time_factor)


class SimClock:
    """Piecewise-linear map from wall seconds to simulated seconds."""

    def __init__(self, wall_s: float, real_time_factor: float = 1.0, start_sim_s: float = 0.0,
                 paused: bool = False, max_step_s: float = math.inf) -> None:
        if not (math.isfinite(start_sim_s) and start_sim_s >= 0.0):
            raise SimClockError('start_sim_s', start_sim_s, 'a finite time >= 0')
        if not (max_step_s > 0.0):
            raise SimClockError('max_step_s', max_step_s, 'a time > 0 (inf: no limit)')
        self._max_step_s = float(max_step_s)
        self._rtf = check_real_time_factor(real_time_factor)
        self._wall_anchor_s = wall_s
        self._sim_anchor_s = start_sim_s
        self._paused = bool(paused)
        self._last_sim_s = start_sim_s

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second while running."""
        return self._rtf

    @property
    def paused(self) -> bool:
        """True while simulated time stands still."""
        return self._paused

    def now_sim_s(self, wall_s: float) -> float:
        """Simulated time at `wall_s` (monotonic even if the wall clock steps back)."""
        sim_s = self._sim_anchor_s
        if not self._paused:
            sim_s += max(wall_s - self._wall_anchor_s, 0.0) * self._rtf
        if sim_s > self._last_sim_s + self._max_step_s:  # late: slow down, drop the lag
            sim_s = self._last_sim_s + self._max_step_s
            self._sim_anchor_s, self._wall_anchor_s = sim_s, wall_s
        self._last_sim_s = max(self._last_sim_s, sim_s)
        return self._last_sim_s

    def _anchor(self, wall_s: float) -> None:
        self._sim_anchor_s = self.now_sim_s(wall_s)
        self._wall_anchor_s = wall_s

    def set_real_time_factor(self, real_time_factor: float, wall_s: float) -> None:
        """Change the slope from `wall_s` on, without a jump."""
        rtf = check_real_time_factor(real_time_factor)
        self._anchor(wall_s)
        self._rtf = rtf

    def pause(self, wall_s: float) -> None:
        """Freeze simulated time at its value at `wall_s`."""
        self._anchor(wall_s)
        self._paused = True

    def resume(self, wall_s: float) -> None:
        """Let simulated time run again from where it stood."""
        self._anchor(wall_s)
        self._paused = False
