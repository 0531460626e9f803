parts:
- name: shelf
  mesh: shelf.stl
  pose:
  - 0.0
  - 0.0
  - 0.008
  - 0.0
  - 0.0
  - 0.0
- name: leg_1
  mesh: leg_1.stl
  pose:
  - 0.1
  - 0.1
  - 0.086
  - 0.0
  - 0.0
  - 0.0
- name: leg_2
  mesh: leg_2.stl
  pose:
  - 0.1
  - -0.1
  - 0.086
  - 0.0
  - 0.0
  - 0.0
- name: leg_3
  mesh: leg_3.stl
  pose:
  - -0.1
  - 0.1
  - 0.086
  - 0.0
  - 0.0
  - 0.0
- name: leg_4
  mesh: leg_4.stl
  pose:
  - -0.1
  - -0.1
  - 0.086
  - 0.0
  - 0.0
  - 0.0
- name: top
  mesh: top.stl
  pose:
  - 0.0
  - 0.0
  - 0.166
  - 0.0
  - 0.0
  - 0.0
  density: 750.0
