rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 263100000000
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 40070
  topics_with_message_count:
  - topic_metadata:
      name: /odom
      type: nav_msgs/msg/Odometry
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
    message_count: 6288
  - topic_metadata:
      name: /truth/disturbance/current
      type: geometry_msgs/msg/TwistStamped
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
    message_count: 6288
  - topic_metadata:
      name: /truth/disturbance/wrench
      type: geometry_msgs/msg/WrenchStamped
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
    message_count: 6288
  - topic_metadata:
      name: /rudder_torque
      type: geometry_msgs/msg/WrenchStamped
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
    message_count: 6284
  - topic_metadata:
      name: /mpc/predicted_path
      type: nav_msgs/msg/Path
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_1957a5bb3cee5da65c4e52e52b65a93df227efce4c20f8458b36e73066ca334b
    message_count: 264
  - topic_metadata:
      name: /disturbance/current
      type: geometry_msgs/msg/TwistStamped
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
    message_count: 7312
  - topic_metadata:
      name: /disturbance/wrench
      type: geometry_msgs/msg/WrenchStamped
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
    message_count: 7312
  - topic_metadata:
      name: /diagnostics
      type: diagnostic_msgs/msg/DiagnosticArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
    message_count: 34
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - paper_A_observer_0.mcap
  files:
  - path: paper_A_observer_0.mcap
    starting_time:
      nanoseconds_since_epoch: 0
    duration:
      nanoseconds: 263100000000
    message_count: 40070
  custom_data:
    auv_domp.run_duration: '250.0'
    auv_domp.params: "/**:\n  ros__parameters:\n    vehicle:\n      m: 30.5\n    \
      \  X_udot: -0.93\n      Y_vdot: -35.5\n      Z_wdot: -35.5\n      m33_override:\
      \ 0.0\n      Y_v: -262.0\n      N_r: -188.0\n      u: 2.5\n      delta_max:\
      \ 0.2617993877991494\n      rudder_gain: 6.15\n    observer:\n      enabled:\
      \ true\n      a1:\n      - 3.0\n      - 3.0\n      - 3.0\n      - 3.0\n    \
      \  a2:\n      - 2.0\n      - 2.0\n      - 2.0\n      - 2.0\n      eps:\n   \
      \   - 1.0\n      - 1.0\n      - 1.0\n      - 1.0\n      rate: 20.0\n      method:\
      \ exact\n      substeps: 1\n    mpc:\n      model: nonlinear\n      Ts: 1.0\n\
      \      Np: 10\n      Nc: 10\n      Q:\n      - 1.0\n      - 100.0\n      - 0.0\n\
      \      - 10.0\n      R: 1.0\n      terminal: none\n      substeps: 4\n     \
      \ offset_free: true\n      solver: condensed\n      max_iter: 50\n      time_budget:\
      \ 0.0\n    line:\n      start:\n      - 0.0\n      - 0.0\n      end:\n     \
      \ - 1000.0\n      - 0.0\n    guidance:\n      controller: mpc\n      acceptance_radius:\
      \ 10.0\n      predict_corners: true\n      switch: progress\n    ilos:\n   \
      \   lookahead: 20.0\n      kappa: 0.3\n      Kp: 20.0\n      Kd: 60.0\n    plant:\n\
      \      initial_pose:\n      - 0.0\n      - 10.0\n      - 0.5235987755982988\n\
      \      initial_twist:\n      - 0.0\n      - 0.0\n      current:\n      - 0.0\n\
      \      - 0.1\n      sway_force: 26.4\n      yaw_moment: 0.0\n      yaw_rate_disturbance:\
      \ 0.0\n      dt: 0.01\n      current_model: constant\n      current_amplitude:\n\
      \      - 0.0\n      - 0.0\n      current_period: 300.0\n      current_tau: 120.0\n\
      \      current_wavelength: 400.0\n      noise_std:\n      - 0.0\n      - 0.0\n\
      \      - 0.0\n      - 0.0\n      - 0.0\n      seed: 0\n    sim:\n      duration:\
      \ 250.0\n    ros:\n      world_frame: odom\n      body_frame: base_link\n  \
      \    path_frame: path\n      speed: 20.0\n      publish_clock: true\n      start_paused:\
      \ true\n      command_wait: 4\n      diagnostics_period: 1.0\n    safety:\n\
      \      odom_timeout: 1.0\n      stale_command: zero\n      estimate_timeout:\
      \ 1.0\n      estimate_fallback: nominal\n      feasibility_delay: 5.0\n    \
      \  w_bound:\n      - 2.0\n      - 0.5\n      - 5.0\n      - 2.0\n"
  ros_distro: jazzy
