name: bookshelf
robot:
  base_pose:
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  torso_height: 0.3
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
- name: board_rack
  mesh: meshes/board_rack.stl
  pose:
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
parts:
- name: bottom
  mesh: meshes/bottom.stl
  initial:
  - 0.64
  - 0.0
  - 0.615
  - 0.0
  - 0.0
  - 0.0
  goal:
  - 0.64
  - 0.0
  - 0.615
  - 0.0
  - 0.0
  - 0.0
  density: 700.0
  grasps: []
- name: side_right
  mesh: meshes/side_right.stl
  initial:
  - 0.47
  - -0.4
  - 0.7775
  - 0.0
  - 0.0
  - 0.0
  goal:
  - 0.64
  - -0.1575
  - 0.7825
  - 0.0
  - 0.0
  - 0.0
  density: 600.0
  grasps: &id001
  - name: top_edge
    arm: any
    pose:
    - 0.0
    - 0.0
    - 0.1575
    - -0.0
    - 1.570796306
    - 0.0
    width: 0.015
- name: side_left
  mesh: meshes/side_left.stl
  initial:
  - 0.47
  - 0.4
  - 0.7775
  - 0.0
  - 0.0
  - 0.0
  goal:
  - 0.64
  - 0.1575
  - 0.7825
  - 0.0
  - 0.0
  - 0.0
  density: 600.0
  grasps: *id001
- name: top
  mesh: meshes/top.stl
  initial:
  - 0.56
  - -0.54
  - 0.68
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.64
  - 0.0
  - 0.96
  - 0.0
  - 0.0
  - 0.0
  density: 600.0
  grasps:
  - name: front_edge
    arm: any
    pose:
    - -0.06
    - 0.0
    - 0.0
    - 1.570796327
    - 0.0
    - 0.0
    width: 0.03
- name: shelf_1
  mesh: meshes/shelf.stl
  initial:
  - 0.56
  - -0.47
  - 0.67
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.63
  - 0.0
  - 0.7275
  - 0.0
  - 0.0
  - 0.0
  density: 600.0
  grasps: &id002
  - name: front_edge
    arm: any
    pose:
    - -0.05
    - 0.0
    - 0.0
    - 1.570796327
    - 0.0
    - 0.0
    width: 0.015
- name: shelf_2
  mesh: meshes/shelf.stl
  initial:
  - 0.56
  - 0.47
  - 0.67
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.63
  - 0.0
  - 0.8375
  - 0.0
  - 0.0
  - 0.0
  density: 600.0
  grasps: *id002
