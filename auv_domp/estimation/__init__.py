"""Estimation: the high-gain disturbance observer and its stability analysis, the odometry
gate that refuses implausible samples, and the surge-speed filter (names load on first use)."""

from auv_domp._lazy import lazy_exports

_NAMES = {
    'DisturbanceObserver': 'observer', 'check_discrete_stability': 'observer',
    'discrete_stability_problem': 'stability', 'gains': 'stability',
    'OdometryGate': 'gate', 'GateLimits': 'gate', 'OdometryLimits': 'gate',
    'check_odometry': 'gate', 'fin_position': 'gate', 'RUDDER_JOINT': 'gate',
    'SurgeSpeed': 'speed_filter',
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = lazy_exports(__name__, _NAMES)
