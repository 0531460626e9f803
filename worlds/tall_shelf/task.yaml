name: tall_shelf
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
  - -1.55
  - 0.0
  upper:
  - 1.2
  - 2.6
  - 1.6
surfaces:
- name: work_table
  z: 0.6
  lower:
  - 0.35
  - -1.35
  upper:
  - 1.05
  - 2.4
obstacles:
- name: floor
  mesh: meshes/floor.stl
  pose:
  - 0.3
  - 0.525
  - 0.0
  - 0.0
  - 0.0
  - 0.0
- name: work_table
  mesh: meshes/work_table.stl
  pose:
  - 0.7
  - 0.525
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
- name: side_stand
  mesh: meshes/side_stand.stl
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
  initial: &id001
  - 0.53
  - 0.6125
  - 0.68
  - 1.570796327
  - 1.570796327
  - 0.0
  goal: *id001
  density: 700.0
  grasps: []
- name: side_right
  mesh: meshes/side_right.stl
  initial:
  - 0.375
  - 1.7175
  - 0.82995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.3725
  - 0.005
  - 0.68
  - 1.570796327
  - 1.570796327
  - 0.0
  density: 600.0
  grasps:
  - name: front_edge
    arm: any
    pose:
    - -0.035
    - 0.0
    - -0.0125
    - 0.0
    - 0.0
    - 0.0
    width: 0.015
- name: side_left
  mesh: meshes/side_left.stl
  initial:
  - 0.6875
  - 1.7175
  - 0.82995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.6875
  - 0.005
  - 0.68
  - 1.570796327
  - 1.570796327
  - 0.0
  density: 600.0
  grasps:
  - name: front_edge
    arm: any
    pose:
    - -0.035
    - 0.0
    - -0.0125
    - 0.0
    - 0.0
    - 0.0
    width: 0.015
- name: top
  mesh: meshes/top.stl
  initial:
  - 0.53
  - -1.1775
  - 0.67995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.53
  - -0.6125
  - 0.68
  - 1.570796327
  - 1.570796327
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
  - 0.53
  - 1.0075
  - 0.66995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.53
  - 0.5
  - 0.69
  - 1.570796327
  - 1.570796327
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
  - 0.53
  - 0.9375
  - 0.66995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.53
  - 0.39
  - 0.69
  - 1.570796327
  - 1.570796327
  - 0.0
  density: 600.0
  grasps: *id002
- name: shelf_3
  mesh: meshes/shelf.stl
  initial:
  - 0.53
  - 0.8675
  - 0.66995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.53
  - 0.28
  - 0.69
  - 1.570796327
  - 1.570796327
  - 0.0
  density: 600.0
  grasps: *id002
- name: shelf_4
  mesh: meshes/shelf.stl
  initial:
  - 0.53
  - 0.7975
  - 0.66995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.53
  - 0.17
  - 0.69
  - 1.570796327
  - 1.570796327
  - 0.0
  density: 600.0
  grasps: *id002
- name: shelf_5
  mesh: meshes/shelf.stl
  initial:
  - 0.53
  - 0.7275
  - 0.66995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.53
  - 0.06
  - 0.69
  - 1.570796327
  - 1.570796327
  - 0.0
  density: 600.0
  grasps: *id002
- name: shelf_6
  mesh: meshes/shelf.stl
  initial:
  - 0.53
  - -0.7275
  - 0.66995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.53
  - -0.05
  - 0.69
  - 1.570796327
  - 1.570796327
  - 0.0
  density: 600.0
  grasps: *id002
- name: shelf_7
  mesh: meshes/shelf.stl
  initial:
  - 0.53
  - -0.7975
  - 0.66995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.53
  - -0.16
  - 0.69
  - 1.570796327
  - 1.570796327
  - 0.0
  density: 600.0
  grasps: *id002
- name: shelf_8
  mesh: meshes/shelf.stl
  initial:
  - 0.53
  - -0.8675
  - 0.66995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.53
  - -0.27
  - 0.69
  - 1.570796327
  - 1.570796327
  - 0.0
  density: 600.0
  grasps: *id002
- name: shelf_9
  mesh: meshes/shelf.stl
  initial:
  - 0.53
  - -0.9375
  - 0.66995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.53
  - -0.38
  - 0.69
  - 1.570796327
  - 1.570796327
  - 0.0
  density: 600.0
  grasps: *id002
- name: shelf_10
  mesh: meshes/shelf.stl
  initial:
  - 0.53
  - -1.0075
  - 0.66995
  - 1.570796327
  - 1.570796327
  - 0.0
  goal:
  - 0.53
  - -0.49
  - 0.69
  - 1.570796327
  - 1.570796327
  - 0.0
  density: 600.0
  grasps: *id002
connections:
- parts:
  - side_right
  - bottom
  type: cam
- parts:
  - side_left
  - bottom
  type: cam
- parts:
  - top
  - side_right
  type: cam
- parts:
  - top
  - side_left
  type: cam
- parts:
  - shelf_1
  - side_right
  type: cam
- parts:
  - shelf_1
  - side_left
  type: cam
- parts:
  - shelf_2
  - side_right
  type: cam
- parts:
  - shelf_2
  - side_left
  type: cam
- parts:
  - shelf_3
  - side_right
  type: cam
- parts:
  - shelf_3
  - side_left
  type: cam
- parts:
  - shelf_4
  - side_right
  type: cam
- parts:
  - shelf_4
  - side_left
  type: cam
- parts:
  - shelf_5
  - side_right
  type: cam
- parts:
  - shelf_5
  - side_left
  type: cam
- parts:
  - shelf_6
  - side_right
  type: cam
- parts:
  - shelf_6
  - side_left
  type: cam
- parts:
  - shelf_7
  - side_right
  type: cam
- parts:
  - shelf_7
  - side_left
  type: cam
- parts:
  - shelf_8
  - side_right
  type: cam
- parts:
  - shelf_8
  - side_left
  type: cam
- parts:
  - shelf_9
  - side_right
  type: cam
- parts:
  - shelf_9
  - side_left
  type: cam
- parts:
  - shelf_10
  - side_right
  type: cam
- parts:
  - shelf_10
  - side_left
  type: cam
