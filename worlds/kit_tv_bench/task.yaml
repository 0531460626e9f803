# written by make_task; edit the assembled model instead
name: kit_tv_bench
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
- name: divider
  mesh: meshes/divider.stl
  initial: [0.385050014, 0.545049973, 0.652950019, 3.141592654, 0.0, 1.570796327]
  goal: [0.576050019, 0.0, 0.668950006, 3.141592654, 0.0, 1.570796327]
  grasps:
  - name: g0
    arm: left
    pose: [0.060192486, 0.0, -0.038000003, 3.141592654, -1.570796306, 0.0]
    width: 0.014
  - name: g1
    arm: left
    pose: [-3.533e-06, 0.0, -0.038000003, 0.0, -1.570796306, 0.0]
    width: 0.014
  - name: g2
    arm: left
    pose: [0.030121556, 0.0, -0.038000003, 0.0, -1.570796306, 0.0]
    width: 0.014
  - name: g3
    arm: left
    pose: [-0.030289892, 0.0, -0.038000003, 3.141592654, -1.570796306, 0.0]
    width: 0.014
- name: end_left
  mesh: meshes/end_left.stl
  initial: [0.385050014, -0.214950027, 0.674950019, 3.141592654, 0.0, 1.570796327]
  goal: [0.754050022, 0.0, 0.690950006, 3.141592654, 0.0, 1.570796327]
  grasps:
  - name: g0
    arm: right
    pose: [-0.060799724, 0.0, -0.064030662, 0.0, -1.570796306, 0.0]
    width: 0.016000003
  - name: g1
    arm: left
    pose: [0.061869182, 0.0, -0.060000003, 3.141592654, -1.570796306, 0.0]
    width: 0.016000003
  - name: g2
    arm: left
    pose: [0.054393396, 0.0, -0.030021204, 3.141592654, -0.785398163, 3.141592654]
    width: 0.016000003
  - name: g3
    arm: right
    pose: [-0.054393396, 0.0, -0.030460001, 3.141592654, -0.785398163, 0.0]
    width: 0.016000003
- name: end_right
  mesh: meshes/end_right.stl
  initial: [0.385050014, -0.434950027, 0.674950019, 3.141592654, 0.0, 1.570796327]
  goal: [0.398050016, 0.0, 0.690950006, 3.141592654, 0.0, 1.570796327]
  grasps:
  - name: g0
    arm: right
    pose: [0.000149695, 0.0, -0.060000003, 3.141592654, -1.570796306, 0.0]
    width: 0.016000003
  - name: g1
    arm: right
    pose: [-0.030314565, 0.0, -0.060000003, 0.0, -1.570796306, 0.0]
    width: 0.016000003
  - name: g2
    arm: right
    pose: [0.031631522, 0.0, -0.060000003, 3.141592654, -1.570796306, 0.0]
    width: 0.016000003
  - name: g3
    arm: any
    pose: [0.061869182, 0.0, -0.060000003, 3.141592654, -1.570796306, 0.0]
    width: 0.016000003
- name: shelf
  mesh: meshes/shelf.stl
  initial: [0.385050014, 0.165049973, 0.769950017, -1.570796327, 0.0, 1.570796327]
  goal: [0.576050019, 0.0, 0.72895001, 3.141592654, 0.0, 1.570796327]
  grasps:
  - name: g0
    arm: left
    pose: [0.054393396, 0.065477317, 0.0, 1.570796327, 0.0, 2.35619449]
    width: 0.014
  - name: g1
    arm: left
    pose: [0.054393396, -0.064085504, 0.0, -1.570796327, 0.0, 2.35619449]
    width: 0.014
- name: top
  mesh: meshes/top.stl
  initial: &id001 [0.576050019, 0.0, 0.607950009, 3.141592654, 0.0, 1.570796327]
  goal: *id001
  grasps: []
