# written by make_task; edit the assembled model instead
name: kit_round_table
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
- name: column
  mesh: meshes/column.stl
  initial: [0.385050014, -0.134950027, 0.649950018, 3.141592654, 0.0, 0.0]
  goal: [0.600050014, 0.0, 0.665950006, 3.141592654, 0.0, 0.0]
  grasps:
  - name: g0
    arm: any
    pose: [2.411e-06, -5.82e-06, -0.035000003, 1.963495539, -1.570796327, 0.0]
    width: 0.039657795
  - name: g1
    arm: any
    pose: [6.2798e-05, -4.8187e-05, -0.035000003, 2.487094076, -1.570796312, 0.0]
    width: 0.039657794
  - name: g2
    arm: any
    pose: [1.0554e-05, 8.0163e-05, -0.035000003, 1.43989686, -1.570796327, 0.0]
    width: 0.039657795
  - name: g3
    arm: any
    pose: [-0.000121183, 1.5954e-05, -0.035000003, -0.130899466, -1.570796327, 0.0]
    width: 0.039657795
- name: foot
  mesh: meshes/foot.stl
  initial: [0.405050014, 0.025049973, 0.624950016, 3.141592654, 0.0, 0.0]
  goal: [0.600050014, 0.0, 0.740950009, 3.141592654, 0.0, 0.0]
  grasps:
  - name: g0
    arm: any
    pose: [9.4299e-05, 0.00017642, -0.01, 1.079922484, -1.570796327, 0.0]
    width: 0.079614778
  - name: g1
    arm: any
    pose: [7.1056e-05, -0.000234241, -0.01, -1.276271923, -1.570796327, 0.0]
    width: 0.079614779
  - name: g2
    arm: any
    pose: [0.000286658, 0.000153222, -0.01, 0.490873842, -1.570796327, 0.0]
    width: 0.079614778
  - name: g3
    arm: any
    pose: [-0.000267386, 0.000219438, -0.01, 2.454369073, -1.570796327, 0.0]
    width: 0.079614777
- name: top
  mesh: meshes/top.stl
  initial: &id001 [0.600050014, 0.0, 0.607950009, 3.141592654, 0.0, 0.0]
  goal: *id001
  grasps: []
