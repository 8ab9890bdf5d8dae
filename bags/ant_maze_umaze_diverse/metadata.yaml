rosbag2_bagfile_information:
  compression_format: zstd
  compression_mode: file
  custom_data:
    sas_ros: '{"action_dim": 8, "dt": 0.05, "env_id": "AntMaze_UMaze-v5", "episodes":
      [{"goal_cell": [3, 1], "start_cell": [3, 2], "steps": 700, "success": false},
      {"goal_cell": [1, 2], "start_cell": [1, 3], "steps": 285, "success": true},
      {"goal_cell": [1, 1], "start_cell": [3, 3], "steps": 604, "success": true},
      {"goal_cell": [3, 3], "start_cell": [3, 1], "steps": 397, "success": true},
      {"goal_cell": [3, 1], "start_cell": [2, 3], "steps": 506, "success": true},
      {"goal_cell": [3, 3], "start_cell": [3, 1], "steps": 255, "success": true},
      {"goal_cell": [2, 3], "start_cell": [3, 3], "steps": 124, "success": true},
      {"goal_cell": [3, 1], "start_cell": [3, 3], "steps": 272, "success": true},
      {"goal_cell": [3, 3], "start_cell": [1, 3], "steps": 382, "success": true},
      {"goal_cell": [3, 2], "start_cell": [1, 1], "steps": 686, "success": true},
      {"goal_cell": [3, 2], "start_cell": [1, 2], "steps": 604, "success": true},
      {"goal_cell": [1, 1], "start_cell": [3, 2], "steps": 700, "success": false}],
      "expert": {"ankle_lift": 0.2, "ankle_offset": 0.6, "frequency_hz": 2.0, "hip_amplitude":
      0.3, "kd": 0.3, "kp": 4.0, "noise": 0.1, "steer_gain": 1.0, "switch_radius":
      0.3, "turn_amplitude": 0.45, "turn_threshold": 0.5, "type": "ant_gait"}, "layout":
      "sas_ros/v1", "mode": "diverse", "obs_dim": 109, "seed": 0, "task": {"env_id":
      "AntMaze_UMaze-v5", "goal_cell": null, "include_cfrc_ext_in_observation": true,
      "max_episode_steps": 700, "start_cell": null}}'
  duration:
    nanoseconds: 275750000000
  files:
  - duration:
      nanoseconds: 275750000000
    message_count: 22108
    path: ant_maze_umaze_diverse.mcap.zstd
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 22108
  relative_file_paths:
  - ant_maze_umaze_diverse.mcap.zstd
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 5527
    topic_metadata:
      name: /task/state
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  - message_count: 5515
    topic_metadata:
      name: /command
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  - message_count: 5527
    topic_metadata:
      name: /joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 12
    topic_metadata:
      name: /task/goal
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PointStamped
      type_description_hash: 
        RIHS01_4c0296af86e01e562e9e0405d138a01537247580076c58ea38d7923ac1045897
  - message_count: 5527
    topic_metadata:
      name: /clock
      offered_qos_profiles: []
      serialization_format: cdr
      type: rosgraph_msgs/msg/Clock
      type_description_hash: 
        RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
  version: 9
