# A lawnmower survey of seven legs in a slowly varying current (docs/routes.md).
# Four 500 m survey lines 150 m apart, joined by three 150 m cross legs; the vehicle starts
# 20 m left of the first line, heading along it. The current wanders around 0.15 m/s towards
# the north-east (first-order Gauss-Markov, 0.05 m/s standard deviation per axis, 120 s
# correlation time); the odometry carries noise of 0.2 m in position, 0.5 deg in yaw,
# 0.01 m/s in sway and 0.2 deg/s in yaw rate. No external sway force: a turn needs the
# rudder's whole authority (a 90 deg turn takes about 30 s at N_max, a 47 m radius).
# Np = 30 (75 m of route ahead) lets the next leg enter the horizon a turning radius before
# the corner; the leg switches 50 m before its end (about one turning radius), by progress.
# Only what differs from the embedded (paper) defaults is given here.
# Floats carry a decimal point: rclpy refuses an integer for a double parameter.
/**:
  ros__parameters:
    guidance:
      controller: mpc
      waypoints: [0.0, 0.0, 500.0, 0.0, 500.0, 150.0, 0.0, 150.0, 0.0, 300.0, 500.0, 300.0,
                  500.0, 450.0, 0.0, 450.0]
      acceptance_radius: 50.0
      switch: progress
    mpc:
      Np: 30
      Nc: 10
    plant:
      initial_pose: [-20.0, 20.0, 0.0]
      initial_twist: [0.0, 0.0]
      current: [0.1, 0.1]
      current_model: gauss_markov
      current_amplitude: [0.05, 0.05]
      current_tau: 120.0
      sway_force: 0.0
      noise_std: [0.2, 0.2, 0.0087, 0.01, 0.0035]
      seed: 7
    sim:
      duration: 1000.0
