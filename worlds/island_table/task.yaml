name: island_table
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
  - -1.0
  - -2.0
  - 0.0
  upper:
  - 2.6
  - 2.0
  - 1.6
surfaces:
- name: work_table
  lower:
  - 0.35
  - -0.7
  upper:
  - 1.25
  - 0.7
  z: 0.6
obstacles:
- name: floor
  mesh: meshes/floor.stl
  pose:
  - 0.8
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
- name: work_table
  mesh: meshes/work_table.stl
  pose:
  - 0.8
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
parts:
- name: block
  mesh: meshes/block.stl
  initial:
  - 0.48
  - -0.1
  - 0.625
  - 0.0
  - 0.0
  - 0.0
  goal:
  - 0.48
  - 0.1
  - 0.625
  - 0.0
  - 0.0
  - 0.0
  density: 600.0
  grasps:
  - name: top_y
    arm: any
    pose:
    - 0.0
    - 0.0
    - 0.01
    - -0.0
    - 1.570796306
    - 0.0
    width: 0.05
  - name: top_x
    arm: any
    pose:
    - 0.0
    - 0.0
    - 0.01
    - 1.570796327
    - 1.570796327
    - 0.0
    width: 0.05
