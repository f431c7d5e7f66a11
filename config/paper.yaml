# The paper scenario (spec 'Experiments to reproduce'): REMUS at u = 2.5 m/s, line along the
# world x axis, start at e = 10 m, psi = pi/6, current 0.1 m/s across the line and a sway force
# of 0.4 * m22 N (w = [0.1, 0, 0.4, 0]). Np = Nc = 10 as in the paper.
#
# Choices the paper leaves open:
# - Ts = 1.0 s with 4 RK4 sub-steps: a 10 s horizon with Np = 10, sub-steps of 0.25 s resolve
#   the yaw (m33/d33 = 0.35 s) and sway (m22/d22 = 0.25 s) time constants.
# - Q = diag(1, 100, 0, 10), R = 1: without the observer these weights leave the parallel
#   offset of about 21 m that the paper's figure shows (19 m); Q = diag(1, 10, 1, 1),
#   R = 0.01 would leave 2 m and not look like the paper.
# - offset_free: true, so that with the observer the vehicle ends on the line ("precisely")
#   whatever the weights; without the observer the target is zero and the offset stays.
# - Observer a1 = 3, a2 = 2, eps = 1 s: error poles at -1/eps and -2/eps (1 s and 0.5 s),
#   fast against the 10 s horizon, slow enough not to amplify navigation noise; 20 Hz exact
#   (zero-order-hold) discretisation.
# Floats carry a decimal point: rclpy refuses an integer for a double parameter.
/**:
  ros__parameters:
    vehicle:
      m: 30.5
      X_udot: -0.93
      Y_vdot: -35.5
      Z_wdot: -35.5
      m33_override: 0.0
      Y_v: -262.0
      N_r: -188.0
      u: 2.5
      delta_max: 0.2617993877991494   # 15 deg
      rudder_gain: 6.15
    observer:
      enabled: true
      a1: [3.0, 3.0, 3.0, 3.0]
      a2: [2.0, 2.0, 2.0, 2.0]
      eps: [1.0, 1.0, 1.0, 1.0]
      rate: 20.0
      method: exact
      substeps: 1
    mpc:
      model: nonlinear
      Ts: 1.0
      Np: 10
      Nc: 10
      Q: [1.0, 100.0, 0.0, 10.0]
      R: 1.0
      terminal: none
      substeps: 4
      offset_free: true
      solver: condensed
      max_iter: 50
      time_budget: 0.0
    line:
      start: [0.0, 0.0]
      end: [1000.0, 0.0]
    plant:
      initial_pose: [0.0, 10.0, 0.5235987755982988]   # x, y, yaw = pi/6
      initial_twist: [0.0, 0.0]
      current: [0.0, 0.1]
      sway_force: 26.4            # 0.4 * m22 = 0.4 * 66 kg
      yaw_moment: 0.0
      yaw_rate_disturbance: 0.0
      dt: 0.01
    sim:
      duration: 500.0
    safety:
      odom_timeout: 1.0
      stale_command: zero
      estimate_timeout: 1.0
      estimate_fallback: nominal
      w_bound: [2.0, 0.5, 5.0, 2.0]
