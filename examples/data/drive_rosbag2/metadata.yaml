rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    coopsteer: '{"version": "0.1.0", "seed": 2015, "scenario": "A", "condition": "gain_tuned",
      "participant": "P01", "participant_params": {"id": "P01", "preview_s": 1.0538563404129484,
      "delay_s": 0.15825412040326894, "steer_gain": 0.71778162260467, "ff_gain": 1.0035195835471173,
      "integral_s": 13.220298222243471, "wander_m": 0.4248886807748813, "tolerance_m":
      0.42078979882429396, "wander_tau_s": 4.724076786538533, "activation_s": 0.1115295558596698,
      "k_arm_nm_per_rad": 4.1150929772668645, "lc_stiffening": 8.251202782896407,
      "sat_comp": 1.0659726861844412, "motor_noise_nm": 0.023004727359587973, "motor_noise_tau_s":
      0.15, "arm_inertia_kgm2": 0.06223450041916911, "arm_damping_nms_per_rad": 0.494552273878802,
      "lc_duration_s": 4.130093481987382, "start_gap_m": 55.47630693810843, "start_ttc_s":
      7.652514256161435, "return_gap_m": 18.91244745020967, "ahead_clear_m": 66.74405051829734},
      "settings": {"vehicle": {"speed_kph": 60.0, "mass_kg": 1800.0, "yaw_inertia_kgm2":
      3800.0, "lf_m": 1.4, "lr_m": 1.65, "cf_n_per_rad": 120000.0, "cr_n_per_rad":
      150000.0, "steering_ratio": 14.0, "trail_m": 0.04, "feel_factor": 0.35, "viscosity_nms_per_rad":
      0.3, "tyre": "linear", "friction_coefficient": 0.9}, "steering": {"wheel_inertia_kgm2":
      0.05, "wheel_damping_nms_per_rad": 0.3}, "road": {"lane_width_m": 3.0, "n_lanes":
      2, "traffic_side": "left"}, "estimator": {"window_s": 0.5, "gamma1_sq": 0.2,
      "gamma2_sq": 0.1, "tau_c_noise_nm": 0.0, "ydot_noise_mps": 0.0}, "assist": {"condition":
      "gain_tuned", "k0_nm_per_m": 0.5, "lag_s": 0.15, "preview_time_s": 1.3, "max_torque_nm":
      3.0, "gain_tuned": {"a": 10.0, "b": 0.4, "gain_form": "smooth", "delta_sq":
      0.3}, "tlc": {"threshold_s": 1.5}, "fdca": {"k_y": 0.15, "k_psi": 2.5, "sohf":
      1.0, "lohs": 1.0, "loha_nm_per_rad": 1.0, "lane_change": "follow", "follow_torque_nm":
      1.0, "follow_hold_s": 0.3}, "loha_tlc": {"variant": "symmetric", "loha_min_nm_per_rad":
      0.5, "loha_max_nm_per_rad": 3.0, "tlc_low_s": 0.5, "tlc_high_s": 3.0}, "bandwidth":
      {"variant": "band", "band_m": 0.5, "release_m": 0.2}, "override": {"pressed_nm":
      1.5, "pressed_s": 0.1, "release_nm": 0.5, "reengage_s": 1.0, "driver_allowance_nm":
      0.5, "driver_factor": 1.0, "rate_up_nm_per_s": 5.0, "rate_down_nm_per_s": 10.0,
      "max_lateral_accel_mps2": 3.0}, "user": {}}, "sim": {"dt_s": 0.001, "log_every":
      10, "driver_rate_hz": 100.0, "traffic_rate_hz": 20.0}, "driver": {"preview_s":
      {"mean": 1.2, "sd": 0.1, "low": 0.8, "high": 2.0}, "delay_s": {"mean": 0.2,
      "sd": 0.04, "low": 0.1, "high": 0.35}, "steer_gain": {"mean": 0.6, "sd": 0.1,
      "low": 0.2, "high": 1.2}, "ff_gain": {"mean": 1.0, "sd": 0.05, "low": 0.0, "high":
      1.5}, "integral_s": {"mean": 15.0, "sd": 3.0, "low": 3.0, "high": 60.0}, "wander_m":
      {"mean": 0.25, "sd": 0.08, "low": 0.0, "high": 0.8}, "tolerance_m": {"mean":
      0.3, "sd": 0.1, "low": 0.0, "high": 1.0}, "wander_tau_s": {"mean": 4.0, "sd":
      1.0, "low": 1.0, "high": 10.0}, "activation_s": {"mean": 0.1, "sd": 0.02, "low":
      0.05, "high": 0.2}, "k_arm_nm_per_rad": {"mean": 4.0, "sd": 1.0, "low": 1.0,
      "high": 15.0}, "lc_stiffening": {"mean": 8.0, "sd": 2.0, "low": 1.0, "high":
      20.0}, "sat_comp": {"mean": 0.9, "sd": 0.1, "low": 0.3, "high": 1.3}, "motor_noise_nm":
      {"mean": 0.2, "sd": 0.1, "low": 0.0, "high": 0.6}, "motor_noise_tau_s": {"mean":
      0.15, "sd": 0.0, "low": 0.15, "high": 0.15}, "arm_inertia_kgm2": {"mean": 0.06,
      "sd": 0.01, "low": 0.01, "high": 0.2}, "arm_damping_nms_per_rad": {"mean": 0.5,
      "sd": 0.1, "low": 0.05, "high": 2.0}, "lc_duration_s": {"mean": 4.0, "sd": 0.5,
      "low": 3.0, "high": 7.0}, "start_gap_m": {"mean": 45.0, "sd": 8.0, "low": 20.0,
      "high": 75.0}, "start_ttc_s": {"mean": 7.0, "sd": 1.0, "low": 3.0, "high": 15.0},
      "return_gap_m": {"mean": 20.0, "sd": 5.0, "low": 8.0, "high": 40.0}, "ahead_clear_m":
      {"mean": 60.0, "sd": 5.0, "low": 30.0, "high": 80.0}, "copula": "gaussian",
      "correlation": {"delay_s": {"activation_s": 0.3}, "steer_gain": {"k_arm_nm_per_rad":
      0.3, "lc_stiffening": 0.2, "lc_duration_s": -0.4}, "wander_m": {"tolerance_m":
      0.4}, "k_arm_nm_per_rad": {"lc_stiffening": 0.3, "lc_duration_s": -0.3}, "lc_stiffening":
      {"lc_duration_s": -0.3}, "start_gap_m": {"start_ttc_s": 0.5}, "return_gap_m":
      {"ahead_clear_m": 0.3}}}}, "scenario_def": {"name": "A", "description": "three
      OVs at 50 km/h, 130 m apart; one OV per overtaking, three overtakings", "visibility_m":
      80.0, "settle_s": 10.0, "max_duration_s": 400.0, "passed_margin_m": 10.0, "host_length_m":
      4.8, "vehicle_width_m": 1.8, "vehicle": [{"id": "OV1", "x_m": 110.0, "speed_kph":
      50.0, "lane": 0, "length_m": 4.8, "beside_host": null, "min_gap_m": 12.0}, {"id":
      "OV2", "x_m": 240.0, "speed_kph": 50.0, "lane": 0, "length_m": 4.8, "beside_host":
      null, "min_gap_m": 12.0}, {"id": "OV3", "x_m": 370.0, "speed_kph": 50.0, "lane":
      0, "length_m": 4.8, "beside_host": null, "min_gap_m": 12.0}]}, "completed":
      true, "duration_s": 154.35, "collisions": 0, "lane_changes": 6, "steps": 154350,
      "example": "first 60 s at 25 Hz"}'
  duration:
    nanoseconds: 60000000000
  files:
  - duration:
      nanoseconds: 60000000000
    message_count: 3002
    path: drive_rosbag2.db3
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 3002
  relative_file_paths:
  - drive_rosbag2.db3
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: sqlite3
  topics_with_message_count:
  - message_count: 1501
    topic_metadata:
      name: /coopsteer/steering_wheel
      offered_qos_profiles: []
      serialization_format: cdr
      type: coopsteer_msgs/msg/VehicleSteeringWheel
      type_description_hash: 
        RIHS01_d5d6287a679403f5dadd2aa343df7386ef864eb9c7782177bcd2415e5a6083c3
  - message_count: 1501
    topic_metadata:
      name: /coopsteer/status
      offered_qos_profiles: []
      serialization_format: cdr
      type: coopsteer_msgs/msg/CooperativeStatus
      type_description_hash: 
        RIHS01_42ed1849ff55aee024161b3cd5e1a10c6b901e68738480832b1338fd672177f3
  version: 9
