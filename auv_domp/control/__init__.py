"""Control: the NMPC and its solvers (condensed SQP, the compiled native step, one compile
cache), guidance along routes, the ILOS baseline, excitations and the controller's health
(names load on first use)."""

from auv_domp._lazy import lazy_exports

_NAMES = {
    'Mpc': 'mpc', 'MpcStep': 'mpc',
    'CondensedSolver': 'condensed', 'RateLimit': 'condensed',
    'NativeStep': 'native', 'NativeUnavailable': 'native',
    'compile_function': 'codegen', 'build_library': 'codegen', 'Buffered': 'codegen',
    'Guidance': 'guidance', 'Feasibility': 'guidance', 'feasibility': 'guidance',
    'controller_label': 'guidance',
    'Ilos': 'ilos', 'Excitation': 'excitation',
    'controller_health': 'health', 'controller_status': 'health',
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = lazy_exports(__name__, _NAMES)
