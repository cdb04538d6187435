# Parameters of the plant node: ros2 run rocker_bogie_sim plant --ros-args --params-file config/plant.yaml
plant:
  ros__parameters:
    model: "planar"               # planar | spatial (six wheels, corner steering; CAN ids in rover3d.yaml's can:)
    rover_config: ""              # '' = the installed config/rover.yaml (spatial: config/rover3d.yaml)
    backend: "sim"                # sim (bond-graph plant) | vesc | odrive | an entry point of rocker_bogie_sim.backends
    publish_rate_hz: 100.0
    command_timeout_s: 0.5
    voltage_limit: 12.0
    publish_link_tf: true         # false when robot_state_publisher publishes the links (launch/rover.launch.py)
    # sim backend only
    terrain: "flat"
    x_rear_m: 0.0
    physics_rate_hz: 1000.0
    real_time_factor: 1.0
    # sim backend only: the simulated imu (noise standard deviations and biases)
    imu_pitch_noise_rad: 0.0
    imu_rate_noise_rad_s: 0.0
    imu_accel_noise_m_s2: 0.0
    imu_pitch_bias_rad: 0.0
    imu_rate_bias_rad_s: 0.0
    imu_accel_bias_m_s2: 0.0
    imu_orientation_noise_rad: 0.0   # model spatial: per body axis
    imu_orientation_bias_rad: 0.0
    realtime_priority: 0            # 1 ... 99: the loop thread on SCHED_FIFO, the executor one below (where permitted)
    switch_interval_ms: 5.0         # the interpreter's thread switch interval (CPython's default)
    # hardware backends only: the motor controllers on the CAN bus
    can:
      interface: "socketcan"      # python-can interface (socketcan, virtual, udp_multicast, ...)
      channel: "can0"
      bitrate: 500000
      ids: [1, 2, 3]              # controller ids of the front, middle and rear wheels
      feedback_timeout_s: 0.2     # fault when a wheel's feedback is older than this
      angle_sensor_id: -1         # CAN id of the rocker/bogie angle sensor; -1 = none
      send_rate_hz: 100.0
