# The sparse task of each maze: its default start and goal cells ([row, col], row 0 at the top of
# the map) and the primitive steps before truncation (gymnasium-robotics' own limit for the maze).
# As the paper's sparse tasks: bottom-left to top-right; UMaze: from the end of the U's lower arm
# round to the end of its upper arm. The one place these defaults live: sas_ros.sim.mazes reads it
# for MazeTask, and so for `train` and sim_bridge when their cells are not given. The experiment
# grid's tasks (sas_ros/experiments/grid.py) use the same cells (test/sim/test_maze_tasks.py).
PointMaze_UMaze-v3:
  start_cell: [3, 1]
  goal_cell: [1, 1]
  max_episode_steps: 300
PointMaze_Medium-v3:
  start_cell: [6, 1]
  goal_cell: [1, 6]
  max_episode_steps: 600
PointMaze_Large-v3:
  start_cell: [7, 1]
  goal_cell: [1, 10]
  max_episode_steps: 800
AntMaze_UMaze-v5:
  start_cell: [3, 1]
  goal_cell: [1, 1]
  max_episode_steps: 700
AntMaze_Medium-v5:
  start_cell: [6, 1]
  goal_cell: [1, 6]
  max_episode_steps: 1000
AntMaze_Large-v5:
  start_cell: [7, 1]
  goal_cell: [1, 10]
  max_episode_steps: 1000
# The same mazes with D4RL's ant (sas_ros.sim.mazes.D4RL_ANT: steps of 0.1 s, torques up to 30 N·m),
# the same cells and D4RL's step limits: 70 s for UMaze, 100 s for Medium and Large.
AntMaze_UMaze_D4RL-v5:
  start_cell: [3, 1]
  goal_cell: [1, 1]
  max_episode_steps: 700
AntMaze_Medium_D4RL-v5:
  start_cell: [6, 1]
  goal_cell: [1, 6]
  max_episode_steps: 1000
AntMaze_Large_D4RL-v5:
  start_cell: [7, 1]
  goal_cell: [1, 10]
  max_episode_steps: 1000
