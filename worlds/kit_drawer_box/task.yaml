# written by make_task; edit the assembled model instead
name: kit_drawer_box
robot:
  base_pose: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  torso_height: 0.2
workspace:
  lower: [-0.2, -1.0, 0.0]
  upper: [1.2, 1.0, 1.6]
contact_tolerance_m: 0.001
fasten: contact
obstacles:
- name: floor
  mesh: meshes/obstacle_floor.stl
  pose: [0.5, 0.0, 0.0, 0.0, 0.0, 0.0]
- name: work_table
  mesh: meshes/obstacle_work_table.stl
  pose: [0.7, 0.0, 0.0, 0.0, 0.0, 0.0]
parts:
- name: back
  mesh: meshes/back.stl
  initial: [0.385050014, 0.025049973, 0.634900015, 0.0, 0.0, 0.0]
  goal: [0.678000012, 0.0, 0.634950015, 0.0, 0.0, 0.0]
  grasps:
  - name: g0
    arm: any
    pose: [0.0, 0.001748258, 0.01995, 1.570796327, 1.570796327, 0.0]
    width: 0.0119
  - name: g1
    arm: any
    pose: [0.0, -0.031394937, 0.01995, -1.570796327, 1.570796327, 0.0]
    width: 0.0119
  - name: g2
    arm: any
    pose: [0.0, 0.033714611, 0.01995, 1.570796327, 1.570796327, 0.0]
    width: 0.0119
  - name: g3
    arm: left
    pose: [0.0, 0.001552363, 0.024343398, 3.141592654, 0.785398163, -1.570796327]
    width: 0.0119
- name: bottom
  mesh: meshes/bottom.stl
  initial: &id001 [0.607000013, 0.0, 0.603950016, 0.0, 0.0, 0.0]
  goal: *id001
  grasps: []
- name: front
  mesh: meshes/front.stl
  initial: [0.385050014, -0.214950027, 0.634900015, 0.0, 0.0, 0.0]
  goal: [0.536000014, 0.0, 0.634950015, 0.0, 0.0, 0.0]
  grasps:
  - name: g0
    arm: any
    pose: [0.0, 0.001748258, 0.01995, 1.570796327, 1.570796327, 0.0]
    width: 0.0119
  - name: g1
    arm: any
    pose: [0.0, -0.031394937, 0.01995, -1.570796327, 1.570796327, 0.0]
    width: 0.0119
  - name: g2
    arm: any
    pose: [0.0, 0.033714611, 0.01995, 1.570796327, 1.570796327, 0.0]
    width: 0.0119
  - name: g3
    arm: any
    pose: [0.0, 0.001552363, 0.024343398, 3.141592654, 0.785398163, -1.570796327]
    width: 0.0119
- name: side_left
  mesh: meshes/side_left.stl
  initial: [0.445050014, 0.185049973, 0.634950016, 0.0, 0.0, 0.0]
  goal: [0.607000013, 0.074999999, 0.634950016, 0.0, 0.0, 0.0]
  grasps:
  - name: g0
    arm: any
    pose: [-0.001880432, 0.0, 0.02, 3.141592654, 1.570796327, 0.0]
    width: 0.012000002
  - name: g1
    arm: any
    pose: [0.031769493, 0.0, 0.02, 0.0, 1.570796306, 0.0]
    width: 0.012000002
  - name: g2
    arm: any
    pose: [-0.033487555, 0.0, 0.02, 0.0, 1.570796306, 0.0]
    width: 0.012000002
  - name: g3
    arm: right
    pose: [0.000121344, 0.0, 0.024393398, 3.141592654, 0.785398163, 0.0]
    width: 0.012000002
- name: side_right
  mesh: meshes/side_right.stl
  initial: [0.445050014, 0.245049973, 0.634950016, 0.0, 0.0, 0.0]
  goal: [0.607000013, -0.074999999, 0.634950016, 0.0, 0.0, 0.0]
  grasps:
  - name: g0
    arm: any
    pose: [-0.001880432, 0.0, 0.02, 3.141592654, 1.570796327, 0.0]
    width: 0.012000002
  - name: g1
    arm: any
    pose: [0.031769493, 0.0, 0.02, 0.0, 1.570796306, 0.0]
    width: 0.012000002
  - name: g2
    arm: any
    pose: [-0.033487555, 0.0, 0.02, 0.0, 1.570796306, 0.0]
    width: 0.012000002
  - name: g3
    arm: right
    pose: [0.000121344, 0.0, 0.024393398, 3.141592654, 0.785398163, 0.0]
    width: 0.012000002
