rosbag2_bagfile_information:
  compression_format: zstd
  compression_mode: file
  custom_data:
    sas_ros: '{"action_dim": 2, "dt": 0.01, "env_id": "PointMaze_Medium-v3", "episodes":
      [{"goal_cell": [4, 6], "start_cell": [6, 1], "steps": 166, "success": true},
      {"goal_cell": [2, 4], "start_cell": [2, 6], "steps": 40, "success": true}, {"goal_cell":
      [1, 2], "start_cell": [1, 1], "steps": 19, "success": true}, {"goal_cell": [4,
      6], "start_cell": [5, 6], "steps": 20, "success": true}, {"goal_cell": [4, 5],
      "start_cell": [4, 1], "steps": 145, "success": true}, {"goal_cell": [4, 6],
      "start_cell": [5, 3], "steps": 83, "success": true}, {"goal_cell": [4, 2], "start_cell":
      [6, 5], "steps": 201, "success": true}, {"goal_cell": [5, 6], "start_cell":
      [5, 1], "steps": 205, "success": true}, {"goal_cell": [6, 2], "start_cell":
      [3, 2], "steps": 108, "success": true}, {"goal_cell": [5, 4], "start_cell":
      [1, 1], "steps": 153, "success": true}, {"goal_cell": [6, 1], "start_cell":
      [2, 1], "steps": 135, "success": true}, {"goal_cell": [1, 1], "start_cell":
      [6, 1], "steps": 155, "success": true}, {"goal_cell": [1, 5], "start_cell":
      [2, 5], "steps": 27, "success": true}, {"goal_cell": [3, 3], "start_cell": [6,
      6], "steps": 135, "success": true}, {"goal_cell": [1, 1], "start_cell": [1,
      6], "steps": 200, "success": true}, {"goal_cell": [4, 2], "start_cell": [4,
      6], "steps": 133, "success": true}, {"goal_cell": [4, 6], "start_cell": [2,
      4], "steps": 88, "success": true}, {"goal_cell": [3, 4], "start_cell": [3, 2],
      "steps": 39, "success": true}, {"goal_cell": [5, 6], "start_cell": [6, 6], "steps":
      27, "success": true}, {"goal_cell": [6, 5], "start_cell": [5, 1], "steps": 253,
      "success": true}, {"goal_cell": [5, 1], "start_cell": [6, 1], "steps": 19, "success":
      true}, {"goal_cell": [3, 2], "start_cell": [6, 2], "steps": 120, "success":
      true}, {"goal_cell": [5, 3], "start_cell": [4, 4], "steps": 53, "success": true},
      {"goal_cell": [4, 2], "start_cell": [3, 2], "steps": 23, "success": true}, {"goal_cell":
      [4, 1], "start_cell": [3, 3], "steps": 77, "success": true}, {"goal_cell": [1,
      2], "start_cell": [6, 2], "steps": 155, "success": true}, {"goal_cell": [3,
      2], "start_cell": [4, 2], "steps": 17, "success": true}, {"goal_cell": [4, 4],
      "start_cell": [2, 4], "steps": 35, "success": true}, {"goal_cell": [4, 5], "start_cell":
      [5, 1], "steps": 167, "success": true}, {"goal_cell": [2, 6], "start_cell":
      [5, 4], "steps": 113, "success": true}, {"goal_cell": [2, 6], "start_cell":
      [6, 3], "steps": 152, "success": true}, {"goal_cell": [5, 3], "start_cell":
      [2, 2], "steps": 134, "success": true}, {"goal_cell": [1, 2], "start_cell":
      [1, 5], "steps": 156, "success": true}, {"goal_cell": [3, 3], "start_cell":
      [5, 6], "steps": 112, "success": true}, {"goal_cell": [2, 4], "start_cell":
      [2, 5], "steps": 23, "success": true}, {"goal_cell": [6, 1], "start_cell": [1,
      5], "steps": 195, "success": true}, {"goal_cell": [2, 6], "start_cell": [4,
      6], "steps": 124, "success": true}, {"goal_cell": [1, 6], "start_cell": [6,
      2], "steps": 212, "success": true}, {"goal_cell": [5, 6], "start_cell": [6,
      2], "steps": 166, "success": true}, {"goal_cell": [2, 2], "start_cell": [5,
      4], "steps": 112, "success": true}, {"goal_cell": [3, 3], "start_cell": [4,
      4], "steps": 42, "success": true}, {"goal_cell": [2, 1], "start_cell": [6, 5],
      "steps": 227, "success": true}, {"goal_cell": [6, 6], "start_cell": [4, 5],
      "steps": 65, "success": true}, {"goal_cell": [6, 3], "start_cell": [2, 5], "steps":
      141, "success": true}, {"goal_cell": [2, 2], "start_cell": [6, 2], "steps":
      143, "success": true}, {"goal_cell": [6, 3], "start_cell": [1, 2], "steps":
      179, "success": true}, {"goal_cell": [1, 5], "start_cell": [4, 5], "steps":
      111, "success": true}, {"goal_cell": [5, 4], "start_cell": [4, 5], "steps":
      42, "success": true}, {"goal_cell": [3, 3], "start_cell": [3, 4], "steps": 26,
      "success": true}, {"goal_cell": [6, 3], "start_cell": [2, 2], "steps": 151,
      "success": true}, {"goal_cell": [3, 4], "start_cell": [1, 2], "steps": 81, "success":
      true}, {"goal_cell": [3, 2], "start_cell": [4, 5], "steps": 92, "success": true},
      {"goal_cell": [4, 5], "start_cell": [6, 5], "steps": 93, "success": true}, {"goal_cell":
      [6, 1], "start_cell": [3, 4], "steps": 139, "success": true}, {"goal_cell":
      [3, 3], "start_cell": [4, 1], "steps": 70, "success": true}, {"goal_cell": [2,
      2], "start_cell": [4, 2], "steps": 42, "success": true}, {"goal_cell": [1, 2],
      "start_cell": [3, 3], "steps": 66, "success": true}, {"goal_cell": [5, 4], "start_cell":
      [5, 3], "steps": 21, "success": true}, {"goal_cell": [6, 3], "start_cell": [6,
      5], "steps": 184, "success": true}, {"goal_cell": [1, 6], "start_cell": [1,
      5], "steps": 19, "success": true}, {"goal_cell": [6, 6], "start_cell": [6, 5],
      "steps": 14, "success": true}, {"goal_cell": [6, 5], "start_cell": [6, 2], "steps":
      201, "success": true}, {"goal_cell": [1, 5], "start_cell": [6, 2], "steps":
      187, "success": true}, {"goal_cell": [6, 1], "start_cell": [6, 5], "steps":
      223, "success": true}, {"goal_cell": [1, 6], "start_cell": [3, 2], "steps":
      142, "success": true}, {"goal_cell": [3, 2], "start_cell": [6, 5], "steps":
      172, "success": true}, {"goal_cell": [3, 2], "start_cell": [6, 1], "steps":
      93, "success": true}, {"goal_cell": [3, 4], "start_cell": [2, 6], "steps": 72,
      "success": true}, {"goal_cell": [6, 2], "start_cell": [5, 6], "steps": 160,
      "success": true}, {"goal_cell": [6, 3], "start_cell": [6, 6], "steps": 156,
      "success": true}, {"goal_cell": [4, 4], "start_cell": [3, 3], "steps": 39, "success":
      true}, {"goal_cell": [1, 6], "start_cell": [3, 4], "steps": 94, "success": true},
      {"goal_cell": [1, 2], "start_cell": [5, 1], "steps": 110, "success": true},
      {"goal_cell": [2, 1], "start_cell": [5, 3], "steps": 160, "success": true},
      {"goal_cell": [1, 1], "start_cell": [4, 1], "steps": 111, "success": true},
      {"goal_cell": [5, 1], "start_cell": [2, 6], "steps": 180, "success": true},
      {"goal_cell": [1, 5], "start_cell": [5, 4], "steps": 111, "success": true},
      {"goal_cell": [6, 3], "start_cell": [4, 1], "steps": 89, "success": true}, {"goal_cell":
      [2, 4], "start_cell": [1, 2], "steps": 105, "success": true}, {"goal_cell":
      [6, 1], "start_cell": [4, 6], "steps": 155, "success": true}, {"goal_cell":
      [4, 6], "start_cell": [2, 6], "steps": 133, "success": true}, {"goal_cell":
      [6, 2], "start_cell": [3, 3], "steps": 140, "success": true}, {"goal_cell":
      [4, 4], "start_cell": [1, 6], "steps": 107, "success": true}, {"goal_cell":
      [2, 4], "start_cell": [2, 5], "steps": 18, "success": true}, {"goal_cell": [2,
      2], "start_cell": [6, 3], "steps": 157, "success": true}, {"goal_cell": [2,
      2], "start_cell": [1, 6], "steps": 160, "success": true}, {"goal_cell": [2,
      5], "start_cell": [5, 4], "steps": 87, "success": true}, {"goal_cell": [6, 2],
      "start_cell": [4, 4], "steps": 91, "success": true}, {"goal_cell": [5, 4], "start_cell":
      [6, 1], "steps": 94, "success": true}, {"goal_cell": [4, 4], "start_cell": [3,
      4], "steps": 14, "success": true}, {"goal_cell": [3, 4], "start_cell": [3, 3],
      "steps": 25, "success": true}, {"goal_cell": [6, 1], "start_cell": [5, 6], "steps":
      192, "success": true}, {"goal_cell": [6, 5], "start_cell": [5, 1], "steps":
      244, "success": true}, {"goal_cell": [1, 5], "start_cell": [3, 2], "steps":
      116, "success": true}, {"goal_cell": [2, 2], "start_cell": [4, 5], "steps":
      112, "success": true}, {"goal_cell": [6, 1], "start_cell": [6, 5], "steps":
      225, "success": true}, {"goal_cell": [5, 6], "start_cell": [3, 3], "steps":
      112, "success": true}, {"goal_cell": [6, 2], "start_cell": [6, 5], "steps":
      201, "success": true}, {"goal_cell": [6, 1], "start_cell": [4, 4], "steps":
      108, "success": true}, {"goal_cell": [6, 2], "start_cell": [3, 3], "steps":
      138, "success": true}, {"goal_cell": [1, 5], "start_cell": [1, 1], "steps":
      186, "success": true}, {"goal_cell": [3, 2], "start_cell": [1, 5], "steps":
      120, "success": true}, {"goal_cell": [4, 6], "start_cell": [2, 4], "steps":
      84, "success": true}, {"goal_cell": [6, 5], "start_cell": [2, 4], "steps": 150,
      "success": true}, {"goal_cell": [6, 5], "start_cell": [4, 5], "steps": 88, "success":
      true}, {"goal_cell": [1, 1], "start_cell": [1, 6], "steps": 200, "success":
      true}, {"goal_cell": [3, 3], "start_cell": [1, 2], "steps": 69, "success": true},
      {"goal_cell": [3, 2], "start_cell": [3, 4], "steps": 44, "success": true}, {"goal_cell":
      [2, 5], "start_cell": [4, 1], "steps": 138, "success": true}, {"goal_cell":
      [5, 3], "start_cell": [6, 5], "steps": 160, "success": true}, {"goal_cell":
      [2, 6], "start_cell": [1, 1], "steps": 188, "success": true}, {"goal_cell":
      [4, 2], "start_cell": [2, 4], "steps": 86, "success": true}, {"goal_cell": [4,
      5], "start_cell": [6, 2], "steps": 115, "success": true}, {"goal_cell": [4,
      1], "start_cell": [4, 6], "steps": 157, "success": true}, {"goal_cell": [6,
      6], "start_cell": [4, 4], "steps": 90, "success": true}, {"goal_cell": [2, 5],
      "start_cell": [1, 2], "steps": 140, "success": true}, {"goal_cell": [2, 4],
      "start_cell": [6, 2], "steps": 139, "success": true}, {"goal_cell": [2, 5],
      "start_cell": [5, 6], "steps": 138, "success": true}, {"goal_cell": [6, 5],
      "start_cell": [4, 2], "steps": 197, "success": true}, {"goal_cell": [6, 6],
      "start_cell": [6, 3], "steps": 162, "success": true}, {"goal_cell": [6, 2],
      "start_cell": [4, 5], "steps": 120, "success": true}, {"goal_cell": [2, 4],
      "start_cell": [4, 4], "steps": 44, "success": true}, {"goal_cell": [1, 5], "start_cell":
      [5, 1], "steps": 192, "success": true}, {"goal_cell": [5, 1], "start_cell":
      [6, 1], "steps": 24, "success": true}, {"goal_cell": [3, 3], "start_cell": [5,
      1], "steps": 91, "success": true}, {"goal_cell": [4, 5], "start_cell": [6, 2],
      "steps": 109, "success": true}, {"goal_cell": [4, 5], "start_cell": [5, 1],
      "steps": 161, "success": true}, {"goal_cell": [5, 6], "start_cell": [2, 1],
      "steps": 176, "success": true}, {"goal_cell": [5, 3], "start_cell": [4, 2],
      "steps": 123, "success": true}, {"goal_cell": [4, 2], "start_cell": [1, 5],
      "steps": 132, "success": true}, {"goal_cell": [1, 1], "start_cell": [4, 4],
      "steps": 141, "success": true}, {"goal_cell": [4, 4], "start_cell": [1, 1],
      "steps": 133, "success": true}, {"goal_cell": [6, 6], "start_cell": [5, 3],
      "steps": 130, "success": true}, {"goal_cell": [4, 4], "start_cell": [6, 6],
      "steps": 86, "success": true}, {"goal_cell": [5, 4], "start_cell": [2, 1], "steps":
      137, "success": true}, {"goal_cell": [4, 6], "start_cell": [4, 5], "steps":
      25, "success": true}, {"goal_cell": [4, 5], "start_cell": [4, 6], "steps": 17,
      "success": true}, {"goal_cell": [6, 2], "start_cell": [4, 5], "steps": 118,
      "success": true}, {"goal_cell": [1, 2], "start_cell": [1, 5], "steps": 152,
      "success": true}, {"goal_cell": [4, 4], "start_cell": [4, 1], "steps": 114,
      "success": true}, {"goal_cell": [2, 1], "start_cell": [2, 5], "steps": 135,
      "success": true}, {"goal_cell": [3, 2], "start_cell": [6, 5], "steps": 181,
      "success": true}, {"goal_cell": [5, 1], "start_cell": [5, 3], "steps": 86, "success":
      true}, {"goal_cell": [1, 5], "start_cell": [2, 6], "steps": 51, "success": true},
      {"goal_cell": [6, 5], "start_cell": [6, 2], "steps": 204, "success": true},
      {"goal_cell": [4, 5], "start_cell": [3, 4], "steps": 48, "success": true}, {"goal_cell":
      [5, 4], "start_cell": [1, 6], "steps": 122, "success": true}, {"goal_cell":
      [6, 2], "start_cell": [2, 5], "steps": 166, "success": true}, {"goal_cell":
      [4, 4], "start_cell": [1, 2], "steps": 110, "success": true}, {"goal_cell":
      [2, 2], "start_cell": [1, 2], "steps": 21, "success": true}, {"goal_cell": [6,
      6], "start_cell": [4, 6], "steps": 41, "success": true}, {"goal_cell": [4, 1],
      "start_cell": [1, 2], "steps": 85, "success": true}, {"goal_cell": [2, 4], "start_cell":
      [5, 1], "steps": 139, "success": true}, {"goal_cell": [1, 5], "start_cell":
      [2, 5], "steps": 22, "success": true}, {"goal_cell": [3, 4], "start_cell": [1,
      1], "steps": 118, "success": true}, {"goal_cell": [5, 1], "start_cell": [4,
      1], "steps": 24, "success": true}, {"goal_cell": [2, 2], "start_cell": [1, 5],
      "steps": 133, "success": true}, {"goal_cell": [4, 4], "start_cell": [2, 4],
      "steps": 43, "success": true}, {"goal_cell": [6, 1], "start_cell": [5, 3], "steps":
      72, "success": true}, {"goal_cell": [4, 2], "start_cell": [4, 1], "steps": 25,
      "success": true}, {"goal_cell": [4, 1], "start_cell": [2, 1], "steps": 91, "success":
      true}, {"goal_cell": [1, 2], "start_cell": [6, 5], "steps": 220, "success":
      true}, {"goal_cell": [4, 1], "start_cell": [4, 6], "steps": 162, "success":
      true}, {"goal_cell": [3, 4], "start_cell": [5, 6], "steps": 83, "success": true},
      {"goal_cell": [5, 4], "start_cell": [5, 1], "steps": 110, "success": true},
      {"goal_cell": [6, 2], "start_cell": [6, 6], "steps": 179, "success": true},
      {"goal_cell": [4, 2], "start_cell": [6, 1], "steps": 64, "success": true}, {"goal_cell":
      [3, 2], "start_cell": [4, 2], "steps": 21, "success": true}, {"goal_cell": [5,
      1], "start_cell": [6, 6], "steps": 229, "success": true}, {"goal_cell": [5,
      4], "start_cell": [1, 6], "steps": 135, "success": true}, {"goal_cell": [1,
      1], "start_cell": [3, 3], "steps": 94, "success": true}, {"goal_cell": [6, 1],
      "start_cell": [6, 6], "steps": 203, "success": true}, {"goal_cell": [5, 6],
      "start_cell": [5, 3], "steps": 117, "success": true}, {"goal_cell": [6, 6],
      "start_cell": [5, 4], "steps": 108, "success": true}, {"goal_cell": [2, 6],
      "start_cell": [5, 1], "steps": 188, "success": true}, {"goal_cell": [5, 4],
      "start_cell": [5, 3], "steps": 23, "success": true}, {"goal_cell": [3, 2], "start_cell":
      [3, 3], "steps": 26, "success": true}, {"goal_cell": [6, 6], "start_cell": [3,
      3], "steps": 129, "success": true}, {"goal_cell": [1, 5], "start_cell": [4,
      4], "steps": 89, "success": true}, {"goal_cell": [3, 3], "start_cell": [2, 1],
      "steps": 73, "success": true}, {"goal_cell": [3, 3], "start_cell": [5, 4], "steps":
      70, "success": true}, {"goal_cell": [6, 1], "start_cell": [2, 2], "steps": 104,
      "success": true}, {"goal_cell": [3, 2], "start_cell": [5, 3], "steps": 105,
      "success": true}, {"goal_cell": [1, 1], "start_cell": [5, 6], "steps": 200,
      "success": true}, {"goal_cell": [1, 2], "start_cell": [6, 1], "steps": 127,
      "success": true}, {"goal_cell": [2, 6], "start_cell": [3, 3], "steps": 84, "success":
      true}, {"goal_cell": [4, 6], "start_cell": [6, 6], "steps": 50, "success": true},
      {"goal_cell": [4, 2], "start_cell": [4, 1], "steps": 28, "success": true}, {"goal_cell":
      [4, 1], "start_cell": [6, 3], "steps": 85, "success": true}, {"goal_cell": [2,
      4], "start_cell": [3, 4], "steps": 16, "success": true}, {"goal_cell": [5, 3],
      "start_cell": [1, 6], "steps": 157, "success": true}, {"goal_cell": [6, 6],
      "start_cell": [2, 5], "steps": 144, "success": true}, {"goal_cell": [6, 6],
      "start_cell": [4, 4], "steps": 91, "success": true}, {"goal_cell": [1, 5], "start_cell":
      [2, 5], "steps": 27, "success": true}, {"goal_cell": [6, 2], "start_cell": [1,
      2], "steps": 152, "success": true}, {"goal_cell": [3, 4], "start_cell": [1,
      1], "steps": 112, "success": true}, {"goal_cell": [4, 6], "start_cell": [3,
      4], "steps": 63, "success": true}, {"goal_cell": [4, 4], "start_cell": [6, 6],
      "steps": 87, "success": true}, {"goal_cell": [2, 5], "start_cell": [6, 5], "steps":
      171, "success": true}, {"goal_cell": [3, 2], "start_cell": [5, 1], "steps":
      64, "success": true}, {"goal_cell": [6, 3], "start_cell": [4, 4], "steps": 73,
      "success": true}, {"goal_cell": [4, 4], "start_cell": [4, 1], "steps": 120,
      "success": true}, {"goal_cell": [5, 3], "start_cell": [1, 6], "steps": 154,
      "success": true}, {"goal_cell": [1, 6], "start_cell": [4, 4], "steps": 122,
      "success": true}, {"goal_cell": [5, 4], "start_cell": [4, 2], "steps": 101,
      "success": true}, {"goal_cell": [4, 2], "start_cell": [5, 6], "steps": 157,
      "success": true}, {"goal_cell": [3, 2], "start_cell": [2, 5], "steps": 85, "success":
      true}, {"goal_cell": [2, 1], "start_cell": [2, 6], "steps": 158, "success":
      true}, {"goal_cell": [5, 4], "start_cell": [5, 3], "steps": 22, "success": true},
      {"goal_cell": [4, 5], "start_cell": [3, 3], "steps": 68, "success": true}, {"goal_cell":
      [5, 4], "start_cell": [1, 6], "steps": 128, "success": true}, {"goal_cell":
      [5, 3], "start_cell": [2, 2], "steps": 140, "success": true}, {"goal_cell":
      [2, 1], "start_cell": [6, 5], "steps": 232, "success": true}, {"goal_cell":
      [2, 1], "start_cell": [6, 1], "steps": 135, "success": true}, {"goal_cell":
      [4, 1], "start_cell": [2, 6], "steps": 159, "success": true}, {"goal_cell":
      [6, 2], "start_cell": [6, 5], "steps": 209, "success": true}, {"goal_cell":
      [2, 1], "start_cell": [5, 3], "steps": 153, "success": true}, {"goal_cell":
      [2, 6], "start_cell": [4, 5], "steps": 112, "success": true}, {"goal_cell":
      [6, 5], "start_cell": [5, 1], "steps": 254, "success": true}, {"goal_cell":
      [3, 2], "start_cell": [4, 6], "steps": 107, "success": true}, {"goal_cell":
      [4, 5], "start_cell": [6, 5], "steps": 86, "success": true}, {"goal_cell": [2,
      5], "start_cell": [2, 1], "steps": 139, "success": true}, {"goal_cell": [1,
      1], "start_cell": [4, 2], "steps": 90, "success": true}, {"goal_cell": [4, 6],
      "start_cell": [2, 1], "steps": 157, "success": true}, {"goal_cell": [2, 1],
      "start_cell": [5, 6], "steps": 183, "success": true}, {"goal_cell": [4, 2],
      "start_cell": [5, 1], "steps": 52, "success": true}, {"goal_cell": [5, 4], "start_cell":
      [4, 4], "steps": 15, "success": true}, {"goal_cell": [1, 6], "start_cell": [1,
      1], "steps": 214, "success": true}, {"goal_cell": [5, 3], "start_cell": [3,
      3], "steps": 86, "success": true}, {"goal_cell": [5, 4], "start_cell": [4, 6],
      "steps": 67, "success": true}, {"goal_cell": [1, 2], "start_cell": [2, 5], "steps":
      128, "success": true}, {"goal_cell": [1, 6], "start_cell": [2, 4], "steps":
      64, "success": true}, {"goal_cell": [3, 3], "start_cell": [4, 5], "steps": 69,
      "success": true}, {"goal_cell": [5, 4], "start_cell": [6, 5], "steps": 130,
      "success": true}, {"goal_cell": [1, 2], "start_cell": [1, 6], "steps": 179,
      "success": true}, {"goal_cell": [5, 3], "start_cell": [4, 4], "steps": 42, "success":
      true}, {"goal_cell": [6, 2], "start_cell": [1, 6], "steps": 198, "success":
      true}, {"goal_cell": [2, 1], "start_cell": [2, 5], "steps": 140, "success":
      true}, {"goal_cell": [3, 3], "start_cell": [6, 3], "steps": 110, "success":
      true}, {"goal_cell": [2, 6], "start_cell": [2, 5], "steps": 15, "success": true},
      {"goal_cell": [6, 1], "start_cell": [6, 6], "steps": 199, "success": true},
      {"goal_cell": [4, 4], "start_cell": [6, 2], "steps": 100, "success": true},
      {"goal_cell": [6, 2], "start_cell": [2, 4], "steps": 132, "success": true},
      {"goal_cell": [1, 2], "start_cell": [4, 6], "steps": 159, "success": true},
      {"goal_cell": [2, 1], "start_cell": [4, 5], "steps": 139, "success": true},
      {"goal_cell": [4, 2], "start_cell": [2, 1], "steps": 60, "success": true}, {"goal_cell":
      [1, 5], "start_cell": [6, 5], "steps": 206, "success": true}, {"goal_cell":
      [3, 4], "start_cell": [4, 1], "steps": 90, "success": true}, {"goal_cell": [2,
      4], "start_cell": [5, 6], "steps": 101, "success": true}, {"goal_cell": [3,
      3], "start_cell": [5, 3], "steps": 96, "success": true}, {"goal_cell": [1, 5],
      "start_cell": [5, 3], "steps": 137, "success": true}, {"goal_cell": [1, 5],
      "start_cell": [2, 5], "steps": 27, "success": true}, {"goal_cell": [4, 2], "start_cell":
      [4, 6], "steps": 132, "success": true}, {"goal_cell": [3, 3], "start_cell":
      [6, 3], "steps": 107, "success": true}, {"goal_cell": [2, 6], "start_cell":
      [2, 2], "steps": 133, "success": true}, {"goal_cell": [6, 3], "start_cell":
      [1, 6], "steps": 180, "success": true}, {"goal_cell": [3, 3], "start_cell":
      [6, 2], "steps": 142, "success": true}, {"goal_cell": [5, 6], "start_cell":
      [6, 6], "steps": 21, "success": true}, {"goal_cell": [4, 1], "start_cell": [1,
      2], "steps": 79, "success": true}, {"goal_cell": [2, 1], "start_cell": [5, 6],
      "steps": 185, "success": true}, {"goal_cell": [6, 1], "start_cell": [4, 2],
      "steps": 65, "success": true}, {"goal_cell": [6, 2], "start_cell": [5, 3], "steps":
      43, "success": true}, {"goal_cell": [6, 3], "start_cell": [3, 2], "steps": 131,
      "success": true}, {"goal_cell": [5, 6], "start_cell": [1, 5], "steps": 157,
      "success": true}, {"goal_cell": [5, 4], "start_cell": [4, 2], "steps": 101,
      "success": true}, {"goal_cell": [1, 5], "start_cell": [6, 2], "steps": 177,
      "success": true}, {"goal_cell": [3, 3], "start_cell": [6, 3], "steps": 111,
      "success": true}, {"goal_cell": [2, 6], "start_cell": [2, 2], "steps": 140,
      "success": true}, {"goal_cell": [6, 5], "start_cell": [1, 5], "steps": 197,
      "success": true}, {"goal_cell": [1, 1], "start_cell": [6, 5], "steps": 248,
      "success": true}, {"goal_cell": [6, 6], "start_cell": [4, 2], "steps": 177,
      "success": true}, {"goal_cell": [3, 2], "start_cell": [2, 4], "steps": 69, "success":
      true}, {"goal_cell": [2, 1], "start_cell": [4, 1], "steps": 92, "success": true},
      {"goal_cell": [5, 6], "start_cell": [4, 4], "steps": 68, "success": true}, {"goal_cell":
      [5, 3], "start_cell": [4, 5], "steps": 71, "success": true}, {"goal_cell": [4,
      2], "start_cell": [6, 5], "steps": 205, "success": true}, {"goal_cell": [4,
      6], "start_cell": [6, 6], "steps": 38, "success": true}, {"goal_cell": [2, 5],
      "start_cell": [5, 6], "steps": 132, "success": true}, {"goal_cell": [1, 5],
      "start_cell": [6, 3], "steps": 165, "success": true}, {"goal_cell": [4, 5],
      "start_cell": [1, 6], "steps": 134, "success": true}, {"goal_cell": [4, 2],
      "start_cell": [1, 5], "steps": 141, "success": true}, {"goal_cell": [2, 4],
      "start_cell": [2, 2], "steps": 90, "success": true}, {"goal_cell": [2, 1], "start_cell":
      [6, 6], "steps": 205, "success": true}, {"goal_cell": [4, 2], "start_cell":
      [4, 4], "steps": 94, "success": true}, {"goal_cell": [1, 1], "start_cell": [5,
      1], "steps": 130, "success": true}, {"goal_cell": [5, 4], "start_cell": [6,
      1], "steps": 83, "success": true}, {"goal_cell": [2, 5], "start_cell": [4, 6],
      "steps": 115, "success": true}, {"goal_cell": [3, 2], "start_cell": [3, 3],
      "steps": 25, "success": true}, {"goal_cell": [5, 3], "start_cell": [6, 6], "steps":
      138, "success": true}, {"goal_cell": [5, 6], "start_cell": [4, 4], "steps":
      65, "success": true}, {"goal_cell": [4, 2], "start_cell": [5, 4], "steps": 106,
      "success": true}, {"goal_cell": [3, 4], "start_cell": [4, 5], "steps": 47, "success":
      true}, {"goal_cell": [2, 2], "start_cell": [3, 4], "steps": 68, "success": true},
      {"goal_cell": [5, 6], "start_cell": [5, 1], "steps": 201, "success": true},
      {"goal_cell": [2, 1], "start_cell": [2, 2], "steps": 14, "success": true}, {"goal_cell":
      [1, 1], "start_cell": [6, 5], "steps": 248, "success": true}, {"goal_cell":
      [2, 5], "start_cell": [4, 2], "steps": 121, "success": true}, {"goal_cell":
      [6, 1], "start_cell": [6, 2], "steps": 15, "success": true}, {"goal_cell": [4,
      1], "start_cell": [5, 4], "steps": 140, "success": true}, {"goal_cell": [2,
      4], "start_cell": [2, 6], "steps": 38, "success": true}], "expert": {"kd": 1.0,
      "kp": 10.0, "noise": 0.1, "switch_radius": 0.35, "type": "point_pd"}, "layout":
      "sas_ros/v1", "mode": "diverse", "obs_dim": 8, "seed": 0, "task": {"env_id":
      "PointMaze_Medium-v3", "goal_cell": null, "include_cfrc_ext_in_observation":
      true, "max_episode_steps": 600, "start_cell": null}}'
  duration:
    nanoseconds: 343450000000
  files:
  - duration:
      nanoseconds: 343450000000
    message_count: 138580
    path: point_maze_medium_diverse.mcap.zstd
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 138580
  relative_file_paths:
  - point_maze_medium_diverse.mcap.zstd
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 34645
    topic_metadata:
      name: /task/state
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  - message_count: 34345
    topic_metadata:
      name: /command
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  - message_count: 34645
    topic_metadata:
      name: /joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 300
    topic_metadata:
      name: /task/goal
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PointStamped
      type_description_hash: 
        RIHS01_4c0296af86e01e562e9e0405d138a01537247580076c58ea38d7923ac1045897
  - message_count: 34645
    topic_metadata:
      name: /clock
      offered_qos_profiles: []
      serialization_format: cdr
      type: rosgraph_msgs/msg/Clock
      type_description_hash: 
        RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
  version: 9
