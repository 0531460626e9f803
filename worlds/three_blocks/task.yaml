name: three_blocks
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
parts:
- name: block_a
  mesh: meshes/block.stl
  initial:
  - 0.48
  - -0.3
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
- name: block_b
  mesh: meshes/block.stl
  initial:
  - 0.62
  - -0.28
  - 0.625
  - 0.0
  - 0.0
  - 0.0
  goal:
  - 0.58
  - 0.0
  - 0.675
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
- name: block_c
  mesh: meshes/block.stl
  initial:
  - 0.5
  - 0.3
  - 0.625
  - 0.0
  - 0.0
  - 0.0
  goal:
  - 0.58
  - 0.0
  - 0.725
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
