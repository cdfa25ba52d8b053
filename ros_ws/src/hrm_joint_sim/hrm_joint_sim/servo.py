"""Servo model of one joint: tracks a position/velocity set-point within its limits.

The model integrates in fixed steps of `step_s` (simulated time) and is advanced lazily to the
current time (`advance_to`), so a joint controller costs nothing between bus transfers.

Per step, with the encoder reading `measured` (true position + drift offset, quantized to
`encoder_lsb_rad`):

    target  = p_cmd + v_cmd * min(t - t_cmd, watchdog_s)     (TRACK; HOLD: the stopping point)
    v_des   = v_ff + position_gain_1_s * (target - measured), clipped to +-speed_limit_rad_s
              (no correction within one encoder step: no limit cycle at the resolution)
    v       = v_des clipped to [v_prev - a*dt, v_prev + a*dt]   (acceleration limit)
    v       capped by the discrete braking curve toward the hard limit ahead
    p       = p + v * dt, clipped to the hard limits (never exceeded)

Invariants (tested): the true position never leaves [position_min_rad, position_max_rad],
|v| <= speed_limit_rad_s and |v_k+1 - v_k| <= accel_limit_rad_s2 * step_s (except at the onset of
the `stuck` fault, a jam). The controller closes its loop on the link-side encoder, so an
encoder drift moves the true joint away from what it reports, as a real drifting encoder does,
until the cross-check below catches it.

TRACKING_ERROR, either of:
- a stall (a jam): the drive demands at least STALL_SPEED_FRACTION of the speed limit (after the
  braking caps: pushing at a hard limit is no stall) while the motor-side encoder has not moved
  for `stall_time_s`. A free joint moves an encoder step within a few ms of any demand, so a
  jam in motion is seen within one poll; a jammed joint that is asked to stand still cannot
  be told from a free one;
- in TRACK, the set-point is more than `tracking_error_limit_rad` from the encoder while the
  joint is not closing the gap at half its speed limit or more, for longer than twice the time
  it needs to reach full speed (a large set-point step that the joint is accelerating toward or
  catching up on at full speed is not a fault).

ENCODER: the reading is out of range, or the link-side encoder (the one the loop closes on) and
the motor-side encoder (through the gearbox) disagree by more than `encoder_mismatch_limit_rad`:
a drifting encoder is seen after limit / drift rate (0.05 s at 0.02 rad/s with the default).
From then until a reset the loop closes on the motor-side encoder, so a joint told to hold
does hold instead of following its drifting reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.parameters import strict_float
from hrm_msgs_py.protocol.joint_bus import JointCommand
from hrm_msgs_py.protocol.states import JointFault, JointMode

ENCODER_RANGE_RAD = 7.9
"""Largest encoder reading |angle| the joint reports (inside the link codec's +-8 rad)."""
MAX_STEPS_PER_ADVANCE = 4000
"""A longer time jump (a paused clock resumed, say) skips ahead instead of integrating."""
_SERVO_FAULTS = JointFault.TRACKING_ERROR | JointFault.ENCODER
STALL_SPEED_FRACTION = 0.25
"""Demand (of the speed limit) from which a motor that does not move is a stall."""


@dataclass(frozen=True)
class ServoConfig:
    """Limits and tuning of one joint servo (defaults: the paper's air-bearing joints)."""

    position_min_rad: float = -math.radians(270.0)
    position_max_rad: float = math.radians(270.0)
    speed_limit_rad_s: float = math.radians(2.0)
    accel_limit_rad_s2: float = math.radians(10.0)
    encoder_lsb_rad: float = 2.0**-20
    position_gain_1_s: float = 5.0
    step_s: float = 0.005
    watchdog_s: float = 0.25
    tracking_error_limit_rad: float = 0.05
    stall_time_s: float = 0.02
    encoder_mismatch_limit_rad: float = 1e-3

    def __post_init__(self) -> None:
        checks = (
            ('position_min_rad', self.position_min_rad, -ENCODER_RANGE_RAD, 0.0),
            ('position_max_rad', self.position_max_rad, 0.0, ENCODER_RANGE_RAD),
            ('speed_limit_rad_s', self.speed_limit_rad_s, 1e-6, 10.0),
            ('accel_limit_rad_s2', self.accel_limit_rad_s2, 1e-6, 100.0),
            ('encoder_lsb_rad', self.encoder_lsb_rad, 1e-12, 0.01),
            ('step_s', self.step_s, 1e-4, 0.1),
            ('position_gain_1_s', self.position_gain_1_s, 0.0, 0.5 / self.step_s),
            ('watchdog_s', self.watchdog_s, 0.01, 60.0),
            ('tracking_error_limit_rad', self.tracking_error_limit_rad, 1e-6, 1.0),
            ('stall_time_s', self.stall_time_s, self.step_s, 10.0),
            ('encoder_mismatch_limit_rad', self.encoder_mismatch_limit_rad, 1e-9, 1.0),
        )
        for name, value, low, high in checks:
            strict_float(name, value, low, high)
        if self.position_min_rad >= self.position_max_rad:
            raise ConfigError(
                'position_min_rad',
                self.position_min_rad,
                f'below position_max_rad={self.position_max_rad}',
            )


@dataclass(frozen=True)
class ServoFaultInjection:
    """Injected servo faults: a jammed joint and an encoder drifting at a constant rate."""

    stuck: bool = False
    drift_rad_s: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.stuck, bool):
            raise ConfigError('fault_stuck', self.stuck, 'a bool')
        if not (math.isfinite(self.drift_rad_s) and abs(self.drift_rad_s) <= 1.0):
            raise ConfigError('fault_drift_rad_s', self.drift_rad_s, 'a number in [-1, 1]')


@dataclass(frozen=True)
class ServoState:
    """Snapshot of the servo: true and measured position, velocity, mode, faults, time."""

    time_s: float
    position_rad: float
    measured_rad: float
    velocity_rad_s: float
    mode: JointMode
    faults: JointFault


class Servo:
    """One joint's servo model; see the module docstring for the control law."""

    def __init__(
        self, config: ServoConfig, initial_position_rad: float, start_time_s: float = 0.0
    ) -> None:
        if not (
            math.isfinite(initial_position_rad)
            and config.position_min_rad <= initial_position_rad <= config.position_max_rad
        ):
            raise ConfigError(
                'initial_position_rad',
                initial_position_rad,
                f'within [{config.position_min_rad}, {config.position_max_rad}]',
            )
        self.config = config
        self.injection = ServoFaultInjection()
        self._time_s = start_time_s
        self._position_rad = float(initial_position_rad)
        self._velocity_rad_s = 0.0
        self._drift_offset_rad = 0.0
        self._mode = JointMode.HOLD
        self._hold_rad = self._position_rad
        self._command: JointCommand | None = None
        self._command_time_s = start_time_s
        self._watchdog_hold = False
        self._command_rejected = False
        self._speed_clipped = False
        self._limit_active = False
        self._tracking_error = False
        self._off_track_since_s: float | None = None
        self._stalled_s = 0.0
        self._encoder_fallback = False
        self._tracking_grace_s = 2.0 * config.speed_limit_rad_s / config.accel_limit_rad_s2
        self.commands_accepted = 0
        self.commands_rejected = 0
        self.watchdog_expiries = 0

    # ---- inputs ------------------------------------------------------------------------------

    def command(self, command: JointCommand, now_s: float) -> None:
        """Apply a decoded set-point received at `now_s` (HOLD stops at the braking point)."""
        self.advance_to(now_s)
        self.commands_accepted += 1
        self._command_rejected = False
        self._watchdog_hold = False
        self._command_time_s = self._time_s
        if command.mode is JointMode.HOLD:
            if self._mode is not JointMode.HOLD:
                self._enter_hold()
            self._command = command
            return
        self._mode = JointMode.TRACK
        self._command = command
        self._speed_clipped = abs(command.velocity_rad_s) > self.config.speed_limit_rad_s

    def reject_command(self) -> None:
        """Record a command the terminal refused (reported as COMMAND_REJECTED until the next)."""
        self.commands_rejected += 1
        self._command_rejected = True

    def set_injection(self, injection: ServoFaultInjection) -> None:
        """Change the injected faults (takes effect from the next step)."""
        self.injection = injection

    def reset(self, now_s: float) -> None:
        """Terminal reset: hold where the joint stops and clear the latched flags."""
        self.advance_to(now_s)
        self._enter_hold()
        self._command = None
        self._command_rejected = False
        self._watchdog_hold = False
        self._speed_clipped = False
        self._encoder_fallback = False

    # ---- outputs -----------------------------------------------------------------------------

    def state(self) -> ServoState:
        """Current snapshot (call advance_to first for the latest time)."""
        return ServoState(
            self._time_s,
            self._position_rad,
            self._control_rad(),
            self._velocity_rad_s,
            self._mode,
            self.faults(),
        )

    def faults(self) -> JointFault:
        """Fault flags as the joint reports them in its telemetry."""
        faults = JointFault.NONE
        if self._limit_active:
            faults |= JointFault.POSITION_LIMIT
        if self._speed_clipped and self._mode is JointMode.TRACK:
            faults |= JointFault.SPEED_LIMIT
        if self._tracking_error or self._stalled_s >= self.config.stall_time_s:
            faults |= JointFault.TRACKING_ERROR
        if (
            abs(self._position_rad + self._drift_offset_rad) > ENCODER_RANGE_RAD
            or self._encoder_fallback
        ):  # latched by the step that saw the encoders disagree
            faults |= JointFault.ENCODER
        if self._watchdog_hold:
            faults |= JointFault.WATCHDOG_HOLD
        if self._command_rejected:
            faults |= JointFault.COMMAND_REJECTED
        return faults

    def subsystem_fault(self) -> bool:
        """True when a fault of the servo itself (tracking, encoder) is present."""
        return bool(self.faults() & _SERVO_FAULTS)

    # ---- integration -------------------------------------------------------------------------

    def advance_to(self, now_s: float) -> None:
        """Integrate whole steps up to `now_s`; a time going backwards restarts the time base."""
        if now_s < self._time_s:
            self._time_s = now_s
            self._command_time_s = min(self._command_time_s, now_s)
            return
        steps = int((now_s - self._time_s) / self.config.step_s + 1e-9)
        if steps > MAX_STEPS_PER_ADVANCE:
            self._time_s += (steps - MAX_STEPS_PER_ADVANCE) * self.config.step_s
            steps = MAX_STEPS_PER_ADVANCE
        for _ in range(steps):
            self._step()

    def _measured_rad(self) -> float:
        raw = self._position_rad + self._drift_offset_rad
        raw = max(-ENCODER_RANGE_RAD, min(ENCODER_RANGE_RAD, raw))
        lsb = self.config.encoder_lsb_rad
        return round(raw / lsb) * lsb

    def _control_rad(self) -> float:
        """The reading the loop closes on and the joint reports: the link-side encoder, the
        motor side after a mismatch."""
        return self._motor_rad() if self._encoder_fallback else self._measured_rad()

    def _motor_rad(self) -> float:
        """Motor-side encoder: the true angle through the gearbox (the drift fault is the
        link-side encoder's)."""
        lsb = self.config.encoder_lsb_rad
        return round(self._position_rad / lsb) * lsb

    def _enter_hold(self) -> None:
        """Hold at the point where braking at the acceleration limit brings the joint to rest."""
        a = self.config.accel_limit_rad_s2
        v = self._velocity_rad_s
        stop = self._control_rad() + v * abs(v) / (2.0 * a)
        self._mode = JointMode.HOLD
        self._hold_rad = min(max(stop, self.config.position_min_rad), self.config.position_max_rad)

    def _brake_cap_rad_s(self, distance_rad: float) -> float:
        """Largest speed from which discrete braking at the acceleration limit stops in time.

        Braking from v in steps dt moves at most v^2/(2a) + 1.5*v*dt (the step taken now, the
        half-step bias of the discrete sum and the one-step delay of the accel clip); the cap
        solves that for v.
        """
        a = self.config.accel_limit_rad_s2
        b = 1.5 * self.config.step_s
        return a * (-b + math.sqrt(b * b + 2.0 * max(distance_rad, 0.0) / a))

    def _step(self) -> None:
        cfg = self.config
        dt = cfg.step_s
        self._time_s += dt
        self._drift_offset_rad += self.injection.drift_rad_s * dt
        if not self._encoder_fallback and (
            abs(self._measured_rad() - self._motor_rad()) > cfg.encoder_mismatch_limit_rad
        ):
            self._encoder_fallback = True
        if self._mode is JointMode.TRACK and self._time_s - self._command_time_s > cfg.watchdog_s:
            self.watchdog_expiries += 1
            self._watchdog_hold = True
            self._enter_hold()
        measured = self._control_rad()
        if self._mode is JointMode.TRACK and self._command is not None:
            elapsed_s = min(self._time_s - self._command_time_s, cfg.watchdog_s)
            target = self._command.position_rad + self._command.velocity_rad_s * elapsed_s
            feed_forward = self._command.velocity_rad_s
        else:
            target, feed_forward = self._hold_rad, 0.0
        clipped_target = min(max(target, cfg.position_min_rad), cfg.position_max_rad)
        if clipped_target != target:
            feed_forward = 0.0
        error = clipped_target - measured
        approaching = (
            error * self._velocity_rad_s > 0.0
            and abs(self._velocity_rad_s) >= 0.5 * cfg.speed_limit_rad_s
        )
        if (
            self._mode is JointMode.TRACK
            and not approaching
            and (abs(error) > cfg.tracking_error_limit_rad)
        ):
            if self._off_track_since_s is None:
                self._off_track_since_s = self._time_s
        else:
            self._off_track_since_s = None
        self._tracking_error = self._off_track_since_s is not None and (
            self._time_s - self._off_track_since_s >= self._tracking_grace_s
        )
        v_limit = cfg.speed_limit_rad_s
        correction = 0.0 if abs(error) <= cfg.encoder_lsb_rad else cfg.position_gain_1_s * error
        v_des = min(max(feed_forward + correction, -v_limit), v_limit)
        up_cap = self._brake_cap_rad_s(cfg.position_max_rad - self._position_rad)
        down_cap = self._brake_cap_rad_s(self._position_rad - cfg.position_min_rad)
        demand = min(max(v_des, -down_cap), up_cap)
        motor_before = self._motor_rad()
        self._move(v_des, up_cap, down_cap, clipped_target != target)
        if abs(demand) >= STALL_SPEED_FRACTION * v_limit and self._motor_rad() == motor_before:
            self._stalled_s += dt
        else:
            self._stalled_s = 0.0

    def _move(self, v_des: float, up_cap: float, down_cap: float, target_clipped: bool) -> None:
        """One step of motion toward `v_des` within the acceleration limit and braking caps
        (none while jammed)."""
        cfg = self.config
        if self.injection.stuck:
            self._velocity_rad_s = 0.0
            self._limit_active = target_clipped
            return
        dt = cfg.step_s
        a_dt = cfg.accel_limit_rad_s2 * dt
        v_prev = self._velocity_rad_s
        v = min(max(v_des, v_prev - a_dt), v_prev + a_dt)
        v = min(v, up_cap)
        v = max(v, -down_cap)
        v = min(max(v, v_prev - a_dt), v_prev + a_dt)
        position = self._position_rad + v * dt
        if position > cfg.position_max_rad or position < cfg.position_min_rad:
            position = min(max(position, cfg.position_min_rad), cfg.position_max_rad)
            v = (position - self._position_rad) / dt
        self._position_rad = position
        self._velocity_rad_s = v
        at_limit = (
            cfg.position_max_rad - position < cfg.encoder_lsb_rad
            or position - cfg.position_min_rad < cfg.encoder_lsb_rad
        )
        self._limit_active = at_limit or target_clipped
