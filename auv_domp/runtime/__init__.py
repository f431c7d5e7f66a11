"""How the processes run, without ROS: DDS kept on this machine (environment and Fast DDS
profile), one BLAS thread, real-time scheduling, and throttled log lines."""

from auv_domp.runtime.blas import single_threaded_blas
from auv_domp.runtime.dds import FASTDDS_PROFILE, isolated_dds_environment, pick_domain_id
from auv_domp.runtime.scheduling import fifo_refused, normal_scheduling, raise_priority
from auv_domp.runtime.throttle import ThrottledLogger

__all__ = ['FASTDDS_PROFILE', 'fifo_refused', 'isolated_dds_environment', 'normal_scheduling',
           'pick_domain_id', 'raise_priority', 'single_threaded_blas', 'ThrottledLogger']
