name: two_tables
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
  - -0.6
  - -2.8
  - 0.0
  upper:
  - 1.2
  - 0.8
  - 1.6
surfaces:
- name: work_table
  lower:
  - 0.35
  - -0.6
  upper:
  - 1.05
  - 0.6
  z: 0.6
- name: side_table
  lower:
  - 0.35
  - -2.6
  upper:
  - 1.05
  - -1.4
  z: 0.6
obstacles:
- name: floor
  mesh: meshes/floor.stl
  pose:
  - 0.3
  - -1.0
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
- name: side_table
  mesh: meshes/side_table.stl
  pose:
  - 0.7
  - -2.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
- name: board_rack
  mesh: meshes/board_rack.stl
  pose:
  - 0.0
  - -2.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
parts:
- name: pedestal
  mesh: meshes/pedestal.stl
  initial:
  - 0.58
  - 0.0
  - 0.625
  - 0.0
  - 0.0
  - 0.0
  goal:
  - 0.58
  - 0.0
  - 0.625
  - 0.0
  - 0.0
  - 0.0
  density: 700.0
  grasps: []
- name: leg_far_right
  mesh: meshes/leg.stl
  initial:
  - 0.62
  - -2.38
  - 0.68
  - 0.0
  - 0.0
  - 0.0
  goal:
  - 0.69
  - -0.075
  - 0.69
  - 0.0
  - 0.0
  - 0.0
  density: 600.0
  grasps: &id001
  - name: top_x
    arm: any
    pose:
    - 0.0
    - 0.0
    - 0.065
    - 1.570796327
    - 1.570796327
    - 0.0
    width: 0.025
  - name: top_y
    arm: any
    pose:
    - 0.0
    - 0.0
    - 0.065
    - -0.0
    - 1.570796306
    - 0.0
    width: 0.025
  - name: side
    arm: any
    pose:
    - 0.0
    - 0.0
    - 0.055
    - 0.0
    - 0.0
    - 0.0
    width: 0.025
- name: leg_far_left
  mesh: meshes/leg.stl
  initial:
  - 0.62
  - -1.62
  - 0.68
  - 0.0
  - 0.0
  - 0.0
  goal:
  - 0.69
  - 0.075
  - 0.69
  - 0.0
  - 0.0
  - 0.0
  density: 600.0
  grasps: *id001
- name: leg_near_right
  mesh: meshes/leg.stl
  initial:
  - 0.48
  - -2.27
  - 0.68
  - 0.0
  - 0.0
  - 0.0
  goal:
  - 0.47
  - -0.075
  - 0.69
  - 0.0
  - 0.0
  - 0.0
  density: 600.0
  grasps: *id001
- name: leg_near_left
  mesh: meshes/leg.stl
  initial:
  - 0.48
  - -1.73
  - 0.68
  - 0.0
  - 0.0
  - 0.0
  goal:
  - 0.47
  - 0.075
  - 0.69
  - 0.0
  - 0.0
  - 0.0
  density: 600.0
  grasps: *id001
- name: top_board
  mesh: meshes/top_board.stl
  initial:
  - 0.55
  - -2.45
  - 0.76
  - -1.570796327
  - 0.0
  - 0.0
  goal:
  - 0.58
  - 0.0
  - 0.7775
  - 0.0
  - 0.0
  - 0.0
  density: 600.0
  grasps:
  - name: right_edge
    arm: right
    pose:
    - 0.0
    - -0.14
    - 0.0
    - 1.570796327
    - 0.0
    - 1.570796327
    width: 0.015
