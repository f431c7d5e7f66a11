"""System identification of the prediction model from a recorded run (``auv-domp identify``).

The model of :mod:`auv_domp.model` is linear in its coefficients once the states and their
rates are measured, so each equation is a least-squares fit of the measured rate
(equation-error method, Ljung 1999 section 7.3; Fossen 2021 section 13.1)::

    dv/dt = -(d22/m22) v - (c_r/m22) u r + w3
    dr/dt = (c_v/m33) u v - (d33/m33) r - (d33q/m33) |r| r + (k/m33) u^2 delta_f + w4
    dX/dt - (u cos yaw - v sin yaw) = c_x,   dY/dt - (u sin yaw + v cos yaw) = c_y

with the rates from a Savitzky-Golay derivative of the odometry, the fin angle ``delta_f`` the
commanded one through a first-order lag whose time constant is found by a line search, and
the constant disturbances (``w3``, ``w4``, the current ``c``) estimated per segment of the
recording beside the coefficients instead of being folded into them. With a torque command
the input column is ``N`` and its coefficient ``1/m33``.

What the data cannot tell apart: the sway mass only scales the sway force (no input acts on
sway), and with a fin-angle command the rudder gain and the yaw inertia appear only as
``k/m33``. Those are taken from the prior parameters (the file the recording was made with);
the controller behaves the same for any such split, since the torque it plans is converted
back to the fin angle with the same ``k``.

The fit is validated on held-out data: from start points along the last part of each
segment the identified model is simulated open loop over the MPC horizon with the recorded
fin commands, and its position and heading are compared with the odometry.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any, Callable

import numpy as np
import numpy.typing as npt
import scipy.signal

from auv_domp.geometry import wrap_angle
from auv_domp.model import plant_step_function
from auv_domp.config import Config, ConfigError, dump_config, VehicleParams

Array = npt.NDArray[np.float64]

Z95 = 1.959963984540054
"""Two-sided 95 % quantile of the normal distribution (confidence intervals)."""

MIN_DURATION = 30.0
"""Shortest usable recording, s."""

MIN_REVERSALS = 4
"""Fewest rudder reversals that excite the yaw dynamics."""

MIN_YAW_RATE_STD = 0.01
"""Yaw-rate standard deviation below which the vehicle went straight, rad/s."""

MAX_CONDITION = 1e6
"""Largest condition number of the (column-scaled) regressors that is still a fit."""

MASSES_FORM = ('m', 'X_udot', 'Y_vdot', 'Z_wdot', 'm33_override', 'Y_v', 'N_r')
"""The vehicle parameters of ``coefficients: masses``, unused by a direct vehicle."""

INERTIA_RANGE = (1e-2, 1e6)
"""Plausible sway mass (kg) and yaw inertia (kg m^2) of a vehicle, prior or identified: a
REMUS 100 has 66 of each; outside, the solvers' absolute tolerances (1e-6 N m) no longer
resolve its torques."""

TORQUE_RANGE = (1e-3, 1e5)
"""Plausible torque limit N_max at the recorded speed, N m."""

TIME_CONSTANT_MAX = 1e4
"""Longest plausible yaw or sway time constant, s (the shortest: two odometry periods)."""

HELD_OUT_HEADING = 0.05
"""Median held-out heading error beyond which ``auv-domp identify`` does not write the file
without ``--force``, rad (0.0014 on a clean recording, 0.010 with REMUS-like navigation
noise; 0.098 for a model that could not steer the vehicle)."""

HOLDOUT = 0.3
"""Final fraction of each segment kept for validation."""

GAP = 1.0
"""An odometry gap longer than this starts a new segment, s."""

LAGS = np.concatenate(([0.0], np.geomspace(0.01, 1.0, 41)))
"""Fin time constants tried, s."""

LIMIT_FRACTIONS = np.linspace(0.4, 1.0, 61)
"""Actuator limits tried, as fractions of the largest command."""

LIMIT_GAIN = 0.05
"""Relative drop of the yaw residual that a limit below the largest command must bring
before the actuator is reported as saturating there."""

LIMIT_EVIDENCE = (0.97, 0.05)
"""And the commands must have gone beyond it: the limit at most 97 % of the largest command,
and at least 5 % of the samples commanded more than 3 % above it. A fin's nonlinear lift near
its largest angle lowers the residual of a clipped fit too, and a limit just below the
largest command (0.2475 rad for a PRBS of 0.25 into a fin that never stopped) is not one the
recording has shown."""


def no_excitation(prior: Config) -> dict[str, str]:
    """The controllers of a written file: it flies no excitation (a recording made with the
    manoeuvre in one plane, or in both at once, is flown with the DO-MPC in both)."""
    return {'guidance__controller': 'mpc',
            **({'vertical__controller': 'mpc'} if prior.vertical.controller == 'zigzag'
               else {})}


CONTROL_PERIODS = (0.05, 0.1, 0.2, 0.25, 0.5, 1.0)
"""Control periods the settings choose from, s."""


class IdentificationError(ValueError):
    """The recording cannot identify the model; the message says what is missing."""


@dataclass(frozen=True)
class Recording:
    """Odometry and commands of a run, as arrays.

    Attributes
    ----------
    t : (n,) odometry stamps, s.
    pose : (n, 3) world pose [X, Y, yaw], m, m, rad.
    twist : (n, 3) body velocities [u, v, r] through the water, m/s, m/s, rad/s.
    command_t : (m,) command stamps, s.
    command : (m,) commands: fin angle (rad) or torque (N m).
    kind : ``fin`` or ``torque``.
    horizontal : (n,) the body velocity's horizontal part along the heading, m/s: ``u
        cos(pitch) + w sin(pitch)`` of a vehicle that pitches (the position moves at it);
        None: ``u`` (level).
    yaw_rate_scale : (n,) ``1 / cos(pitch)``: the heading turns at ``r`` times it; None: 1
        (level).
    part : (start, duration) s from the first odometry stamp of a bag too long to keep
        whole: the most exciting part of it, the one read
        (:func:`auv_domp.analysis.read_recording`); None: all of it, or the part asked for.
    """

    t: Array
    pose: Array
    twist: Array
    command_t: Array
    command: Array
    kind: str
    horizontal: Array | None = None
    yaw_rate_scale: Array | None = None
    part: tuple[float, float] | None = None

    @property
    def along(self) -> Array:
        """:attr:`horizontal`, or the surge speed of a level recording, m/s."""
        return self.twist[:, 0] if self.horizontal is None else self.horizontal

    @property
    def turn(self) -> Array:
        """:attr:`yaw_rate_scale`, or ones for a level recording."""
        return np.ones(self.t.size) if self.yaw_rate_scale is None else self.yaw_rate_scale


@dataclass
class Coefficient:
    """One identified coefficient with its 95 % confidence interval (delta method)."""

    value: float
    ci: float
    unit: str
    prior: bool = False

    def as_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {'value': self.value, 'ci95': self.ci, 'unit': self.unit,
                'from_prior': self.prior}


@dataclass
class Identification:
    """Result of :func:`identify`.

    Attributes
    ----------
    vehicle : the identified vehicle, ``coefficients: direct``.
    coefficients : name to :class:`Coefficient` (d22, c_r, m33, d33, c_v, d33q, k, ...).
    disturbances : per segment, the current [c_x, c_y] (m/s), w3 (m/s^2) and w4 (rad/s^2).
    fin_time_constant : the fin lag found, s.
    actuator_limit : the saturation the commands met (``parameter``, ``value``, ``unit``,
        ``reached``, ``largest_command``): with ``reached`` False no limit acted below the
        largest command, which is then only a lower bound of the limit.
    condition : condition numbers of the sway and yaw regressors (columns scaled).
    fit : residual standard deviations and R^2 of both equations.
    validation : open-loop prediction errors on held-out data (see :func:`held_out_errors`).
    config : a configuration with the identified vehicle and settings chosen from its time
        constants; ``reasons`` says why.
    warnings : what the user should know before flying the file (dropped samples, commands
        beyond the stated limit, a limit the prior's kept over the recording's).
    """

    vehicle: VehicleParams
    coefficients: dict[str, Coefficient]
    disturbances: list[dict[str, Any]]
    fin_time_constant: float
    actuator_limit: dict[str, Any]
    condition: dict[str, float]
    fit: dict[str, float]
    validation: dict[str, Any]
    config: Config
    reasons: list[str] = field(default_factory=list)
    traces: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def refusal(self) -> str | None:
        """Why the identified file should not be written without ``--force``, or None: a
        held-out heading error beyond :data:`HELD_OUT_HEADING` (median)."""
        heading = self.validation['heading_rad']['median']
        if heading > HELD_OUT_HEADING:
            return (f'the identified model predicts the held-out heading {heading:.3g} rad off '
                    f'(median, more than {HELD_OUT_HEADING:g}): it would not steer this '
                    'vehicle; nothing is written (--force writes it)')
        return None

    def summary(self) -> dict[str, Any]:
        """JSON form of everything but the traces."""
        return {'coefficients': {k: c.as_dict() for k, c in self.coefficients.items()},
                'fin_time_constant': self.fin_time_constant,
                'actuator_limit': self.actuator_limit,
                'disturbances': self.disturbances, 'condition': self.condition,
                'fit': self.fit, 'validation': self.validation, 'warnings': self.warnings,
                'settings': {'mpc.Ts': self.config.mpc.Ts, 'mpc.Np': self.config.mpc.Np,
                             'mpc.Nc': self.config.mpc.Nc, 'mpc.R': self.config.mpc.R,
                             'mpc.substeps': self.config.mpc.substeps,
                             'observer.rate': self.config.observer.rate,
                             'N_max': self.vehicle.N_max},
                'reasons': self.reasons}


# -- Preparing the data --------------------------------------------------------------------
# Odometry is resampled nowhere: the rates come from a Savitzky-Golay derivative on each
# segment's own (uniform) stamps, and the command is held from its stamp to the next one
# (the controller answers an odometry sample with a command of that stamp).

def segments(t: Array, gap: float = GAP) -> list[slice]:
    """Index ranges of ``t`` without a gap longer than ``gap`` seconds."""
    breaks = np.flatnonzero(np.diff(t) > gap) + 1
    edges = [0, *breaks.tolist(), len(t)]
    return [slice(a, b) for a, b in zip(edges, edges[1:]) if b - a > 0]


def held_command(t: Array, command_t: Array, command: Array) -> Array:
    """The newest command stamped at or before each time of ``t`` (zero before the first)."""
    order = np.argsort(command_t, kind='stable')
    stamps, values = command_t[order], command[order]
    index = np.searchsorted(stamps, t + 1e-6, side='right') - 1
    return np.where(index >= 0, values[np.maximum(index, 0)], 0.0)


def lagged(values: Array, dt: float, tau: float) -> Array:
    """``values`` through a first-order lag of time constant ``tau`` (s), sampled every
    ``dt``, exact for a held input; the input itself for ``tau = 0``."""
    if tau <= 0.0:
        return values.copy()
    a = math.exp(-dt / tau)
    return scipy.signal.lfilter([0.0, 1.0 - a], [1.0, -a], values, zi=[values[0]])[0]


@dataclass
class _Segment:
    dt: float
    t: Array
    X: Array
    Y: Array
    yaw: Array
    u: Array
    v: Array
    r: Array
    command: Array
    u_h: Array  # the horizontal part of the body velocity along the heading, m/s
    k_psi: Array  # the yaw-rate scale 1 / cos(pitch)


def finite_part(recording: Recording) -> tuple[Recording, int, int]:
    """``recording`` without its non-finite odometry samples and commands (a NaN from a
    navigation filter, an Inf from a driver), and how many of each were dropped."""
    odom = np.isfinite(recording.t) & np.all(np.isfinite(recording.pose), axis=1) & np.all(
        np.isfinite(recording.twist), axis=1) & np.isfinite(recording.along) & np.isfinite(
        recording.turn)
    commands = np.isfinite(recording.command_t) & np.isfinite(recording.command)
    horizontal = None if recording.horizontal is None else recording.horizontal[odom]
    scale = None if recording.yaw_rate_scale is None else recording.yaw_rate_scale[odom]
    kept = dataclasses.replace(recording, t=recording.t[odom], pose=recording.pose[odom],
                               twist=recording.twist[odom], horizontal=horizontal,
                               yaw_rate_scale=scale,
                               command_t=recording.command_t[commands],
                               command=recording.command[commands])
    return kept, int(np.sum(~odom)), int(np.sum(~commands))


def _prepare(recording: Recording) -> list[_Segment]:
    t, pose, twist = recording.t, recording.pose, recording.twist
    along, turn = recording.along, recording.turn
    order = np.argsort(t, kind='stable')
    t, pose, twist, along, turn = t[order], pose[order], twist[order], along[order], turn[order]
    keep = np.concatenate(([True], np.diff(t) > 1e-9))
    t, pose, twist, along, turn = t[keep], pose[keep], twist[keep], along[keep], turn[keep]
    command = held_command(t, recording.command_t, recording.command)
    out = []
    for part in segments(t):
        ts = t[part]
        if ts.size < 20:
            continue
        out.append(_Segment(dt=float(np.median(np.diff(ts))), t=ts, X=pose[part, 0],
                            Y=pose[part, 1], yaw=np.unwrap(pose[part, 2]), u=twist[part, 0],
                            v=twist[part, 1], r=twist[part, 2], command=command[part],
                            u_h=along[part], k_psi=turn[part]))
    return out


# The integral form: over a window of L samples, x(t_k+L) - x(t_k) equals the integral of the
# right-hand side, which is linear in the coefficients. Integrals of measured signals are
# trapezoids; the held (and lagged) input is integrated exactly. No derivative of a measured
# signal is taken, so a rudder reversal does not smear into the rates.

WINDOW = 0.25
"""Integration window of the equation error, s."""


def _trapezoids(values: Array, dt: float) -> Array:
    """Per-interval integrals (n - 1,) of samples ``values`` (n,)."""
    return 0.5 * (values[1:] + values[:-1]) * dt


def _lagged_integrals(command: Array, dt: float, tau: float) -> Array:
    """Per-interval integrals (n - 1,) of the held ``command`` through a first-order lag of
    ``tau`` seconds (the command itself for ``tau = 0``), exact."""
    if tau <= 0.0:
        return command[:-1] * dt
    fin = lagged(command, dt, tau)
    a = math.exp(-dt / tau)
    return command[:-1] * dt + (fin[:-1] - command[:-1]) * tau * (1.0 - a)


def _windows(per_interval: Array, L: int) -> Array:
    """Integrals over windows of ``L`` intervals, one per start sample: (n - L,)."""
    total = np.concatenate(([0.0], np.cumsum(per_interval)))
    return total[L:] - total[:-L]


def _window_length(part: _Segment) -> int:
    return max(1, int(round(WINDOW / part.dt)))


def check_prior(vehicle: VehicleParams, kind: str) -> None:
    """Refuse a prior whose masses no vehicle has (they are taken, not identified: the sway
    mass always, the yaw inertia with fin commands, and k scales with it).

    Raises
    ------
    IdentificationError
        naming the prior's parameter, its value and the range.
    """
    low, high = INERTIA_RANGE
    named = [('vehicle.sway_mass (m22)', vehicle.m22, 'kg')]
    if kind == 'fin':
        named.append(('vehicle.yaw_inertia (m33)', vehicle.m33, 'kg m^2'))
    for name, value, unit in named:
        if not low <= value <= high:
            raise IdentificationError(
                f'the prior\'s {name} = {value:.4g} {unit} is not a vehicle\'s ({low:g} to '
                f'{high:g}): it is taken, not identified, so give the vehicle\'s (rigid body '
                'and added) in --params')


def yaw_time_constant(vehicle: VehicleParams, turn_rate: float) -> float:
    """The effective yaw time constant at the turn rate ``turn_rate`` (rad/s), s:
    ``m33 / (d33 + d33q |r|)``, the quadratic damping included."""
    return vehicle.m33 / (vehicle.d33 + vehicle.yaw_damping_quadratic * abs(turn_rate))


def check_plausible(vehicle: VehicleParams, odom_period: float, turn_rate: float = 0.0
                    ) -> None:
    """Refuse an identified vehicle no controller should be given: time constants the
    sampling cannot show or longer than any vehicle's, masses or a torque limit out of range.
    The yaw time constant is the effective one at the recording's turn rate ``turn_rate``
    (rad/s; :func:`yaw_time_constant`): a yaw damping that is all quadratic (the linear term
    fitted at or below zero, kept at a millionth of m33) is a vehicle's, and
    ``m33 / d33`` alone then reads 1e6 s.

    Raises
    ------
    IdentificationError
        naming the quantity, its value and the range.
    """
    T_r, T_v = yaw_time_constant(vehicle, turn_rate), vehicle.m22 / vehicle.d22
    shortest = 2.0 * odom_period
    checks = [('yaw time constant m33/(d33 + d33q |r|)', T_r, shortest, TIME_CONSTANT_MAX,
               's'),
              ('sway time constant m22/d22', T_v, shortest, TIME_CONSTANT_MAX, 's'),
              ('yaw inertia m33', vehicle.m33, *INERTIA_RANGE, 'kg m^2'),
              ('torque limit N_max', vehicle.N_max, *TORQUE_RANGE, 'N m')]
    for name, value, low, high, unit in checks:
        if not (math.isfinite(value) and low <= value <= high):
            raise IdentificationError(
                f'the identified {name} = {value:.4g} {unit} is implausible ({low:.3g} to '
                f'{high:.3g}): check the recording and the prior; nothing is written')


def check_excitation(recording: Recording, limit: float) -> None:
    """Refuse a recording that cannot identify the model.

    Raises
    ------
    IdentificationError
        naming what is missing: duration, rudder reversals, turning, unsaturated input.
    """
    t = recording.t
    duration = float(t.max() - t.min()) if t.size else 0.0
    if t.size < 200 or duration < MIN_DURATION:
        raise IdentificationError(
            f'the recording is too short: {duration:.1f} s of odometry ({t.size} samples); '
            f'identification needs at least {MIN_DURATION:g} s with the rudder moving '
            '(record a zig-zag: guidance.controller: zigzag)')
    if recording.command.size == 0:
        raise IdentificationError('the recording holds no commands (rudder_angle or '
                                  'rudder_torque): nothing to relate the motion to')
    largest = float(np.max(np.abs(recording.command)))
    if recording.kind == 'fin' and largest > math.pi / 2:
        raise IdentificationError(
            f'the fin commands reach {largest:.4g} rad, beyond the +-pi/2 a fin can turn: '
            'they are not fin angles in rad (degrees? a torque topic?); identify with '
            '--input torque if they are torques')
    command = held_command(t, recording.command_t, recording.command)
    signs = np.sign(command[np.abs(command) > 1e-3 * max(limit, 1e-9)])
    reversals = int(np.sum(signs[1:] != signs[:-1])) if signs.size else 0
    saturated = np.mean(np.abs(command) >= 0.99 * limit) if limit > 0 else 0.0
    if reversals < MIN_REVERSALS:
        what = ('the rudder was saturated throughout' if saturated > 0.95 else
                'the rudder never moved' if np.ptp(command) < 1e-6 * max(limit, 1e-9) else
                f'the rudder reversed only {reversals} times')
        raise IdentificationError(
            f'{what}; identification needs at least {MIN_REVERSALS} reversals (record a '
            'zig-zag or PRBS manoeuvre: guidance.controller: zigzag | prbs)')
    if float(np.std(recording.twist[:, 2])) < MIN_YAW_RATE_STD:
        raise IdentificationError(
            f'the vehicle went straight (yaw-rate standard deviation '
            f'{np.std(recording.twist[:, 2]):.4f} rad/s < {MIN_YAW_RATE_STD} rad/s): the yaw '
            'dynamics were not excited')


# -- Least squares -------------------------------------------------------------------------

def _least_squares(A: Array, b: Array, overlap: int = 1
                   ) -> tuple[Array, Array, float, float]:
    """Coefficients, their covariance, the residual standard deviation and the condition
    number of the column-scaled regressors.

    Rows whose integration windows overlap ``overlap``-fold share their residuals' errors, so
    the covariance is scaled by ``overlap`` (an effective sample size of n / overlap); it still
    says nothing of a model error the data cannot reveal, such as a trade between nearly
    collinear terms (the Munk moment and the yaw damping in steady turns)."""
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0.0] = 1.0
    As = A / scale
    theta_s, *_ = np.linalg.lstsq(As, b, rcond=None)
    theta = theta_s / scale
    residual = b - A @ theta
    dof = max(1, A.shape[0] - A.shape[1])
    sigma2 = float(residual @ residual) / dof
    gram_inv = np.linalg.pinv(As.T @ As)
    cov = overlap * sigma2 * gram_inv / np.outer(scale, scale)
    return theta, cov, math.sqrt(sigma2), float(np.linalg.cond(As))


def _yaw_fit(parts, masks, kind: str, tau: float, quadratic: bool, linear: bool = True):
    cols, rises = [], []
    for part, mask in zip(parts, masks):
        L, dt = _window_length(part), part.dt
        drive = _lagged_integrals(part.command, dt, tau)
        if kind == 'fin':
            drive = drive * (0.5 * (part.u[1:] + part.u[:-1])) ** 2
        terms = [part.u * part.v] + ([-part.r] if linear else []) \
            + ([-np.abs(part.r) * part.r] if quadratic else [])
        columns = [_windows(_trapezoids(term, dt), L) for term in terms]
        columns.append(_windows(drive, L))
        columns.append(np.full(part.t.size - L, L * dt))
        cols.append(np.column_stack(columns)[mask[:-L]])
        rises.append((part.r[L:] - part.r[:-L])[mask[:-L]])
    return _stack_segments(cols, rises, L)


def _sway_fit(parts, masks):
    cols, rises = [], []
    for part, mask in zip(parts, masks):
        L, dt = _window_length(part), part.dt
        columns = [_windows(_trapezoids(term, dt), L) for term in (-part.v, -part.u * part.r)]
        columns.append(np.full(part.t.size - L, L * dt))
        cols.append(np.column_stack(columns)[mask[:-L]])
        rises.append((part.v[L:] - part.v[:-L])[mask[:-L]])
    return _stack_segments(cols, rises, L)


def _stack_segments(cols: list[Array], rises: list[Array], overlap: int):
    """One regression over all segments, the last column (the constant disturbance)
    separate per segment; returns the fit of :func:`_least_squares`, A and b."""
    shared = np.vstack([c[:, :-1] for c in cols])
    constants = np.zeros((shared.shape[0], len(cols)))
    row = 0
    for k, c in enumerate(cols):
        constants[row:row + c.shape[0], k] = c[:, -1]
        row += c.shape[0]
    A = np.hstack((shared, constants))
    b = np.concatenate(rises)
    return (*_least_squares(A, b, overlap), A, b)


def _current(part: _Segment) -> list[float]:
    """The segment's mean world current [c_x, c_y], m/s: what the position gained beyond the
    vehicle's own velocity through the water, over the segment's duration."""
    along = part.u_h * np.cos(part.yaw) - part.v * np.sin(part.yaw)
    across = part.u_h * np.sin(part.yaw) + part.v * np.cos(part.yaw)
    duration = part.t[-1] - part.t[0]
    return [float((part.X[-1] - part.X[0] - np.sum(_trapezoids(along, part.dt))) / duration),
            float((part.Y[-1] - part.Y[0] - np.sum(_trapezoids(across, part.dt))) / duration)]


def _r2(b: Array, sigma: float, n_params: int) -> float:
    total = float(np.var(b)) * b.size
    return 1.0 - sigma ** 2 * max(1, b.size - n_params) / total if total > 0 else 0.0


def identify(recording: Recording, prior: Config,
             allow_limit_increase: bool = False) -> Identification:
    """Fit the prediction model's coefficients to ``recording``.

    Parameters
    ----------
    recording : odometry and commands.
    prior : the parameters the run was made with: the sway mass, and with a fin command the
        yaw inertia, are taken from it (see the module docstring), as are ``delta_max``,
        ``torque_limit`` and every setting that identification does not choose.
    allow_limit_increase : write an actuator limit the recording shows above the prior's
        (without it the written limit is never above the one the prior states).

    Raises
    ------
    IdentificationError
        when the recording does not excite the model or the fit is ill-conditioned.
    """
    pv = prior.vehicle
    recording, bad_odometry, bad_commands = finite_part(recording)
    warnings = []
    if bad_odometry or bad_commands:
        warnings.append(f'dropped {bad_odometry} odometry samples and {bad_commands} commands '
                        'that were not finite')
    check_prior(pv, recording.kind)
    limit = pv.delta_max if recording.kind == 'fin' else pv.N_max
    check_excitation(recording, limit)
    beyond = int(np.sum(np.abs(recording.command) > limit * (1.0 + 1e-6)))
    if beyond:
        name = 'vehicle.delta_max' if recording.kind == 'fin' else 'N_max of the prior'
        warnings.append(f'{beyond} commands exceed the stated limit ({name} = {limit:.4g} '
                        f'{"rad" if recording.kind == "fin" else "N m"}; largest '
                        f'{np.max(np.abs(recording.command)):.4g}): was the prior the '
                        'vehicle\'s?')
    parts = _prepare(recording)
    if not parts:
        raise IdentificationError('no segment of the recording has 20 odometry samples')
    train = [p.t < p.t[0] + (1.0 - HOLDOUT) * (p.t[-1] - p.t[0]) for p in parts]

    # The fin lag, then the actuator limit with that lag, then the lag again behind the limit.
    tau = _best_lag(parts, train, recording.kind)
    actuator = _actuator_limit(parts, train, recording.kind, tau)
    if actuator['reached']:
        parts = _clipped(parts, actuator['value'])
        tau = _best_lag(parts, train, recording.kind)
    (theta, cov, sigma_r, cond_r, A_r, b_r), quadratic, linear = damping_fit(
        lambda quadratic, linear: _yaw_fit(parts, train, recording.kind, tau, quadratic,
                                           linear), linear=1)
    if not linear:
        warnings.append('yaw_damping came out negative beside a significant quadratic '
                        'damping: the damping is taken as all quadratic (its floor written, '
                        '1e-6 of the yaw inertia)')
    phi, cov_s, sigma_v, cond_v, A_v, b_v = _sway_fit(parts, train)
    if max(cond_r, cond_v) > MAX_CONDITION:
        raise IdentificationError(
            f'the data do not separate the coefficients (condition number '
            f'{max(cond_r, cond_v):.3g} > {MAX_CONDITION:g}): excite sway and yaw together, '
            'with larger or more varied rudder angles')
    gain = theta[3]
    if not gain > Z95 * math.sqrt(cov[3, 3]):
        raise IdentificationError(
            f'the rudder has no measurable effect on the yaw rate (gain {gain:.3g} +- '
            f'{Z95 * math.sqrt(cov[3, 3]):.2g}); check the command topic and its sign')

    coefficients, m33 = _coefficients(theta, cov, phi, cov_s, recording.kind, pv)
    disturbances = []
    for k, part in enumerate(parts):
        disturbances.append({'start': float(part.t[0]), 'end': float(part.t[-1]),
                             'current': _current(part),
                             'w3': float(phi[2 + k]), 'w4': float(theta[4 + k])})
    u_nominal = float(np.median(np.concatenate([p.u for p in parts])))
    vehicle = _vehicle(prior.vehicle, coefficients, tau, u_nominal, actuator,
                       allow_limit_increase, warnings)
    turn_rate = float(np.sqrt(np.mean(np.concatenate(
        [p.r[mask] for p, mask in zip(parts, train)]) ** 2)))
    check_plausible(vehicle, parts[0].dt, turn_rate)
    config, reasons = choose_settings(prior, vehicle, parts[0].dt, turn_rate)
    # Validated over the MPC horizon where the held-out data hold it: at most half the
    # longest held-out part, so that several windows start in it.
    held = max(HOLDOUT * (p.t[-1] - p.t[0]) for p in parts)
    horizon = config.mpc.Np * config.mpc.Ts
    shown = min(horizon, 0.5 * held)
    if shown < horizon:
        reasons.append(f'validated over {shown:.3g} s, less than the {horizon:g} s horizon: the '
                       f'held-out {HOLDOUT:.0%} of the recording ({held:.3g} s) holds no more '
                       '(record longer to validate the whole horizon)')
    validation, traces = held_out_errors(parts, vehicle, disturbances, recording.kind, shown)
    return Identification(
        vehicle=vehicle, coefficients=coefficients, disturbances=disturbances,
        fin_time_constant=tau, actuator_limit=actuator,
        condition={'sway': cond_v, 'yaw': cond_r},
        fit={'sway_residual_std': sigma_v, 'yaw_residual_std': sigma_r,
             'sway_r2': _r2(b_v, sigma_v, A_v.shape[1]),
             'yaw_r2': _r2(b_r, sigma_r, A_r.shape[1]),
             'quadratic_yaw_damping': bool(quadratic), 'linear_yaw_damping': bool(linear),
             'damping_correlation': _correlation(cov, 1, 2), 'turn_rate_rms': turn_rate},
        validation=validation, config=config, reasons=reasons, traces=traces,
        warnings=warnings)


def damping_fit(fit: Callable[[bool, bool], tuple], linear: int, quadratic: int = 2
                ) -> tuple[tuple, bool, bool]:
    """An equation's regression ``fit(quadratic, linear) -> (theta, cov, ...)`` (each flag:
    with that damping term) with its quadratic damping where the data show it (significant
    and positive), else without; beside a quadratic damping kept, a linear one fitted below
    zero is a damping that is all quadratic (the data cannot split the two where the linear
    one is small at the recorded rates: Prestero's REMUS, in yaw -N_ur u = 3.7 against
    |N_rr r| = 18 at a PRBS's 0.19 rad/s, in pitch M_uq = -2 against M_qq = -188), refitted
    without it. A term left out is put back as zero at its index (``linear``, ``quadratic``)
    of theta. Returns the fit, whether the quadratic and the linear damping are kept."""
    theta, cov, *rest = fit(True, True)
    if theta[quadratic] > Z95 * math.sqrt(max(cov[quadratic, quadratic], 0.0)):
        if theta[linear] >= 0.0:
            return (theta, cov, *rest), True, True
        theta, cov, *rest = fit(True, False)
        return (*_with_zero(theta, cov, linear), *rest), True, False
    theta, cov, *rest = fit(False, True)
    return (*_with_zero(theta, cov, quadratic), *rest), False, True


def _with_zero(theta: np.ndarray, cov: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The coefficients and their covariance with a coefficient fixed at zero put back at
    index ``k``."""
    return (np.insert(theta, k, 0.0),
            np.insert(np.insert(cov, k, 0.0, axis=0), k, 0.0, axis=1))


def _best_lag(parts: list[_Segment], masks, kind: str) -> float:
    """The fin time constant (s) whose lagged input explains the yaw rate best."""
    sigmas = [_yaw_fit(parts, masks, kind, tau, True)[2] for tau in LAGS]
    return float(LAGS[int(np.argmin(sigmas))])


def _correlation(cov: Array, i: int, j: int) -> float | None:
    """Correlation of estimates i and j (None when one is fixed): near +-1, the data cannot
    tell them apart (the linear and quadratic yaw damping in turns of one rate)."""
    scale = math.sqrt(max(cov[i, i], 0.0) * max(cov[j, j], 0.0))
    return float(cov[i, j] / scale) if scale > 0.0 else None


def _clipped(parts: list[_Segment], limit: float) -> list[_Segment]:
    return [dataclasses.replace(p, command=np.clip(p.command, -limit, limit)) for p in parts]


def _actuator_limit(parts: list[_Segment], masks, kind: str, tau: float) -> dict[str, Any]:
    """The saturation level of the actuator: the limit whose clipped command (before the
    lag, as a servo stops at its end stop) explains the yaw rate best, kept when it lowers
    the residual by :data:`LIMIT_GAIN` against no limit and the commands went beyond it
    (:data:`LIMIT_EVIDENCE`); otherwise the largest command, marked not reached."""
    peak = float(max(np.max(np.abs(p.command)) for p in parts))
    parameter, unit = ('delta_max', 'rad') if kind == 'fin' else ('torque_limit', 'N m')
    out = {'parameter': f'vehicle.{parameter}', 'unit': unit, 'largest_command': peak,
           'value': peak, 'reached': False}
    if peak <= 0.0:
        return out
    limits = peak * LIMIT_FRACTIONS
    sigmas = np.array([_yaw_fit(_clipped(parts, L), masks, kind, tau, True)[2]
                       for L in limits])
    best = int(np.argmin(sigmas))
    limit = float(limits[best])
    commands = np.abs(np.concatenate([p.command for p in parts]))
    beyond = float(np.mean(commands > (2.0 - LIMIT_EVIDENCE[0]) * limit))
    if (sigmas[best] < (1.0 - LIMIT_GAIN) * sigmas[-1] and limit <= LIMIT_EVIDENCE[0] * peak
            and beyond >= LIMIT_EVIDENCE[1]):
        out.update(value=limit, reached=True)
    return out


def _coefficients(theta, cov, phi, cov_s, kind: str, pv: VehicleParams):
    """Physical coefficients from the regression ones: ``theta`` = [c_v/m33, d33/m33,
    d33q/m33, gain, w4...], ``phi`` = [d22/m22, c_r/m22, w3...]."""
    def ci(variance: float, scale: float) -> float:
        return Z95 * math.sqrt(max(variance, 0.0)) * abs(scale)

    m22 = pv.m22
    out = {'m22': Coefficient(m22, 0.0, 'kg', prior=True),
           'd22': Coefficient(phi[0] * m22, ci(cov_s[0, 0], m22), 'kg/s'),
           'c_r': Coefficient(phi[1] * m22, ci(cov_s[1, 1], m22), 'kg')}
    if kind == 'fin':
        m33 = pv.m33
        out['m33'] = Coefficient(m33, 0.0, 'kg m^2', prior=True)
        out['k'] = Coefficient(theta[3] * m33, ci(cov[3, 3], m33), 'N m s^2/(m^2 rad)')
        out['k/m33'] = Coefficient(theta[3], ci(cov[3, 3], 1.0), '1/(m^2 rad)')
    else:
        # m33 = 1/gain; the others scale with it: first-order (delta-method) intervals.
        m33 = 1.0 / theta[3]
        out['m33'] = Coefficient(m33, ci(cov[3, 3], m33 ** 2), 'kg m^2')
        out['k'] = Coefficient(pv.rudder_gain, 0.0, 'N m s^2/(m^2 rad)', prior=True)
    for name, index, unit in (('c_v', 0, 'kg'), ('d33', 1, 'kg m^2/s'),
                              ('d33q', 2, 'kg m^2/rad')):
        out[name] = Coefficient(theta[index] * m33, ci(cov[index, index], m33), unit)
    if theta[1] > 0.0:  # (none where the damping is all quadratic: it depends on the rate)
        out['yaw_time_constant'] = Coefficient(1.0 / theta[1],
                                               ci(cov[1, 1], 1.0 / theta[1] ** 2), 's')
    out['sway_time_constant'] = Coefficient(1.0 / phi[0], ci(cov_s[0, 0], 1.0 / phi[0] ** 2),
                                            's')
    return out, m33


def _vehicle(prior: VehicleParams, c: dict[str, Coefficient], tau: float, u: float,
             actuator: dict[str, Any], allow_increase: bool = False,
             warnings: list[str] | None = None) -> VehicleParams:
    """The identified vehicle. An actuator limit the recording shows is written only where it
    is below the prior's stated one (``allow_increase``: wherever it is), so identification
    never gives the controller more authority than the user said the actuator has."""
    limits = {}
    if actuator['reached']:
        name = actuator['parameter'].split('.')[1]
        stated = getattr(prior, name)
        found = actuator['value']
        if name == 'torque_limit' and stated <= 0.0:
            stated = prior.n_max_at(u)  # no torque limit stated: the fin's at this speed
        if found <= stated or allow_increase:
            limits[name] = found
        elif warnings is not None:
            warnings.append(f'the recording shows {actuator["parameter"]} = {found:.4g} '
                            f'{actuator["unit"]}, above the prior\'s {stated:.4g}: the '
                            'prior\'s is kept (--allow-limit-increase writes the '
                            'recording\'s)')
    # Damping floors relative to the inertia they divide (a time constant of at most 1e6 s):
    # an absolute floor turned a small vehicle's fitted damping into ten times its value.
    return dataclasses.replace(
        prior, coefficients='direct', sway_mass=c['m22'].value, yaw_inertia=c['m33'].value,
        sway_damping=max(c['d22'].value, 1e-6 * c['m22'].value),
        yaw_damping=max(c['d33'].value, 1e-6 * c['m33'].value),
        sway_coupling=c['c_r'].value, munk=c['c_v'].value,
        yaw_damping_quadratic=max(c['d33q'].value, 0.0), rudder_gain=c['k'].value,
        fin_time_constant=tau, u=u, **limits)


# -- Settings from the time constants ------------------------------------------------------

def choose_settings(prior: Config, vehicle: VehicleParams, odom_period: float,
                    turn_rate: float = 0.0) -> tuple[Config, list[str]]:
    """The prior configuration with the identified vehicle and controller settings that
    follow from its time constants; the reasons, one line each.

    The yaw time constant is the effective one at the turn rate ``turn_rate`` (rad/s, the
    recording's RMS yaw rate): ``m33 / (d33 + d33q |r|)``, the quadratic damping included.
    A vehicle whose damping is mostly quadratic has a long linear time constant that its
    turns never show; where the data cannot split the two terms (they trade against each
    other between recordings), their sum at the recorded turn rate is what they agree on.
    """
    linear = vehicle.m33 / vehicle.d33
    T_r = yaw_time_constant(vehicle, turn_rate)
    T_v = vehicle.m22 / vehicle.d22
    fastest = min(T_r, T_v)
    rate = float(min(100.0, max(1.0, round(1.0 / odom_period))))
    # The period follows the yaw mode, the one the rudder drives; the faster, passive sway
    # mode is resolved by the RK4 sub-steps.
    candidates = [Ts for Ts in CONTROL_PERIODS
                  if Ts <= max(T_r / 4.0, CONTROL_PERIODS[0])
                  and abs(Ts * rate - round(Ts * rate)) < 1e-9 and round(Ts * rate) >= 1]
    Ts = max(candidates) if candidates else 1.0 / rate
    horizon = max(10.0, 10.0 * max(T_r, T_v))
    Np = int(min(100, max(10, round(horizon / Ts))))
    Nc = Np if Np <= 50 else 10
    substeps = int(max(1, math.ceil(Ts / (fastest / 2.0))))
    N_max = vehicle.N_max
    R = 25.0 / N_max ** 2
    reasons = [
        f'yaw time constant m33/(d33 + d33q |r|) = {T_r:.3f} s at the recorded turn rate |r| '
        f'= {abs(turn_rate):.3f} rad/s (m33/d33 alone: {linear:.3f} s), sway m22/d22 = '
        f'{T_v:.3f} s',
        f'observer.rate = {rate:g} Hz: the odometry rate of the recording',
        f'mpc.Ts = {Ts:g} s: the longest period <= a quarter of the yaw time constant '
        f'({T_r / 4.0:.3f} s, the mode the rudder drives) that the observer rate divides',
        f'mpc.Np = {Np}: a horizon of {Np * Ts:g} s, at least 10 s and 10 time constants; '
        f'mpc.Nc = {Nc}' + (' (= Np)' if Nc == Np else ' (inputs held beyond 10 steps)'),
        f'mpc.substeps = {substeps}: RK4 steps of at most half the faster time constant '
        f'({fastest:.3f} s)',
        f'mpc.R = 25 / N_max^2 = {R:.4g} with N_max = {N_max:.3f} N m: a full-scale torque '
        'costs what 5 m of cross-track error does, so navigation noise does not hammer the fin',
        'observer gains unchanged (a1 = 3, a2 = 2, eps = 1 s: estimation error poles at -1 '
        'and -2 1/s, slower than the vehicle, so the estimate does not follow the noise)',
    ]
    try:
        config = prior.replace(
            **{f'vehicle__{k}': v for k, v in _vehicle_flat(vehicle).items()},
            mpc__Ts=Ts, mpc__Np=Np, mpc__Nc=Nc, mpc__substeps=substeps, mpc__R=R,
            observer__rate=rate, **no_excitation(prior))
    except ConfigError as err:
        raise IdentificationError(f'the identified model gives invalid settings: {err}'
                                  ) from None
    return config, reasons


def _vehicle_flat(vehicle: VehicleParams) -> dict[str, Any]:
    return {f.name: getattr(vehicle, f.name) for f in dataclasses.fields(vehicle)}


# -- Validation ----------------------------------------------------------------------------

def held_out_errors(parts: list[_Segment], vehicle: VehicleParams, disturbances: list[dict],
                    kind: str, horizon: float, stride: float = 2.0
                    ) -> tuple[dict[str, Any], dict[str, Any]]:
    """Open-loop prediction errors of ``vehicle`` on the held-out end of each segment.

    From a start every ``stride`` seconds the model is simulated for ``horizon`` seconds
    with the recorded commands, the measured surge speed and the segment's disturbances; the
    errors at the horizon's end are the distance from the measured position (m) and the
    heading difference (rad).

    Returns the figures (``horizon_s``, ``windows``, median / p95 / max of ``position_m`` and
    ``heading_rad``) and the traces of the windows for the figure.
    """
    position, heading = [], []
    traces: dict[str, Any] = {'windows': []}
    for part, dist in zip(parts, disturbances):
        dt = part.dt
        steps = int(round(horizon / dt))
        starts = held_out_starts(part.t, dt, steps, stride)
        if not starts.size:
            continue
        # Every window at once: one call of the plant step per time step, a column a window.
        step = plant_step_function(_unlimited(vehicle), dt, 1).map(int(starts.size))
        d = np.array([*dist['current'], 0.0, dist['w3'], dist['w4']])
        fin = lagged(part.command, dt, vehicle.fin_time_constant)  # (causal: at k0 as of k0)
        s = np.vstack((part.X[starts], part.Y[starts], part.yaw[starts], part.v[starts],
                       part.r[starts], _fins(fin[starts], part.u[starts], kind, vehicle)))
        pred = [s[:3]]
        for k in starts[None, :] + np.arange(steps)[:, None]:
            s = step(s, _fins(part.command[k], part.u[k], kind, vehicle)[None, :], d,
                     part.u[k][None, :], part.u_h[k][None, :], part.k_psi[k][None, :]).full()
            pred.append(s[:3])
        pred = np.stack(pred)  # (steps + 1, 3, windows)
        ends = starts + steps
        position.extend(np.hypot(pred[-1, 0] - part.X[ends], pred[-1, 1] - part.Y[ends]))
        heading.extend(np.abs(wrap_angle(pred[-1, 2] - part.yaw[ends])))
        measured = np.column_stack((part.X, part.Y, part.yaw))
        for i, (k0, end) in enumerate(zip(starts, ends)):
            traces['windows'].append({'t': part.t[k0:end + 1], 'pred': pred[:, :, i],
                                      'meas': measured[k0:end + 1]})
    if not position:
        raise IdentificationError(
            f'the held-out part of the recording ({HOLDOUT:.0%}) is shorter than the MPC '
            f'horizon of {horizon:g} s: record longer')

    def stats(values):
        values = np.asarray(values)
        return {'median': float(np.median(values)), 'p95': float(np.percentile(values, 95)),
                'max': float(np.max(values))}

    return ({'horizon_s': horizon, 'windows': len(position), 'position_m': stats(position),
             'heading_rad': stats(heading)}, traces)


def held_out_starts(t: Array, dt: float, steps: int, stride: float) -> Array:
    """The sample indices, every ``stride`` s from the start of the held-out end
    (:data:`HOLDOUT`) of a segment stamped ``t`` every ``dt`` s, at which a window of
    ``steps`` samples starts and ends inside it."""
    first = int(np.searchsorted(t, t[0] + (1.0 - HOLDOUT) * (t[-1] - t[0])))
    return np.arange(first, t.size - steps, max(1, int(round(stride / dt))))


def _unlimited(vehicle: VehicleParams) -> VehicleParams:
    """The vehicle without a fin limit, for replaying recorded commands (they were already
    within the real limit; the identified gain may put them past the prior's)."""
    return dataclasses.replace(vehicle, delta_max=math.pi / 2, torque_limit=0.0)


def _fins(commands: Array, u: Array, kind: str, vehicle: VehicleParams) -> Array:
    """The fin angles (rad) commands stand for: themselves, or ``N / (k u^2)`` for torques at
    surge speeds ``u`` (m/s)."""
    if kind == 'fin':
        return commands
    return commands / (vehicle.rudder_gain * np.maximum(u, 1e-6) ** 2)


def write_params(result: Identification, path: str | Path, source: str) -> Path:
    """Write the identified configuration as a params file for every node and ``simulate``,
    with a comment header: where it came from, the fit's quality and why each setting."""
    path = Path(path)
    # Only what is in force: with direct coefficients the masses form is not read.
    unused = tuple(f'vehicle.{name}' for name in MASSES_FORM) \
        if result.config.vehicle.coefficients == 'direct' else ()
    dump_config(result.config, path, omit=unused)
    val = result.validation
    lines = [f'# Identified by auv-domp identify from {source}.',
             '# vehicle: coefficients direct; m22 and, with fin commands, m33 are the prior\'s '
             '(not identifiable from motion alone).',
             f'# Held-out open-loop prediction over {val["horizon_s"]:g} s: position '
             f'{val["position_m"]["median"]:.3f} m median / {val["position_m"]["p95"]:.3f} m '
             f'p95, heading {val["heading_rad"]["median"]:.4f} rad median.',
             '# Settings chosen from the identified time constants:']
    lines += [f'# - {reason}' for reason in result.reasons]
    path.write_text('\n'.join(lines) + '\n' + path.read_text())
    return path
