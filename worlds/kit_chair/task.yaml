# written by make_task; edit the assembled model instead
name: kit_chair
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
- name: backrest
  mesh: meshes/backrest.stl
  initial: [0.385050014, 0.185049973, 0.639950022, 0.0, 0.0, 0.0]
  goal: [0.667550015, 0.0, 0.82990002, 0.0, 0.0, 0.0]
  grasps:
  - name: g0
    arm: any
    pose: [0.0, -0.000479963, 0.025000007, 1.570796327, 1.570796327, 0.0]
    width: 0.02
  - name: g1
    arm: any
    pose: [0.0, 0.030345095, 0.025000007, 1.570796327, 1.570796327, 0.0]
    width: 0.02
  - name: g2
    arm: any
    pose: [0.0, -0.031623321, 0.025000007, -1.570796327, 1.570796327, 0.0]
    width: 0.02
  - name: g3
    arm: any
    pose: [0.0, 0.000309242, 0.029393405, 3.141592654, 0.785398163, -1.570796327]
    width: 0.02
- name: frame_left
  mesh: meshes/frame_left.stl
  initial: &id001 [0.605050017, 0.080000002, 0.739900012, 0.0, 0.0, 0.0]
  goal: *id001
  grasps: []
- name: frame_right
  mesh: meshes/frame_right.stl
  initial: [0.445050014, -0.134950027, 0.739900012, 0.0, 0.0, 0.0]
  goal: [0.605050017, -0.080000002, 0.739900012, 0.0, 0.0, 0.0]
  grasps:
  - name: g0
    arm: any
    pose: [-0.007769146, 0.0, 0.124949996, 0.0, 1.570796306, 0.0]
    width: 0.019900002
  - name: g1
    arm: any
    pose: [0.022544513, 0.0, 0.125998519, 3.141592654, 1.570796327, 0.0]
    width: 0.019900002
  - name: g2
    arm: any
    pose: [-0.047824963, 0.0, 0.124949996, 0.0, 1.570796306, 0.0]
    width: 0.019900002
  - name: g3
    arm: any
    pose: [0.053094815, 0.0, 0.124949996, 3.141592654, 1.570796327, 0.0]
    width: 0.019900002
- name: seat
  mesh: meshes/seat.stl
  initial: [0.385050014, 0.005049973, 0.674950019, 0.0, 1.570796306, 0.0]
  goal: [0.605050017, 0.0, 0.727900018, 0.0, 0.0, 0.0]
  grasps:
  - name: g0
    arm: any
    pose: [-0.060000003, -0.032104047, 0.0, 1.570796327, 0.0, 0.0]
    width: 0.01600001
  - name: g1
    arm: any
    pose: [-0.060000003, 0.000131314, 0.0, 1.570796327, 0.0, 0.0]
    width: 0.01600001
  - name: g2
    arm: any
    pose: [-0.060000003, 0.030544065, 0.0, 1.570796327, 0.0, 0.0]
    width: 0.01600001
  - name: g3
    arm: any
    pose: [-0.064393401, -0.000848889, 0.0, -1.570796327, 0.0, -0.785398163]
    width: 0.01600001
