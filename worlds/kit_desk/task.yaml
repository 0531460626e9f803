# written by make_task; edit the assembled model instead
name: kit_desk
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
- name: modesty_panel
  mesh: meshes/modesty_panel.stl
  initial: [0.385050014, 0.045049973, 0.64995002, 3.141592654, 0.0, 0.0]
  goal: [0.690050014, 0.0, 0.677950002, 3.141592654, 0.0, 0.0]
  grasps:
  - name: g0
    arm: any
    pose: [0.0, -0.00123419, -0.035000004, -1.570796327, -1.570796327, 0.0]
    width: 0.012000002
  - name: g1
    arm: any
    pose: [0.0, 0.029205818, -0.035000004, 1.570796327, -1.570796327, 0.0]
    width: 0.012000002
  - name: g2
    arm: any
    pose: [0.0, -0.038997074, -0.035000004, 1.570796327, -1.570796327, 0.0]
    width: 0.012000002
  - name: g3
    arm: any
    pose: [0.0, 0.059406183, -0.035000004, -1.570796327, -1.570796327, 0.0]
    width: 0.012000002
- name: side_left
  mesh: meshes/side_left.stl
  initial: [0.485050014, -0.314950027, 0.719950013, 3.141592654, 0.0, 0.0]
  goal: [0.610050012, -0.189000003, 0.737950005, 3.141592654, 0.0, 0.0]
  grasps:
  - name: g0
    arm: any
    pose: [0.000231786, 0.0, -0.104999997, 3.141592654, -1.570796306, 0.0]
    width: 0.017999992
  - name: g1
    arm: any
    pose: [-0.029807964, 0.0, -0.104999997, 3.141592654, -1.570796306, 0.0]
    width: 0.017999992
  - name: g2
    arm: any
    pose: [0.031683297, 0.0, -0.104999997, 0.0, -1.570796306, 0.0]
    width: 0.017999992
  - name: g3
    arm: right
    pose: [0.061908872, 0.0, -0.104999997, 0.0, -1.570796306, 0.0]
    width: 0.017999992
- name: side_right
  mesh: meshes/side_right.stl
  initial: [0.485050014, 0.325049973, 0.719950013, 3.141592654, 0.0, 0.0]
  goal: [0.610050012, 0.189000003, 0.737950005, 3.141592654, 0.0, 0.0]
  grasps:
  - name: g0
    arm: any
    pose: [0.000231786, 0.0, -0.104999997, 3.141592654, -1.570796306, 0.0]
    width: 0.017999992
  - name: g1
    arm: any
    pose: [-0.029807964, 0.0, -0.104999997, 3.141592654, -1.570796306, 0.0]
    width: 0.017999992
  - name: g2
    arm: any
    pose: [0.031683297, 0.0, -0.104999997, 0.0, -1.570796306, 0.0]
    width: 0.017999992
  - name: g3
    arm: left
    pose: [0.061908872, 0.0, -0.104999997, 0.0, -1.570796306, 0.0]
    width: 0.017999992
- name: top
  mesh: meshes/top.stl
  initial: &id001 [0.600050014, 0.0, 0.608950011, 3.141592654, 0.0, 0.0]
  goal: *id001
  grasps: []
