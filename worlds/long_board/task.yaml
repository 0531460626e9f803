name: long_board
robot:
  base_pose:
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  torso_height: 0.2
workspace:
  lower:
  - -0.2
  - -1.0
  - 0.0
  upper:
  - 1.2
  - 1.0
  - 1.6
obstacles:
- name: floor
  mesh: meshes/floor.stl
  pose:
  - 0.5
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
- name: work_table
  mesh: meshes/work_table.stl
  pose:
  - 0.7
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
- name: rails_start
  mesh: meshes/rails_start.stl
  pose:
  - 0.5
  - 0.0
  - 0.6
  - 0.0
  - 0.0
  - 0.0
- name: rails_goal
  mesh: meshes/rails_goal.stl
  pose:
  - 0.62
  - 0.0
  - 0.6
  - 0.0
  - 0.0
  - 0.0
parts:
- name: long_board
  mesh: meshes/long_board.stl
  initial:
  - 0.5
  - 0.0
  - 0.67
  - 0.0
  - 0.0
  - 0.0
  goal:
  - 0.62
  - 0.0
  - 0.71
  - 0.0
  - 0.0
  - 0.0
  density: 700.0
  grasps:
  - name: edge_right
    arm: right
    pose:
    - -0.04
    - -0.2
    - 0.0
    - 1.570796327
    - 0.0
    - 0.0
    width: 0.02
  - name: edge_left
    arm: left
    pose:
    - -0.04
    - 0.2
    - 0.0
    - 1.570796327
    - 0.0
    - 0.0
    width: 0.02
  - name: end_right
    arm: right
    pose:
    - -0.04
    - -0.36
    - 0.0
    - 1.570796327
    - 0.0
    - 0.0
    width: 0.02
  grasp_pairs:
  - - edge_right
    - edge_left
