"""The parameter schema of auv_domp: one typed schema for the YAML files, the nodes and the
simulator.

Every parameter is a field of a frozen dataclass whose metadata carries its description (with
the paper symbol), unit, allowed range and whether a running node may change it. The ROS layer
turns that metadata into ``ParameterDescriptor``s; the pure simulation reads the same
``node_name: ros__parameters:`` YAML files. Names are dotted by group: ``vehicle.m``,
``observer.eps``, ``mpc.Np``, ``plant.current``, ``line.start``.

Entry points: :func:`config_from_flat` (dotted name/value mapping to :class:`Config`),
:func:`flatten` (the reverse), :data:`SPECS` (the schema, for the ROS layer and the
documentation) and :data:`NODE_GROUPS`. Bad values raise
:class:`~auv_domp.config.errors.ConfigError` naming the parameter, its value and the rule; the
rules across groups are in :mod:`auv_domp.config.rules`, files in :mod:`auv_domp.config.files`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
import difflib
import math
from typing import Any, Iterator

from auv_domp.config.errors import ConfigError
from auv_domp.config.rules import check_rules


def shown(value: Any, limit: int = 60) -> str:
    """``repr(value)`` for a message, cut to ``limit`` characters: a hostile file must not
    make an error message as large as itself."""
    text = repr(value)
    return text if len(text) <= limit else f'{text[:limit - 5]} ...{text[-1]}'


@dataclass(frozen=True)
class ParamSpec:
    """Schema of one parameter, derived from a dataclass field.

    Attributes
    ----------
    name : dotted parameter name, for example ``mpc.Np``.
    default : default value (float, int, bool, str or a list of floats).
    description : what it is, with the paper symbol and the unit.
    low, high : inclusive range, or None when unbounded.
    low_open : True when ``low`` itself is excluded (``> low`` instead of ``>= low``).
    length : required list length for vector parameters, else None.
    choices : allowed strings for string parameters, else None.
    read_only : True when a change needs a node restart.
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    length: int | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False

    @property
    def kind(self) -> type:
        """Python type of the value: float, int, bool, str or list (of floats)."""
        return type(self.default)

    def check(self, value: Any) -> Any:
        """Return ``value`` coerced to this parameter's type, or raise ConfigError."""
        value = self._coerce(value)
        items = value if isinstance(value, list) else [value]
        if self.length is not None and len(items) != self.length:
            raise ConfigError(f'{self.name} = {shown(value)} must have {self.length} elements '
                              f'({self.description})')
        for item in items:
            self._check_range(value, item)
        if self.choices is not None and value not in self.choices:
            raise ConfigError(f'{self.name} = {shown(value)} must be one of '
                              f'{", ".join(self.choices)} ({self.description})')
        return value

    def range_text(self) -> str:
        """Human-readable allowed range, for messages and documentation."""
        if self.choices:
            return ' | '.join(self.choices)
        low = '' if self.low is None else f'{">" if self.low_open else ">="} {self.low:g}'
        high = '' if self.high is None else f'<= {self.high:g}'
        return ', '.join(part for part in (low, high) if part) or 'any'

    def _coerce(self, value: Any) -> Any:
        kind = self.kind
        if kind is bool:
            if isinstance(value, bool):
                return value
        elif kind is int:
            if isinstance(value, int) and not isinstance(value, bool):
                return value
        elif kind is float:
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                return float(value)
        elif kind is str:
            if isinstance(value, str):
                return value
        elif kind is list:
            if isinstance(value, (list, tuple)) and all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
                return [float(v) for v in value]
        raise ConfigError(f'{self.name} = {shown(value)} must be of type {kind.__name__} '
                          f'({self.description})')

    def _check_range(self, value: Any, item: Any) -> None:
        if not isinstance(item, (int, float)) or isinstance(item, bool):
            return
        if not math.isfinite(item):
            raise ConfigError(f'{self.name} = {shown(value)} must be finite ({self.description})')
        too_low = self.low is not None and (item <= self.low if self.low_open
                                            else item < self.low)
        too_high = self.high is not None and item > self.high
        if too_low or too_high:
            raise ConfigError(f'{self.name} = {shown(value)} must be {self.range_text()} '
                              f'({self.description})')


def _p(default: Any, description: str, *, low: float | None = None, high: float | None = None,
       low_open: bool = False, length: int | None = None,
       choices: tuple[str, ...] | None = None, read_only: bool = False) -> Any:
    """Declare a dataclass field carrying its parameter schema in the metadata."""
    meta = dict(description=description, low=low, high=high, low_open=low_open, length=length,
                choices=choices, read_only=read_only)
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


def _fin_angle(moment: float, gain: float, u: float, limit: float) -> float:
    """Fin angle (rad) that produces ``moment`` (N m) with the coefficient ``gain`` of
    ``moment = gain u^2 delta`` at speed ``u`` (m/s), saturated at ``+-limit``."""
    delta = moment / (gain * max(u, 1e-6) ** 2)
    return float(min(max(delta, -limit), limit))


@dataclass(frozen=True)
class VehicleParams:
    """The vehicle in the horizontal plane (spec 'Model'; Fossen notation).

    The model's coefficients come from the masses and hydrodynamic derivatives
    (``coefficients: masses``, the paper's form: the sway-yaw coupling is ``m11`` and the Munk
    coefficient ``m22 - m11``), or are given one by one (``coefficients: direct``, for an
    identified vehicle: ``auv-domp identify`` writes this form), so that a coupling and a Munk
    moment that do not come from one pair of masses can be expressed.
    """

    coefficients: str = _p('masses', 'how the model coefficients are given: masses (m, X_udot, '
                           'Y_vdot, Z_wdot or m33_override, Y_v, N_r; coupling m11, Munk '
                           'coefficient m22 - m11) or direct (sway_mass, yaw_inertia, '
                           'sway_damping, yaw_damping, sway_coupling, munk)',
                           choices=('masses', 'direct'))
    m: float = _p(30.5, 'vehicle mass m, kg', low=0.0, low_open=True)
    X_udot: float = _p(-0.930, 'surge added mass X_udot, kg', high=0.0)
    Y_vdot: float = _p(-35.5, 'sway added mass Y_vdot, kg', high=0.0)
    Z_wdot: float = _p(-35.5, 'added mass Z_wdot used for m33 = m - Z_wdot as in the paper, kg',
                       high=0.0)
    m33_override: float = _p(0.0, 'yaw inertia m33, kg m^2; 0 derives m33 = m - Z_wdot',
                             low=0.0)
    Y_v: float = _p(-262.0, 'sway damping Y_v (d22 = -Y_v), kg/s', high=0.0)
    N_r: float = _p(-188.0, 'yaw damping N_r (d33 = -N_r), kg m^2/s', high=0.0)
    sway_mass: float = _p(66.0, 'coefficients direct: sway mass m22 (rigid body and added), '
                          'kg', low=0.0, low_open=True)
    yaw_inertia: float = _p(66.0, 'coefficients direct: yaw inertia m33 (rigid body and '
                            'added), kg m^2', low=0.0, low_open=True)
    sway_damping: float = _p(262.0, 'coefficients direct: linear sway damping d22, kg/s',
                             low=0.0)
    yaw_damping: float = _p(188.0, 'coefficients direct: linear yaw damping d33, kg m^2/s',
                            low=0.0)
    sway_coupling: float = _p(31.43, 'coefficients direct: sway-yaw coupling c_r in dv/dt = '
                              '(-d22 v - c_r u r) / m22, kg')
    munk: float = _p(34.57, 'coefficients direct: Munk coefficient c_v in dr/dt = (c_v u v - '
                     'd33 r + N) / m33, kg')
    yaw_damping_quadratic: float = _p(0.0, 'quadratic yaw damping d33q: the yaw equation '
                                      'gains -d33q |r| r, kg m^2/rad', low=0.0)
    u: float = _p(2.5, 'nominal surge speed u (the plant\'s speed, and the controller\'s '
                  'until odometry reports one), m/s', low=0.0, low_open=True, high=10.0)
    delta_max: float = _p(0.2617993877991494, 'rudder limit delta_max, rad', low=0.0,
                          low_open=True, high=math.pi / 2)
    rudder_gain: float = _p(6.15, 'rudder torque coefficient k in N = k u^2 delta, '
                            'N m s^2/(m^2 rad)', low=0.0, low_open=True)
    torque_limit: float = _p(0.0, 'actuator torque limit, N m; the limit is N_max(u) = '
                             'min(k u^2 delta_max, torque_limit); 0: no limit beyond the fin',
                             low=0.0)
    fin_time_constant: float = _p(0.0, 'first-order lag of the fin angle, s (0: none); the '
                                  'plant simulates it, the prediction model does not',
                                  low=0.0, high=10.0)

    @property
    def m11(self) -> float:
        """Surge mass m11 = m - X_udot, kg."""
        return self.m - self.X_udot

    @property
    def m22(self) -> float:
        """Sway mass m22 = m - Y_vdot, kg (``sway_mass`` when direct)."""
        return self.sway_mass if self.coefficients == 'direct' else self.m - self.Y_vdot

    @property
    def m33(self) -> float:
        """Yaw inertia m33 = m - Z_wdot (paper) unless overridden, kg m^2 (``yaw_inertia``
        when direct)."""
        if self.coefficients == 'direct':
            return self.yaw_inertia
        return self.m33_override if self.m33_override > 0.0 else self.m - self.Z_wdot

    @property
    def d22(self) -> float:
        """Sway damping d22 = -Y_v, kg/s (``sway_damping`` when direct)."""
        return self.sway_damping if self.coefficients == 'direct' else -self.Y_v

    @property
    def d33(self) -> float:
        """Yaw damping d33 = -N_r, kg m^2/s (``yaw_damping`` when direct)."""
        return self.yaw_damping if self.coefficients == 'direct' else -self.N_r

    @property
    def c_r(self) -> float:
        """Sway-yaw coupling c_r of the sway equation, kg: m11, or ``sway_coupling``."""
        return self.sway_coupling if self.coefficients == 'direct' else self.m11

    @property
    def c_v(self) -> float:
        """Munk coefficient c_v of the yaw equation, kg: m22 - m11, or ``munk``."""
        return self.munk if self.coefficients == 'direct' else self.m22 - self.m11

    def n_max_at(self, u: float) -> float:
        """Rudder torque limit at surge speed ``u`` (m/s): ``min(k u^2 delta_max,
        torque_limit)``, N m (spec 'Model')."""
        fin = self.rudder_gain * u ** 2 * self.delta_max
        return min(fin, self.torque_limit) if self.torque_limit > 0.0 else fin

    @property
    def N_max(self) -> float:
        """Rudder torque limit at the nominal speed, N m (about 10.06 N m for REMUS)."""
        return self.n_max_at(self.u)

    def fin_torque(self, delta: float, u: float) -> float:
        """Torque of the fin at angle ``delta`` (rad) and speed ``u`` (m/s): ``k u^2 delta``,
        capped at ``torque_limit``, N m."""
        N = self.rudder_gain * u ** 2 * delta
        limit = self.torque_limit
        return float(min(max(N, -limit), limit)) if limit > 0.0 else float(N)

    def fin_angle(self, N: float, u: float) -> float:
        """Fin angle that produces torque ``N`` (N m) at speed ``u`` (m/s): ``N / (k u^2)``,
        saturated at ``delta_max``, rad."""
        return _fin_angle(N, self.rudder_gain, u, self.delta_max)


@dataclass(frozen=True)
class ObserverParams:
    """High-gain disturbance observer, per channel [e, psi, v, r] (spec 'High-gain observer')."""

    enabled: bool = _p(True, 'use the disturbance observer; false feeds what = 0 to the MPC')
    a1: list = _p([3.0, 3.0, 3.0, 3.0], 'observer gain a1 per channel (h1 = a1/eps), 1',
                  low=0.0, low_open=True, high=1e3, length=4)
    a2: list = _p([2.0, 2.0, 2.0, 2.0], 'observer gain a2 per channel (h2 = a2/eps^2), 1',
                  low=0.0, low_open=True, high=1e3, length=4)
    eps: list = _p([1.0, 1.0, 1.0, 1.0], 'high-gain time constant eps per channel, s',
                   low=1e-4, high=1e3, length=4)
    rate: float = _p(20.0, 'observer update rate, Hz', low=0.0, low_open=True, high=1000.0,
                     read_only=True)
    method: str = _p('exact', 'discretisation of the observer: exact (zero-order hold, '
                     'matrix exponential) or euler (forward Euler sub-steps)',
                     choices=('exact', 'euler'))
    substeps: int = _p(1, 'forward Euler sub-steps per observer update (method euler)',
                       low=1, high=1000)
    input: str = _p('command', 'the torque the observer books over an interval: command (the '
                    'rudder_torque stamped with its first sample) or feedback (the fin angle '
                    'the vehicle reports on joint_states as applied over it, stamped with its '
                    'end, N = k u^2 delta, and with the vertical plane the stern plane\'s, '
                    'M = k_s u^2 delta_s: '
                    'saturation and late application are seen; no estimate is published '
                    'ahead)', choices=('command', 'feedback'), read_only=True)
    feedback_tolerance: float = _p(0.25, 'input feedback: a joint_states sample stamped within '
                                   'this fraction of the observer period 1/rate of an '
                                   'interval\'s end is the fin over that interval (a driver '
                                   'stamps with its own clock), 1', low=0.0, high=0.49)

    @property
    def feedback_window(self) -> float:
        """How far a joint_states report may be stamped from an interval's end and still be
        its feedback: ``feedback_tolerance`` of the period ``1 / rate``, s."""
        return self.feedback_tolerance / self.rate


@dataclass(frozen=True)
class MpcParams:
    """Model predictive controller (spec 'Nonlinear MPC')."""

    model: str = _p('nonlinear', 'prediction model: nonlinear (NMPC) or linear (LMPC, '
                    'forward Euler on the linearisation A0, B0)', choices=('nonlinear', 'linear'))
    Ts: float = _p(1.0, 'control period Ts, s', low=0.0, low_open=True, high=10.0,
                   read_only=True)
    Np: int = _p(10, 'prediction horizon Np, steps', low=1, high=500)
    Nc: int = _p(10, 'control horizon Nc, steps (inputs held after Nc)', low=1, high=500)
    Q: list = _p([1.0, 100.0, 0.0, 10.0], 'state weights Q = diag(q_e, q_psi, q_v, q_r), '
                 'in 1/m^2, 1/rad^2, s^2/m^2, s^2/rad^2', low=0.0, length=4)
    R: float = _p(1.0, 'input weight R on the rudder torque, 1/(N m)^2', low=0.0,
                  low_open=True)
    terminal: str = _p('none', 'terminal cost: none, or lqr (discrete LQR cost-to-go of the '
                       'linearisation)', choices=('none', 'lqr'))
    substeps: int = _p(4, 'RK4 sub-steps per control period in the prediction', low=1,
                       high=100)
    offset_free: bool = _p(True, 'penalise deviations from the steady state that holds the line '
                           'under the estimated disturbance instead of from zero')
    solver: str = _p('condensed', 'solver: condensed (Gauss-Newton SQP on the condensed '
                     'problem, compiled C), sqp (CasADi sqpmethod with qrqp on the multiple-'
                     'shooting NLP) or ipopt (IPOPT on the same NLP)',
                     choices=('condensed', 'sqp', 'ipopt'))
    max_iter: int = _p(50, 'maximum solver iterations per step', low=1, high=10000)
    rti: bool = _p(False, 'real-time iteration (solver condensed): one Gauss-Newton step per '
                   'control step from the shifted previous plan, used without a convergence '
                   'test (a cold start still converges); faster, not the converged optimum')
    time_budget: float = _p(0.0, 'wall-time budget of one solve, s (0: none); a solve that '
                            'overruns it stops and falls back to the shifted previous plan',
                            low=0.0, high=10.0)
    speed_source: str = _p('measured', 'surge speed of the prediction model, the torque limit '
                           'N_max(u) and the offset-free target: measured (odometry '
                           'twist.linear.x, low-pass filtered; vehicle.u until the first '
                           'sample) or nominal (always vehicle.u)',
                           choices=('measured', 'nominal'))
    speed_filter: float = _p(1.0, 'time constant of the low-pass filter on the measured surge '
                             'speed, s (0: none)', low=0.0, high=60.0)
    fin_rate_limit: float = _p(0.0, 'largest fin rate the plan may command, rad/s (0: no '
                               'limit): |N_i+1 - N_i| <= k u^2 rate Ts for every planned '
                               'move, the first one from the last command', low=0.0,
                               high=10.0)


@dataclass(frozen=True)
class LineParams:
    """The reference line in the world frame (odom, ENU), followed from start towards end."""

    start: list = _p([0.0, 0.0], 'start point of the reference line [x, y] in the world '
                     'frame, m', length=2)
    end: list = _p([1000.0, 0.0], 'end point of the reference line [x, y] in the world '
                   'frame, m', length=2)


@dataclass(frozen=True)
class GuidanceParams:
    """What the vehicle follows and which controller steers it."""

    controller: str = _p('mpc', 'controller: mpc (the DO-MPC of the mpc and observer groups), '
                         'ilos (integral line-of-sight guidance with a PD heading '
                         'controller, the ilos group), or an excitation manoeuvre for '
                         'identification: zigzag or prbs (the excitation group)',
                         choices=('mpc', 'ilos', 'zigzag', 'prbs'))
    waypoints: list = _p([], 'route waypoints [x0, y0, x1, y1, ...] in the world frame, m; '
                         'empty: the single line line.start -> line.end', read_only=True)
    max_route_poses: int = _p(1000, 'most poses a route received on the route topic may have '
                              '(a longer one is refused and the route in force kept)',
                              low=2, high=100000)
    acceptance_radius: float = _p(10.0, 'leg switching distance, m (see guidance.switch)',
                                  low=0.0, low_open=True)
    predict_corners: bool = _p(True, 'the MPC targets follow the route around the next corner '
                               'within the horizon; false: only the active leg')
    switch: str = _p('progress', 'leg switching rule: progress (the along-track distance left '
                     'to the leg end is below acceptance_radius) or radius (within '
                     'acceptance_radius of the waypoint, or past it along the leg)',
                     choices=('progress', 'radius'))


@dataclass(frozen=True)
class IlosParams:
    """Integral line-of-sight guidance with a PD heading controller (Borhaug, Pavlov and
    Pettersen 2008), the classic baseline (docs/routes.md 'Baseline')."""

    lookahead: float = _p(20.0, 'lookahead distance Delta, m', low=0.0, low_open=True)
    kappa: float = _p(0.3, 'integral gain kappa of the cross-track integral, 1', low=0.0)
    Kp: float = _p(20.0, 'heading proportional gain, N m/rad', low=0.0)
    Kd: float = _p(60.0, 'yaw-rate derivative gain, N m s/rad', low=0.0)


@dataclass(frozen=True)
class ExcitationParams:
    """Excitation manoeuvres that record identification data (docs/vehicle.md).

    Both command the fin angle +-amplitude about a base heading that points back towards the
    line once the vehicle leaves the corridor: ``zigzag`` is the ship-manoeuvring zig-zag test
    (the rudder reverses when the heading passes +-heading_switch about the base heading),
    ``prbs`` reverses it at random multiples of prbs_period, within the same heading band.
    """

    amplitude: float = _p(0.15, 'fin angle of the manoeuvre, rad (clipped to '
                          'vehicle.delta_max)', low=0.0, low_open=True, high=math.pi / 2)
    heading_switch: float = _p(0.35, 'heading about the base heading at which the zig-zag '
                               'reverses the rudder (and the band the PRBS stays in), rad',
                               low=0.0, low_open=True, high=math.pi / 2)
    corridor: float = _p(20.0, 'half-width of the corridor about the line, m: at its edge the '
                         'base heading points back at heading_switch', low=0.0,
                         low_open=True)
    prbs_period: float = _p(2.0, 'PRBS: shortest time between reversals, s', low=0.0,
                            low_open=True, high=600.0)
    seed: int = _p(0, 'PRBS: seed of the random sequence', low=0, high=2 ** 31 - 1)


@dataclass(frozen=True)
class PlantParams:
    """Simulated vehicle and environment in the world frame (odom, ENU)."""

    initial_pose: list = _p([0.0, 10.0, 0.5235987755982988], 'initial pose [x, y, yaw] in the '
                            'world frame, m, m, rad', length=3)
    initial_twist: list = _p([0.0, 0.0], 'initial sway velocity and yaw rate [v, r], m/s, rad/s',
                             length=2)
    current: list = _p([0.0, 0.1], 'sea current velocity [c_x, c_y] in the world frame, m/s',
                       length=2, low=-5.0, high=5.0)
    sway_force: float = _p(26.4, 'external sway force (w3 = force / m22), N')
    yaw_moment: float = _p(0.0, 'external yaw moment (w4 = moment / m33), N m')
    yaw_rate_disturbance: float = _p(0.0, 'heading-rate disturbance w2, rad/s')
    dt: float = _p(0.01, 'plant integration step (RK4), s', low=0.0, low_open=True, high=1.0,
                   read_only=True)
    current_model: str = _p('constant', 'sea current model (docs/routes.md \'Currents and '
                            'noise\'): constant (plant.current), sinusoidal in time, '
                            'gauss_markov (first-order random around the mean) or field '
                            '(varies with position)',
                            choices=('constant', 'sinusoidal', 'gauss_markov', 'field'),
                            read_only=True)
    current_amplitude: list = _p([0.0, 0.0], 'current variation [a_x, a_y], m/s: sinusoid '
                                 'amplitude, Gauss-Markov standard deviation or field '
                                 'amplitude per world axis', length=2, low=0.0, high=5.0,
                                 read_only=True)
    current_period: float = _p(300.0, 'period of the sinusoidal current, s', low=0.0,
                               low_open=True, read_only=True)
    current_tau: float = _p(120.0, 'correlation time of the Gauss-Markov current, s', low=0.0,
                            low_open=True, read_only=True)
    current_wavelength: float = _p(400.0, 'wavelength of the spatial current field, m',
                                   low=0.0, low_open=True, read_only=True)
    noise_std: list = _p([0.0, 0.0, 0.0, 0.0, 0.0], 'odometry noise standard deviation '
                         '[X m, Y m, yaw rad, v m/s, r rad/s] (white, Gaussian)', length=5,
                         low=0.0, read_only=True)
    seed: int = _p(0, 'seed of the random current and the odometry noise', low=0,
                   high=2 ** 31 - 1, read_only=True)
    own_vehicle: bool = _p(False, 'the plant simulates the plant_vehicle group (a vehicle the '
                           'controller does not know); false: the controller\'s vehicle group',
                           read_only=True)
    own_vertical: bool = _p(False, 'the plant simulates the coefficients of the plant_vertical '
                            'group in the vertical plane (its environment stays the vertical '
                            'group\'s); false: the controller\'s vertical group', read_only=True)
    input: str = _p('torque', 'what the plant takes: torque (rudder_torque, N m) or fin '
                    '(rudder_angle, rad; N = k u^2 delta through the fin lag)',
                    choices=('torque', 'fin'), read_only=True)
    surge_steps: list = _p([], 'surge speed schedule [t0, u0, t1, u1, ...]: from time t_k (s) '
                           'the plant moves at u_k (m/s); empty: the vehicle\'s u throughout',
                           read_only=True)
    twist: str = _p('water', 'what the simulated odometry twist is relative to: water (DVL '
                    'water track: the model\'s velocities) or ground (DVL bottom track: the '
                    'current added in body axes to linear.x and linear.y)',
                    choices=('water', 'ground'), read_only=True)


@dataclass(frozen=True)
class VerticalParams:
    """The vertical plane: depth and pitch steered with the stern planes (docs/vertical.md).

    Coefficients in REP-103 body axes (x forward, y left, z up; pitch positive nose down),
    from Prestero's REMUS table (T. Prestero, "Verification of a six-degree of freedom
    simulation model for the REMUS autonomous underwater vehicle", MIT/WHOI, 2001, Tables
    4.1-4.6: m = 30.48 kg, W = 299 N, B = 306 N, z_G = 1.96 cm, I_yy = 3.45 kg m^2, Z_wdot =
    -35.5 kg, M_qdot = -4.88 kg m^2, Z_uw = -28.6 kg/m, Z_uq = -5.22 kg/rad, M_uw = 24.0 kg,
    M_uq = -2.0 kg m/rad, Z_ww = -131 kg/m, M_qq = -188 kg m^2/rad^2, Z_uuds = -9.64
    kg/(m rad), M_uuds = -6.15 kg/rad), turned from its body axes (z down) into REP-103's.
    """

    enabled: bool = _p(False, 'steer depth and pitch with the stern planes as well; false: the '
                       'horizontal plane only (the paper)', read_only=True)
    controller: str = _p('mpc', 'vertical controller: mpc (the DO-MPC in the vertical plane), '
                         'pid (a depth autopilot by successive loop closure: depth error '
                         '-> pitch set-point -> stern plane), or zigzag (the vertical '
                         'zig-zag manoeuvre that records identification data)',
                         choices=('mpc', 'pid', 'zigzag'))
    heave_mass: float = _p(66.0, 'heave mass m_w = m - Z_wdot, kg', low=0.0, low_open=True)
    pitch_inertia: float = _p(8.33, 'pitch inertia m_q = I_yy - M_qdot, kg m^2', low=0.0,
                              low_open=True)
    heave_damping: float = _p(28.6, 'heave damping d_w = -Z_uw in m_w dw/dt = -d_w u w + ..., '
                              'kg/m', low=0.0)
    heave_coupling: float = _p(25.26, 'heave-pitch coupling c_q = m + Z_uq in m_w dw/dt = '
                               '... + c_q u q, kg/rad')
    munk: float = _p(24.0, 'pitch Munk coefficient c_w = M_uw in m_q dq/dt = c_w u w + ..., kg')
    pitch_damping: float = _p(2.0, 'pitch damping d_q = -M_uq in m_q dq/dt = ... - d_q u q, '
                              'kg m/rad', low=0.0)
    heave_damping_quadratic: float = _p(131.0, 'quadratic heave damping d_ww = -Z_ww: the heave '
                                        'equation gains -d_ww |w| w, kg/m', low=0.0)
    pitch_damping_quadratic: float = _p(188.0, 'quadratic pitch damping d_qq = -M_qq: the pitch '
                                        'equation gains -d_qq |q| q, kg m^2/rad^2', low=0.0)
    restoring: float = _p(5.86, 'pitch restoring moment z_BG W (centre of gravity z_BG below '
                          'the centre of buoyancy): the pitch equation gains -z_BG W sin(theta), '
                          'N m', low=0.0)
    net_buoyancy: float = _p(7.0, 'net buoyancy B - W, N (positive: the vehicle floats up)',
                             low=-1000.0, high=1000.0)
    stern_gain: float = _p(6.15, 'stern-plane moment coefficient k_s in M = k_s u^2 delta_s '
                           '(positive delta_s pitches the nose down), N m s^2/(m^2 rad)',
                           low=0.0, low_open=True)
    stern_lift: float = _p(1.5675, 'heave force of the stern planes per unit of their moment, '
                           'Z_uuds / M_uuds, 1/m', low=0.0)
    stern_max: float = _p(0.2617993877991494, 'stern-plane limit delta_s,max, rad', low=0.0,
                          low_open=True, high=math.pi / 2)
    stern_time_constant: float = _p(0.0, 'first-order lag of the stern plane, s (0: none); the '
                                    'plant simulates it, the prediction model does not',
                                    low=0.0, high=10.0)
    stern_rate_limit: float = _p(0.0, 'largest stern-plane rate the vertical controller may '
                                 'command, rad/s (0: no limit): the plan\'s moves, its first '
                                 'from the last command, and the PID\'s and zig-zag\'s moves '
                                 'are kept within stern_rate_limit * vertical.Ts', low=0.0,
                                 high=100.0)
    depth: float = _p(10.0, 'depth of the reference line where vertical.depths is empty, m '
                      '(positive down: z = -depth in odom)', low=0.0, high=11000.0)
    depths: list = _p([], 'depth at each waypoint of guidance.waypoints (or at line.start and '
                      'line.end), m, positive down; a leg between two depths descends or '
                      'climbs at a constant flight-path angle; empty: vertical.depth '
                      'throughout', low=0.0, high=11000.0, read_only=True)
    min_depth: float = _p(1.0, 'shallowest depth the controller may plan (the surface '
                          'envelope), m', low=0.0, high=11000.0)
    max_depth: float = _p(100.0, 'deepest depth the controller may plan, m', low=0.0,
                          low_open=True, high=11000.0)
    theta_max: float = _p(0.35, 'largest pitch |theta| the controller may plan, rad', low=0.0,
                          low_open=True, high=1.4)
    Ts: float = _p(0.2, 'control period of the vertical plane, s (a whole number of observer '
                   'periods; REMUS is open-loop unstable in pitch at speed, doubling in about '
                   '0.4 s at 2.5 m/s, so it needs a faster loop than the horizontal plane)',
                   low=0.0, low_open=True, high=10.0, read_only=True)
    Np: int = _p(15, 'prediction horizon of the vertical MPC, steps (the controller refuses one '
                 'over which the unstable pitch mode grows beyond e^12: 38 steps of 0.2 s at '
                 '2.5 m/s for REMUS)', low=1, high=500)
    Nc: int = _p(10, 'control horizon of the vertical MPC, steps (moments held after Nc)',
                 low=1, high=500)
    substeps: int = _p(1, 'RK4 sub-steps per vertical control period in the prediction',
                       low=1, high=100)
    Q: list = _p([1.0, 10.0, 0.0, 1.0], 'vertical state weights diag(q_z, q_theta, q_w, q_q) '
                 'on [e_z, theta, w, q], in 1/m^2, 1/rad^2, s^2/m^2, s^2/rad^2', low=0.0,
                 length=4)
    R: float = _p(0.3, 'input weight on the stern-plane moment, 1/(N m)^2', low=0.0,
                  low_open=True)
    terminal: str = _p('none', 'terminal cost of the vertical MPC: none, or lqr (the discrete '
                       'LQR cost-to-go of the model linearised about level flight at '
                       'vehicle.u: the view of an infinite horizon, which single shooting '
                       'cannot predict over the unstable pitch mode)', choices=('none', 'lqr'))
    envelope_weight: float = _p(1e6, 'weight of the soft pitch and depth-envelope constraints '
                                'on each planned stage beyond them, 1/rad^2 and 1/m^2', low=0.0,
                                low_open=True)
    a1: list = _p([3.0, 3.0, 3.0, 3.0], 'observer gain a1 per vertical channel [e_z, theta, w, '
                  'q] (h1 = a1/eps), 1', low=0.0, low_open=True, high=1e3, length=4)
    a2: list = _p([2.0, 2.0, 2.0, 2.0], 'observer gain a2 per vertical channel (h2 = '
                  'a2/eps^2), 1', low=0.0, low_open=True, high=1e3, length=4)
    eps: list = _p([1.0, 1.0, 1.0, 1.0], 'high-gain time constant eps per vertical channel, s',
                   low=1e-4, high=1e3, length=4)
    w_bound: list = _p([1.0, 0.5, 5.0, 5.0], 'physical bound of the vertical estimate |what| '
                       '[w1 m/s, w2 rad/s, w3 m/s^2, w4 rad/s^2]; beyond it the observer '
                       'resets', low=0.0, low_open=True, length=4)
    pid_depth: list = _p([0.08, 0.004], 'PID depth loop [Kp rad/m, Ki rad/(m s)]: depth error '
                         '-> pitch set-point, clipped to theta_max', low=0.0, length=2)
    pid_pitch: list = _p([30.0, 15.0], 'PID pitch loop [Kp N m/rad, Kd N m s/rad]: pitch error '
                         '-> stern-plane moment', low=0.0, length=2)
    zigzag_amplitude: float = _p(0.15, 'vertical zig-zag: stern-plane angle of the manoeuvre, '
                                 'rad (clipped to stern_max)', low=0.0, low_open=True,
                                 high=math.pi / 2)
    zigzag_pitch: float = _p(0.15, 'vertical zig-zag: pitch about the base pitch at which the '
                             'stern plane reverses, rad', low=0.0, low_open=True, high=1.4)
    zigzag_corridor: float = _p(2.0, 'vertical zig-zag: half-height of the depth corridor about '
                                'the reference, m: at its edge the base pitch points back at '
                                'zigzag_pitch', low=0.0, low_open=True)
    current: float = _p(0.0, 'plant: vertical current, m/s (positive up)', low=-5.0, high=5.0)
    heave_force: float = _p(0.0, 'plant: external heave force (w3 = force / m_w), N (positive '
                            'up)')
    pitch_moment: float = _p(0.0, 'plant: external pitch moment (w4 = moment / m_q), N m '
                             '(positive nose down)')
    initial_state: list = _p([10.0, 0.0, 0.0, 0.0], 'plant: initial [depth m, pitch rad, heave '
                             'velocity m/s, pitch rate rad/s]', length=4, read_only=True)

    def n_max_at(self, u: float) -> float:
        """Stern-plane moment limit at surge speed ``u`` (m/s): ``k_s u^2 delta_s,max``, N m."""
        return self.stern_gain * u ** 2 * self.stern_max

    def fin_angle(self, M: float, u: float) -> float:
        """Stern-plane angle that produces the pitch moment ``M`` (N m) at speed ``u`` (m/s),
        saturated at ``stern_max``, rad."""
        return _fin_angle(M, self.stern_gain, u, self.stern_max)

    def stern_moment(self, delta: float, u: float) -> float:
        """Pitch moment of the stern planes at angle ``delta`` (rad) and speed ``u`` (m/s):
        ``k_s u^2 delta``, N m."""
        return float(self.stern_gain * u ** 2 * delta)


@dataclass(frozen=True)
class SimParams:
    """Settings of a simulated run."""

    duration: float = _p(500.0, 'simulated duration of the run, s', low=0.0, low_open=True)


@dataclass(frozen=True)
class RosParams:
    """Settings of the ROS nodes only; the pure simulation ignores them."""

    world_frame: str = _p('odom', 'world frame id of poses (REP-105)', read_only=True)
    body_frame: str = _p('base_link', 'body frame id of twists and wrenches (REP-103 FLU)',
                         read_only=True)
    path_frame: str = _p('path', 'frame id of the path-frame current estimate (x along the '
                         'line, y to its left)', read_only=True)
    speed: float = _p(1.0, 'plant real-time factor: simulated seconds per wall second',
                      low=0.0, low_open=True, high=1000.0, read_only=True)
    publish_clock: bool = _p(True, 'plant publishes /clock (sim time for every node)',
                             read_only=True)
    start_paused: bool = _p(False, 'plant waits for a call of its ~/start service before '
                            'simulating', read_only=True)
    pause_at: float = _p(0.0, 'sim time at which the plant pauses again, holding and '
                         'republishing its state (0: never; auv-domp run sets its duration), s',
                         low=0.0, high=1e9, read_only=True)
    command_wait: int = _p(4, 'ticks the plant waits for the command answering its last '
                           'odometry before integrating with the held one (keeps a loop run '
                           'faster than real time in step with the controller; 0: never '
                           'waits; auv-domp run raises it to a second of ticks)', low=0,
                           high=1000, read_only=True)
    diagnostics_period: float = _p(1.0, 'period of /diagnostics messages (steady clock), s',
                                   low=0.01, high=60.0, read_only=True)
    thread_priority: int = _p(0, 'SCHED_FIFO priority of the threads of mpc_node and '
                              'observer_node, 1-99 (0: the normal scheduler); needs root, '
                              'CAP_SYS_NICE or an rtprio limit, else a warning', low=0, high=99,
                              read_only=True)
    fin_command_joints: str = _p('', 'joints of a ros2_control forward command controller '
                                 'that take the fin angle, comma-separated in its order (for '
                                 'example rudder_upper,rudder_lower): mpc_node then also '
                                 'publishes fin_commands (std_msgs/Float64MultiArray, the '
                                 'angle for each, rad; remap it to the controller\'s '
                                 '~/commands); empty: not published', read_only=True)
    autostart: bool = _p(True, 'mpc_node and observer_node (managed, lifecycle nodes) configure '
                         'and activate themselves at start; false: they wait unconfigured for '
                         'a lifecycle manager (ros2 lifecycle set /mpc_node configure, then '
                         'activate)', read_only=True)


@dataclass(frozen=True)
class SafetyParams:
    """Fail-safe behaviour of the nodes (docs/faults.md)."""

    odom_timeout: float = _p(1.0, 'odometry older than this (steady clock since the last '
                             'accepted sample) makes the MPC publish the stale command, s',
                             low=0.0, low_open=True, high=60.0)
    stale_command: str = _p('zero', 'command while odometry is stale: zero torque, or hold '
                            'the last command', choices=('zero', 'hold'))
    estimate_timeout: float = _p(1.0, 'a disturbance estimate older than this is stale, s',
                                 low=0.0, low_open=True, high=60.0)
    estimate_fallback: str = _p('nominal', 'with a stale or missing estimate the MPC uses the '
                                'nominal model (what = 0) or the last good estimate',
                                choices=('nominal', 'last'))
    feasibility_delay: float = _p(5.0, 'the feasibility monitor reports a line that cannot be '
                                  'held once the estimate has said so for this long (estimate '
                                  'transients in turns are not reported), s', low=0.0,
                                  high=600.0)
    max_stamp_ahead: float = _p(1.0, 'odometry stamped further ahead of the node\'s clock than '
                                'this is refused (it would become the reference every '
                                'genuine sample is older than), s; 0: not checked', low=0.0,
                                high=3600.0)
    max_speed: float = _p(5.0, 'largest surge speed odometry may report, m/s: a sample beyond '
                          'it, or whose surge speed differs by more than 2 m/s from the speed '
                          'at which its positions advance, is refused (its N_max(u) would '
                          'promise torque the fin does not have)', low=0.0, low_open=True,
                          high=10.0)
    min_speed: float = _p(0.3, 'below this measured surge speed the rudder has no authority: '
                          'the controller publishes the stale command and reports WARN, m/s',
                          low=0.0, high=10.0)
    w_bound: list = _p([2.0, 0.5, 5.0, 2.0], 'physical bound of |what| per channel [w1 m/s, '
                       'w2 rad/s, w3 m/s^2, w4 rad/s^2]; beyond it the observer resets',
                       low=0.0, low_open=True, length=4)


@dataclass(frozen=True)
class Config:
    """All parameters of auv_domp, grouped as in the YAML files."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    observer: ObserverParams = field(default_factory=ObserverParams)
    mpc: MpcParams = field(default_factory=MpcParams)
    line: LineParams = field(default_factory=LineParams)
    guidance: GuidanceParams = field(default_factory=GuidanceParams)
    ilos: IlosParams = field(default_factory=IlosParams)
    excitation: ExcitationParams = field(default_factory=ExcitationParams)
    plant: PlantParams = field(default_factory=PlantParams)
    plant_vehicle: VehicleParams = field(default_factory=VehicleParams)
    vertical: VerticalParams = field(default_factory=VerticalParams)
    plant_vertical: VerticalParams = field(default_factory=VerticalParams)
    sim: SimParams = field(default_factory=SimParams)
    ros: RosParams = field(default_factory=RosParams)
    safety: SafetyParams = field(default_factory=SafetyParams)

    def __post_init__(self) -> None:
        for name, value in flatten(self).items():
            SPECS[name].check(value)
        check_rules(self)

    @property
    def simulated_vehicle(self) -> VehicleParams:
        """The vehicle the plant simulates: ``plant_vehicle`` when ``plant.own_vehicle``,
        else the controller's ``vehicle``."""
        return self.plant_vehicle if self.plant.own_vehicle else self.vehicle

    @property
    def simulated_vertical(self) -> VerticalParams:
        """The vertical coefficients the plant simulates: ``plant_vertical`` when
        ``plant.own_vertical``, else the controller's ``vertical`` group (the environment,
        initial state and ``enabled`` are always the ``vertical`` group's)."""
        return self.plant_vertical if self.plant.own_vertical else self.vertical

    def replace(self, **flat: Any) -> 'Config':
        """Return a copy with dotted parameters changed, for example ``mpc__Np=20``.

        Keys use ``__`` for the dot so they can be keyword arguments.
        """
        values = flatten(self)
        values.update({key.replace('__', '.'): value for key, value in flat.items()})
        return config_from_flat(values)


def _group_classes() -> Iterator[tuple[str, type]]:
    for f in dataclasses.fields(Config):
        yield f.name, f.default_factory  # type: ignore[misc]


def parameter_specs() -> list[ParamSpec]:
    """The schema of every parameter, in declaration order."""
    specs = []
    for group, cls in _group_classes():
        defaults = cls()
        for f in dataclasses.fields(cls):
            specs.append(ParamSpec(name=f'{group}.{f.name}', default=getattr(defaults, f.name),
                                   **f.metadata))
    return specs


SPECS: dict[str, ParamSpec] = {spec.name: spec for spec in parameter_specs()}

NODE_GROUPS: dict[str, tuple[str, ...]] = {
    'plant_node': ('vehicle', 'observer', 'line', 'guidance', 'plant', 'plant_vehicle', 'ros',
                   'vertical', 'plant_vertical'),
    'observer_node': ('vehicle', 'observer', 'line', 'guidance', 'ros', 'safety', 'vertical'),
    'mpc_node': ('vehicle', 'observer', 'mpc', 'line', 'guidance', 'ilos', 'excitation', 'ros',
                 'safety', 'vertical'),
}
"""The parameter groups each node uses, and declares: ``ros2 param list /mpc_node`` shows
the controller's. One params file still serves every node; a node keeps the values of the
other groups it was given only to check the rules that tie groups together."""


def node_parameters(node_name: str) -> list[str]:
    """Names of the parameters ``node_name`` declares (every one for a node not listed)."""
    groups = NODE_GROUPS.get(node_name)
    return [name for name in SPECS if groups is None or name.split('.')[0] in groups]


def flatten(config: Config) -> dict[str, Any]:
    """Dotted name to value for every parameter of ``config``."""
    values = {}
    for group, _ in _group_classes():
        sub = getattr(config, group)
        for f in dataclasses.fields(sub):
            value = getattr(sub, f.name)
            values[f'{group}.{f.name}'] = list(value) if isinstance(value, list) else value
    return values


def config_from_flat(values: dict[str, Any], *, source: str = '') -> Config:
    """Build a validated Config from dotted names; missing names take their defaults.

    Raises
    ------
    ConfigError
        for an unknown name, a wrong type, a value out of range or a broken cross-rule.
    """
    prefix = f'{source}: ' if source else ''
    grouped: dict[str, dict[str, Any]] = {group: {} for group, _ in _group_classes()}
    for name, value in values.items():
        spec = SPECS.get(name)
        if spec is None:
            near = difflib.get_close_matches(str(name), SPECS, n=1, cutoff=0.75)
            hint = f'did you mean {near[0]!r}? ' if near else ''
            raise ConfigError(f'{prefix}unknown parameter {shown(name)}; {hint}known groups: '
                              f'{", ".join(grouped)}')
        try:
            grouped[name.split('.')[0]][name.split('.', 1)[1]] = spec.check(value)
        except ConfigError as err:
            raise ConfigError(f'{prefix}{err}') from None
    try:
        return Config(**{group: cls(**grouped[group]) for group, cls in _group_classes()})
    except ConfigError as err:
        raise ConfigError(f'{prefix}{err}') from None
