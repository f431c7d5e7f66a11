# A practical setting for a vehicle: control at 5 Hz with a 10 s horizon (Np = Nc = 50 at
# Ts = 0.2 s), offset-free tracking, observer at 20 Hz. Same vehicle and scenario as the paper.
# Q = diag(1, 10, 1, 1) with R = 25 / N_max^2 = 0.25 (the rule of `auv-domp identify`: a
# full-scale torque costs what 5 m of cross-track error does). With the navigation noise of
# config/survey.yaml, over the last 100 s of 500: R = 0.01 hammers the fin (torque std 1.66 N m,
# 44 % of the time saturated, e rms 0.090 m, settles in 198 s), R = 0.25 does not (0.63 N m,
# 3 %, e rms 0.032 m, settles in 255 s), R = 1 is sluggish (0.43 N m, e rms 0.41 m, 437 s).
# Without noise it settles in 251 s, against 330 s with the paper's weights. Nc = Np keeps a
# free input over the whole horizon; with the default condensed solver this cost 0.67 ms
# median, 1.2 ms p99 per step at R = 0.01 (`auv-domp bench`); Nc = 10 is about three times
# cheaper.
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
      delta_max: 0.2617993877991494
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
      Ts: 0.2
      Np: 50
      Nc: 50
      Q: [1.0, 10.0, 1.0, 1.0]
      R: 0.25
      terminal: none
      substeps: 1
      offset_free: true
      solver: condensed
      max_iter: 50
      time_budget: 0.0
    line:
      start: [0.0, 0.0]
      end: [1000.0, 0.0]
    plant:
      initial_pose: [0.0, 10.0, 0.5235987755982988]
      initial_twist: [0.0, 0.0]
      current: [0.0, 0.1]
      sway_force: 26.4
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
