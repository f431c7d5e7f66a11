"""Identification of the vertical-plane model from a recorded vertical zig-zag.

The vertical twin of :mod:`auv_domp.identification`, by the same integral equation error
(each equation integrated over windows of ``WINDOW`` seconds, linear in its coefficients, a
constant disturbance per segment of the recording)::

    dq/dt = (c_w/m_q) u w - (d_q/m_q) u q - (d_qq/m_q) |q| q - (z_BG W/m_q) sin(theta)
            + (k_s/m_q) u^2 delta_s + w4
    dw/dt = -(d_w/m_w) u w + (c_q/m_w) u q - (d_ww/m_w) |w| w + (b_s k_s/m_w) u^2 delta_s + w3
    dZ/dt - (-u sin(theta) + w cos(theta)) = c_z

with the stern-plane angle the commanded one through a first-order lag found by a line search
(with moment commands the input is ``M`` and its coefficients ``1/m_q`` and ``b_s/m_w``).
What the motion cannot tell apart: the heave mass only scales the heave force, and with
stern-plane angle commands the pitch inertia and the stern-plane gain appear only as
``k_s/m_q``; those masses are the prior's (as in the horizontal plane, the controller acts
the same for any such split). The net buoyancy is not separable from a constant heave force:
the prior's is kept and the rest is the segment's ``w3``, which the observer estimates.

Validated on the held-out end of each segment: the identified model is simulated open loop
over the vertical MPC's horizon with the recorded commands, and its depth and pitch are
compared with the odometry.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
import math
from typing import Any

import casadi as ca
import numpy as np
import numpy.typing as npt

from auv_domp.config import Config, VerticalParams
from auv_domp.control.vertical_mpc import largest_horizon, MAX_GROWTH, unstable_rate
from auv_domp.identification import (_stack_segments, _trapezoids, damping_fit,
                                     _lagged_integrals, _windows, Coefficient, held_command,
                                     held_out_starts, HOLDOUT, IdentificationError, lagged,
                                     LAGS, MIN_DURATION,
                                     MIN_REVERSALS, no_excitation, segments, WINDOW, Z95)
from auv_domp.vertical_model import discrete_model, plant_step_function, steady_state

Array = npt.NDArray[np.float64]

MIN_PITCH_RATE_STD = 0.005
"""Pitch-rate standard deviation below which the vehicle did not pitch, rad/s."""

HELD_OUT_PITCH = 0.05
"""Median held-out pitch error beyond which ``auv-domp identify`` does not write the file
without ``--force``, rad."""


@dataclass(frozen=True)
class VerticalRecording:
    """Vertical odometry and stern-plane commands of a run, as arrays.

    Attributes
    ----------
    t : (n,) odometry stamps, s.
    state : (n, 4) ``[Z, theta, w, q]``: height in the world frame (m, up), pitch (rad,
        positive nose down), heave velocity (m/s) and pitch rate (rad/s).
    u : (n,) surge speed through the water, m/s.
    command_t : (m,) command stamps, s.
    command : (m,) stern-plane angle (rad) or moment (N m).
    kind : ``fin`` or ``torque``.
    part : as :attr:`auv_domp.identification.Recording.part`.
    """

    t: Array
    state: Array
    u: Array
    command_t: Array
    command: Array
    kind: str
    part: tuple[float, float] | None = None


@dataclass
class VerticalIdentification:
    """The result of :func:`identify_vertical`.

    Attributes
    ----------
    vertical : the identified ``vertical`` group (the prior's settings, the coefficients
        replaced).
    coefficients : name to :class:`~auv_domp.identification.Coefficient`.
    stern_time_constant : the identified stern-plane lag, s.
    disturbances : per segment ``start``, ``end`` (s), ``current`` (m/s up), ``w3``
        (m/s^2), ``w4`` (rad/s^2).
    fit : residual standard deviations, R^2, which quadratic dampings were kept.
    validation : held-out prediction errors (``horizon_s``, ``windows``, ``depth_m``,
        ``pitch_rad`` as median / p95 / max).
    config : the prior with ``vertical`` replaced, ready to write.
    warnings : what the user should know.
    reasons : why each setting was chosen (``vertical.R``).
    windows : the held-out windows for figures: ``t`` (s), ``meas`` and ``pred`` (n, 2)
        [depth m, pitch rad] (:func:`auv_domp.plots.plot_vertical_identification`).
    """

    vertical: VerticalParams
    coefficients: dict[str, Coefficient]
    stern_time_constant: float
    disturbances: list[dict[str, Any]]
    fit: dict[str, Any]
    validation: dict[str, Any]
    config: Config
    warnings: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)
    windows: list[dict[str, Any]] = field(default_factory=list)

    def refusal(self) -> str | None:
        """Why the identified model must not be written without ``--force``, or None."""
        pitch = self.validation['pitch_rad']['median']
        if pitch > HELD_OUT_PITCH:
            return (f'the identified vertical model predicts the held-out pitch {pitch:.3g} rad '
                    f'off (median, more than {HELD_OUT_PITCH:g}): not written (--force '
                    'writes it)')
        return None

    def summary(self) -> dict[str, Any]:
        """JSON-ready figures."""
        return {'plane': 'vertical',
                'coefficients': {k: c.as_dict() for k, c in self.coefficients.items()},
                'stern_time_constant': self.stern_time_constant,
                'disturbances': self.disturbances, 'fit': self.fit,
                'validation': self.validation, 'warnings': self.warnings,
                'reasons': self.reasons, 'R': self.config.vertical.R,
                'refusal': self.refusal()}


@dataclass
class _Part:
    dt: float
    t: Array
    Z: Array
    theta: Array
    w: Array
    q: Array
    u: Array
    command: Array


def _prepare(recording: VerticalRecording) -> tuple[list[_Part], int]:
    """Segments of finite, strictly increasing samples, and how many samples were dropped."""
    finite = np.isfinite(recording.t) & np.all(np.isfinite(recording.state), axis=1) \
        & np.isfinite(recording.u)
    commands = np.isfinite(recording.command_t) & np.isfinite(recording.command)
    dropped = int(np.sum(~finite) + np.sum(~commands))
    t, state, u = recording.t[finite], recording.state[finite], recording.u[finite]
    order = np.argsort(t, kind='stable')
    t, state, u = t[order], state[order], u[order]
    keep = np.concatenate(([True], np.diff(t) > 1e-9))
    t, state, u = t[keep], state[keep], u[keep]
    command = held_command(t, recording.command_t[commands], recording.command[commands])
    parts = []
    for s in segments(t):
        if t[s].size >= 20:
            parts.append(_Part(float(np.median(np.diff(t[s]))), t[s], state[s, 0], state[s, 1],
                               state[s, 2], state[s, 3], u[s], command[s]))
    return parts, dropped


def _check_excitation(parts: list[_Part]) -> None:
    duration = sum(p.t[-1] - p.t[0] for p in parts)
    if duration < MIN_DURATION:
        raise IdentificationError(f'the recording covers {duration:.3g} s of vertical motion; '
                                  f'at least {MIN_DURATION:g} s are needed')
    command = np.concatenate([p.command for p in parts])
    reversals = int(np.sum(np.diff(np.sign(command[np.abs(command) > 0])) != 0))
    if reversals < MIN_REVERSALS:
        raise IdentificationError(
            f'the stern plane reversed {reversals} times; at least {MIN_REVERSALS} are needed: '
            'record a vertical zig-zag (vertical.controller: zigzag)')
    q = np.concatenate([p.q for p in parts])
    if float(np.std(q)) < MIN_PITCH_RATE_STD:
        raise IdentificationError(
            f'the vehicle hardly pitched (pitch-rate std {np.std(q):.3g} rad/s < '
            f'{MIN_PITCH_RATE_STD:g}): larger vertical.zigzag_amplitude')


def _drive(part: _Part, kind: str, tau: float) -> Array:
    """Per-interval integrals of the input column: ``u^2 delta_s`` or ``M``, lagged."""
    drive = _lagged_integrals(part.command, part.dt, tau)
    if kind == 'fin':
        drive = drive * (0.5 * (part.u[1:] + part.u[:-1])) ** 2
    return drive


LINEAR_DAMPING = {'pitch': 1, 'heave': 0}
"""Index of each equation's linear damping among its coefficients (pitch: the Munk term
first; heave: the damping first)."""


def _fit(parts, masks, kind: str, tau: float, equation: str, quadratic: bool,
         linear: bool = True):
    """The pitch or heave equation's regression (see the module docstring); without its
    linear damping term where ``linear`` is false."""
    cols, rises = [], []
    for part, mask in zip(parts, masks):
        L, dt = max(1, int(round(WINDOW / part.dt))), part.dt
        if equation == 'pitch':
            terms = [part.u * part.w, -part.u * part.q] \
                + ([-np.abs(part.q) * part.q] if quadratic else []) + [-np.sin(part.theta)]
            rate = part.q
        else:
            terms = [-part.u * part.w, part.u * part.q] \
                + ([-np.abs(part.w) * part.w] if quadratic else [])
            rate = part.w
        if not linear:
            del terms[LINEAR_DAMPING[equation]]
        columns = [_windows(_trapezoids(term, dt), L) for term in terms]
        columns.append(_windows(_drive(part, kind, tau), L))
        columns.append(np.full(part.t.size - L, L * dt))
        cols.append(np.column_stack(columns)[mask[:-L]])
        rises.append((rate[L:] - rate[:-L])[mask[:-L]])
    return _stack_segments(cols, rises, L)


def _equation(parts, masks, kind: str, tau: float, equation: str):
    """The pitch or heave equation's fit, its dampings chosen by
    :func:`auv_domp.identification.damping_fit`: (theta, cov, sigma, cond, quadratic kept,
    linear kept)."""
    (theta, cov, sigma, cond, _, _), quadratic, linear = damping_fit(
        lambda quadratic, linear: _fit(parts, masks, kind, tau, equation, quadratic, linear),
        LINEAR_DAMPING[equation])
    return theta, cov, sigma, cond, quadratic, linear


def _current(part: _Part) -> float:
    """The segment's mean vertical current, m/s up: what the height gained beyond the
    vehicle's own velocity through the water."""
    rate = -part.u * np.sin(part.theta) + part.w * np.cos(part.theta)
    return float((part.Z[-1] - part.Z[0] - np.sum(_trapezoids(rate, part.dt)))
                 / (part.t[-1] - part.t[0]))


def identify_vertical(recording: VerticalRecording, prior: Config) -> VerticalIdentification:
    """Fit the vertical-plane coefficients to ``recording``.

    Parameters
    ----------
    recording : vertical odometry and stern-plane commands (a vertical zig-zag).
    prior : the parameters the run was made with: the heave mass, the net buoyancy, with
        stern-plane angle commands the pitch inertia (or with moment commands the stern-plane
        gain), the limit ``stern_max`` and every setting are taken from its ``vertical``
        group.

    Raises
    ------
    IdentificationError
        when the recording does not excite the vertical plane or a fit says the stern planes
        have no effect; the message says what is missing.
    """
    pv, kind = prior.vertical, recording.kind
    parts, dropped = _prepare(recording)
    warnings = [f'dropped {dropped} samples and commands that were not finite'] if dropped \
        else []
    if not parts:
        raise IdentificationError('no segment of the recording has 20 odometry samples')
    _check_excitation(parts)
    train = [p.t < p.t[0] + (1.0 - HOLDOUT) * (p.t[-1] - p.t[0]) for p in parts]
    sigmas = [_fit(parts, train, kind, tau, 'pitch', True)[2] for tau in LAGS]
    tau = float(LAGS[int(np.argmin(sigmas))])
    a, cov_a, sigma_q, cond_q, quad_q, linear_q = _equation(parts, train, kind, tau, 'pitch')
    b, cov_b, sigma_w, cond_w, quad_w, linear_w = _equation(parts, train, kind, tau, 'heave')
    for name, kept in (('pitch_damping', linear_q), ('heave_damping', linear_w)):
        if not kept:
            warnings.append(f'{name} came out negative beside a significant quadratic '
                            'damping: the damping is taken as all quadratic (0 written)')
    if not a[4] > Z95 * math.sqrt(cov_a[4, 4]):
        raise IdentificationError(
            f'the stern planes have no measurable effect on the pitch rate (gain {a[4]:.3g} '
            f'+- {Z95 * math.sqrt(cov_a[4, 4]):.2g}); check the command topic and its sign')

    m_w = pv.heave_mass
    m_q = pv.pitch_inertia if kind == 'fin' else 1.0 / a[4]
    k_s = a[4] * m_q if kind == 'fin' else pv.stern_gain
    lift = b[3] * m_w / (k_s if kind == 'fin' else 1.0)

    def coefficient(value, variance, scale, unit, prior_value=False):
        return Coefficient(float(value), float(Z95 * math.sqrt(max(variance, 0.0)) * scale),
                           unit, prior_value)

    coefficients = {
        'heave_mass': Coefficient(m_w, 0.0, 'kg', True),
        'pitch_inertia': (Coefficient(m_q, 0.0, 'kg m^2', True) if kind == 'fin' else
                          coefficient(m_q, cov_a[4, 4] / a[4] ** 4, 1.0, 'kg m^2')),
        'stern_gain': (coefficient(k_s, cov_a[4, 4], m_q, 'N m s^2/(m^2 rad)') if kind == 'fin'
                       else Coefficient(k_s, 0.0, 'N m s^2/(m^2 rad)', True)),
        'munk': coefficient(a[0] * m_q, cov_a[0, 0], m_q, 'kg'),
        'pitch_damping': coefficient(a[1] * m_q, cov_a[1, 1], m_q, 'kg m/rad'),
        'pitch_damping_quadratic': coefficient(a[2] * m_q, cov_a[2, 2], m_q, 'kg m^2/rad^2'),
        'restoring': coefficient(a[3] * m_q, cov_a[3, 3], m_q, 'N m'),
        'heave_damping': coefficient(b[0] * m_w, cov_b[0, 0], m_w, 'kg/m'),
        'heave_coupling': coefficient(b[1] * m_w, cov_b[1, 1], m_w, 'kg/rad'),
        'heave_damping_quadratic': coefficient(b[2] * m_w, cov_b[2, 2], m_w, 'kg/m'),
        'stern_lift': coefficient(lift, cov_b[3, 3], m_w / (k_s if kind == 'fin' else 1.0),
                                  '1/m'),
    }
    for name in ('pitch_damping', 'heave_damping', 'restoring'):
        if coefficients[name].value < 0.0:
            raise IdentificationError(
                f'{name} came out negative ({coefficients[name].value:.3g}): the data do not '
                'fit the model; record longer or with a larger zig-zag')
    if coefficients['stern_lift'].value < 0.0:
        warnings.append(f'stern_lift came out negative ({lift:.3g} 1/m): the prior\'s '
                        f'{pv.stern_lift:g} is kept')
        coefficients['stern_lift'] = Coefficient(pv.stern_lift, 0.0, '1/m', True)
    vertical = dataclasses.replace(pv, stern_time_constant=tau, **{
        name: c.value for name, c in coefficients.items()})
    disturbances = [{'start': float(p.t[0]), 'end': float(p.t[-1]), 'current': _current(p),
                     # the net buoyancy is the prior's: w3 is the rest of the constant
                     'w3': float(b[4 + k] - pv.net_buoyancy / m_w), 'w4': float(a[5 + k])}
                    for k, p in enumerate(parts)]
    horizon = pv.Np * pv.Ts
    validation, windows = _held_out(parts, vertical, disturbances, kind, horizon)
    config = prior.replace(**{f'vertical__{name}': getattr(vertical, name)
                              for name in (*coefficients, 'stern_time_constant')},
                           **no_excitation(prior))
    u = float(np.median(np.concatenate([p.u for p in parts])))
    config, reasons = _horizon_held(config)
    config, reason = choose_weight(config, u)
    fit = {'pitch_residual_std': sigma_q, 'heave_residual_std': sigma_w,
           'pitch_condition': cond_q, 'heave_condition': cond_w,
           'quadratic_pitch_damping': quad_q, 'quadratic_heave_damping': quad_w,
           'linear_pitch_damping': linear_q, 'linear_heave_damping': linear_w}
    return VerticalIdentification(config.vertical, coefficients, tau, disturbances, fit,
                                  validation, config, warnings, [reason, *reasons], windows)


def _horizon_held(config: Config) -> tuple[Config, list[str]]:
    """``config`` with ``vertical.Np`` (and ``Nc``) lowered to the largest horizon the
    controller takes for the identified model at ``vehicle.u``
    (:func:`~auv_domp.control.vertical_mpc.check_horizon`: a file it would refuse is not
    written), and why (nothing when the prior's horizon holds)."""
    vertical = config.vertical
    largest = largest_horizon(vertical, config.vehicle.u)
    if largest is None or vertical.Np <= largest:
        return config, []
    config = config.replace(vertical__Np=largest, vertical__Nc=min(vertical.Nc, largest))
    return config, [f'vertical.Np = {largest} (the prior\'s {vertical.Np}): the identified '
                    f'pitch mode grows +{unstable_rate(vertical, config.vehicle.u):.2f} 1/s '
                    f'at vehicle.u = {config.vehicle.u:g} m/s, and the controller takes no '
                    f'horizon over which it grows beyond e^{MAX_GROWTH:g}']


WEIGHT_FACTORS = 0.5 ** np.arange(7)
"""Multiples of the prior's ``vertical.R`` that :func:`choose_weight` tries."""

WEIGHT_TEST = (60.0, 2.0)
"""The closed-loop test of :func:`choose_weight`: duration (s) and start above the depth (m)."""

WEIGHT_TOLERANCE = 1.25
""":func:`choose_weight` takes the largest weight whose recovery's IAE is within this factor
of the best (a smaller weight buys the last of the IAE with a harder-working stern plane)."""


def choose_weight(config: Config, u: float) -> tuple[Config, str]:
    """``config`` with the ``vertical.R`` that holds the identified vehicle, and why: of the
    prior's weight times :data:`WEIGHT_FACTORS`, the largest whose receding-horizon law (the
    vertical MPC's unconstrained condensed problem, linearised about the level line at ``u``
    m/s) recovers the identified model from ``WEIGHT_TEST[1]`` m above the depth over
    ``WEIGHT_TEST[0]`` s with an IAE of ``e_z`` within :data:`WEIGHT_TOLERANCE` of the best
    (an unstable loop never).

    The identified coefficients carry the prior's masses (module docstring), so the moment is
    in other units than the prior's and the prior's weight on it means another thing: on a
    REMUS whose pitch inertia was half the prior's, the prior's 0.3 left the DO-MPC in a
    limit cycle of +-1 m on its own identified model.
    """
    vertical = config.vertical
    A, B = _linearised(vertical, u)
    scores = {}
    for factor in WEIGHT_FACTORS:
        R = float(vertical.R * factor)
        scores[R] = _recovery_iae(A, B, vertical, R)
    least = min(scores.values())
    if not math.isfinite(least):
        raise IdentificationError(
            'no weight vertical.R down to '
            f'{min(scores):.3g} stabilises the identified vertical model: check the recording')
    chosen = max(R for R, iae in scores.items() if iae <= WEIGHT_TOLERANCE * least)
    listed = ', '.join(f'{R:.3g}: {iae:.3g}' for R, iae in scores.items())
    return config.replace(vertical__R=chosen), (
        f'vertical.R = {chosen:.3g}: the largest weight whose linear receding-horizon law '
        f'recovers the identified model from {WEIGHT_TEST[1]:g} m above the depth in '
        f'{WEIGHT_TEST[0]:g} s within {WEIGHT_TOLERANCE:g}x the best IAE of e_z (R: m s; '
        f'{listed})')


def _linearised(vertical: VerticalParams, u: float) -> tuple[Array, Array]:
    """The vertical MPC's one-period model about the level line at ``u`` (m/s): (A (4, 4),
    B (4, 1)) of ``x+ = A x + B M``."""
    F = discrete_model(vertical, vertical.Ts, vertical.substeps)
    x, M = ca.SX.sym('x', 4), ca.SX.sym('M')
    x_next = F(x, M, ca.DM.zeros(4), ca.DM([u, 0.0]))
    jac = ca.Function('vertical_linearised', [x, M],
                      [ca.jacobian(x_next, x), ca.jacobian(x_next, M)])
    x_ss, M_ss = steady_state(np.zeros(4), vertical, u)
    A, B = jac(x_ss, M_ss)
    return np.array(A), np.array(B)


def _recovery_iae(A: Array, B: Array, vertical: VerticalParams, R: float) -> float:
    """IAE of e_z (m s) of the unconstrained receding-horizon law with weight ``R`` on the
    linear model, from :data:`WEIGHT_TEST`; infinite when the loop is unstable."""
    Np, Nc = vertical.Np, vertical.Nc
    blocks = np.minimum(np.arange(Np), Nc - 1)
    Phi, Gamma = np.zeros((Np * 4, 4)), np.zeros((Np * 4, Nc))
    power, responses = np.eye(4), []
    for i in range(Np):
        responses.append(power @ B)  # A^i B
        power = A @ power
        Phi[4 * i:4 * i + 4] = power
        for j in range(i + 1):
            Gamma[4 * i:4 * i + 4, blocks[j]:blocks[j] + 1] += responses[i - j]
    Qbar = np.kron(np.eye(Np), np.diag(vertical.Q))
    counts = np.bincount(blocks, minlength=Nc)
    K = -np.linalg.solve(Gamma.T @ Qbar @ Gamma + R * np.diag(counts), Gamma.T @ Qbar @ Phi)[0]
    closed = A + B @ K[None, :]
    if np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0:
        return math.inf
    x, iae = np.array([WEIGHT_TEST[1], 0.0, 0.0, 0.0]), 0.0
    for _ in range(int(round(WEIGHT_TEST[0] / vertical.Ts))):
        iae += abs(x[0]) * vertical.Ts
        x = closed @ x
    return iae


def _held_out(parts: list[_Part], vertical: VerticalParams, disturbances: list[dict],
              kind: str, horizon: float, stride: float = 1.0
              ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Open-loop depth (m) and pitch (rad) errors of ``vertical`` at the end of ``horizon``
    seconds from a start every ``stride`` seconds of each segment's held-out end, and the
    windows (``t``, ``meas``, ``pred`` as [depth, pitch]) of up to :data:`PLOTTED_WINDOWS`
    evenly spaced starts for the figure."""
    free = dataclasses.replace(vertical, stern_max=math.pi / 2)  # the commands were within
    depth, pitch, windows = [], [], []
    for part, d in zip(parts, disturbances):
        dt = part.dt
        steps = max(1, int(round(horizon / dt)))
        starts = held_out_starts(part.t, dt, steps, stride)
        if not starts.size:
            continue
        # Every window at once: one call of the plant step per time step, a column a window.
        step = plant_step_function(free, dt, 1).map(int(starts.size))
        w = np.array([d['current'], 0.0, d['w3'], d['w4']])
        angles = part.command if kind == 'fin' else part.command / (
            vertical.stern_gain * np.maximum(part.u, 1e-6) ** 2)
        fins = lagged(angles, dt, vertical.stern_time_constant)  # (causal: at k0 as of k0)
        s = np.vstack((part.Z[starts], part.theta[starts], part.w[starts], part.q[starts],
                       fins[starts]))
        path = [s[:2]]
        for k in starts[None, :] + np.arange(steps)[:, None]:
            s = step(s, angles[k][None, :], w, part.u[k][None, :]).full()
            path.append(s[:2])
        path = np.stack(path)  # (steps + 1, 2, windows)
        ends = starts + steps
        depth.extend(np.abs(s[0] - part.Z[ends]))
        pitch.extend(np.abs(s[1] - part.theta[ends]))
        for i, (k0, end) in enumerate(zip(starts, ends)):
            window = slice(k0, end + 1)
            windows.append({'t': part.t[window],
                            'meas': np.column_stack((-part.Z[window], part.theta[window])),
                            'pred': np.column_stack((-path[:, 0, i], path[:, 1, i]))})
    if not depth:
        raise IdentificationError(
            f'the held-out part of the recording ({HOLDOUT:.0%}) is shorter than the vertical '
            f'MPC horizon of {horizon:g} s: record longer')

    def stats(values):
        return {'median': float(np.median(values)), 'p95': float(np.percentile(values, 95)),
                'max': float(np.max(values))}

    shown = np.unique(np.linspace(0, len(windows) - 1, PLOTTED_WINDOWS).round().astype(int))
    return ({'horizon_s': horizon, 'windows': len(depth), 'depth_m': stats(depth),
             'pitch_rad': stats(pitch)}, [windows[k] for k in shown])


PLOTTED_WINDOWS = 12
"""Held-out windows drawn by ``identify --plane vertical --plot`` (evenly spaced)."""


def write_vertical_params(result: VerticalIdentification, path, source: str):
    """Write the identified configuration (the prior with the vertical group identified) as
    a params file, with a comment header: where it came from, the fit, and why ``vertical.R``."""
    from pathlib import Path

    from auv_domp.config import dump_config

    path = Path(path)
    dump_config(result.config, path)
    val = result.validation
    lines = [f'# Identified by auv-domp identify --plane vertical from {source}.',
             '# vertical: heave_mass and, with stern-plane angle commands, pitch_inertia are the '
             "prior's (not identifiable from motion alone); net_buoyancy is the prior's.",
             f'# Held-out open-loop prediction over {val["horizon_s"]:g} s: depth '
             f'{val["depth_m"]["median"]:.4f} m median / {val["depth_m"]["p95"]:.4f} m p95, '
             f'pitch {val["pitch_rad"]["median"]:.4f} rad median.']
    lines += [f'# - {reason}' for reason in result.reasons]
    path.write_text('\n'.join(lines) + '\n' + path.read_text())
    return path
