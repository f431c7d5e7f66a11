# Recording identification data (docs/vehicle.md), here in simulation: the plant is a
# vehicle the controller does not know (plant.own_vehicle: its coefficients are the
# plant_vehicle group, REMUS-100-like: yaw inertia 7.5 kg m^2, yaw damping 7.5 kg m^2/s,
# quadratic yaw damping, rudder gain 0.68, a 0.1 s fin lag, no Munk moment, 2 m/s) and takes
# the fin angle (plant.input: fin). The controller's vehicle group is the paper's REMUS: the
# prior that `auv-domp identify` keeps for what motion data cannot tell (m22, and with a fin
# command m33). The controller is a multi-level PRBS rudder (guidance.controller: prbs),
# deciding every mpc.Ts = 0.2 s, inside a 20 m corridor about the line, in a 0.2 m/s current.
#
#   auv-domp run --params config/identification.yaml --duration 300 --speed 20 --bag bags/id
#   auv-domp identify bags/id --out out/identified.yaml --plot out/identification.png
#
# On a vehicle: take your own params file, set guidance.controller: prbs (or zigzag), the
# excitation group, and record odom, rudder_angle and rudder_torque while mpc_node runs.
/**:
  ros__parameters:
    vehicle:
      u: 2.0
    guidance:
      controller: prbs
    excitation:
      amplitude: 0.25
      heading_switch: 0.35
      corridor: 20.0
      prbs_period: 2.0
      seed: 0
    mpc:
      Ts: 0.2
    line:
      start: [0.0, 0.0]
      end: [5000.0, 0.0]
    plant:
      initial_pose: [0.0, 0.0, 0.0]
      initial_twist: [0.0, 0.0]
      current: [0.0, 0.2]
      sway_force: 0.0
      own_vehicle: true
      input: fin
    plant_vehicle:
      coefficients: direct
      sway_mass: 58.0
      yaw_inertia: 7.5
      sway_damping: 120.0
      yaw_damping: 7.5
      sway_coupling: 31.0
      munk: 0.0
      yaw_damping_quadratic: 15.0
      u: 2.0
      delta_max: 0.2617993877991494
      rudder_gain: 0.68
      fin_time_constant: 0.1
    sim:
      duration: 300.0
