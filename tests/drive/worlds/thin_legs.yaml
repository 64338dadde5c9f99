# Development world of the perception tests: a 6 x 5 m room of tables and chairs on thin
# legs (radius 1.2-2 cm, steel and plain paint) on a plain floor, plaster walls.
format_version: 1
name: thin_legs
description: "6 x 5 m room of tables and chairs on thin legs (1.2-2 cm radius)"
surfaces:
  steel: {base: metal, color: [96, 104, 112], color2: [160, 168, 176]}
  top: {base: wood, color: [150, 110, 70], color2: [210, 170, 120]}
room:
  polygon_m: [[0, 0], [6, 0], [6, 5], [0, 5]]
  height_m: 2.6
  walls: [plaster, plain_white, plaster, plain_grey]
  floor: plain_grey
  ceiling: plain_white
boxes:
  - {name: table_0, center_m: [2.0, 1.2], size_m: [1.2, 0.7, 0.03], z_min_m: 0.72, surface: top}
  - {name: table_1, center_m: [4.3, 3.4], size_m: [0.9, 0.9, 0.03], z_min_m: 0.72, surface: top}
  - {name: table_2, center_m: [4.6, 1.3], size_m: [1.0, 0.6, 0.03], z_min_m: 0.72, surface: top}
  - {name: chair_0_seat, center_m: [2.0, 2.0], size_m: [0.42, 0.42, 0.04], z_min_m: 0.45, surface: top}
  - {name: chair_1_seat, center_m: [3.4, 3.5], size_m: [0.42, 0.42, 0.04], z_min_m: 0.45, surface: top}
  - {name: chair_2_seat, center_m: [1.3, 3.8], size_m: [0.42, 0.42, 0.04], z_min_m: 0.45, surface: top}
  - {name: chair_3_seat, center_m: [5.3, 2.4], size_m: [0.42, 0.42, 0.04], z_min_m: 0.45, surface: top}
cylinders:
  - {name: table_0_leg_0, center_m: [1.450, 0.900], radius_m: 0.02, height_m: 0.72, surface: steel}
  - {name: table_0_leg_1, center_m: [2.550, 0.900], radius_m: 0.02, height_m: 0.72, surface: steel}
  - {name: table_0_leg_2, center_m: [1.450, 1.500], radius_m: 0.02, height_m: 0.72, surface: steel}
  - {name: table_0_leg_3, center_m: [2.550, 1.500], radius_m: 0.02, height_m: 0.72, surface: steel}
  - {name: table_1_leg_0, center_m: [3.900, 3.000], radius_m: 0.015, height_m: 0.72, surface: plain_white}
  - {name: table_1_leg_1, center_m: [4.700, 3.000], radius_m: 0.015, height_m: 0.72, surface: plain_white}
  - {name: table_1_leg_2, center_m: [3.900, 3.800], radius_m: 0.015, height_m: 0.72, surface: plain_white}
  - {name: table_1_leg_3, center_m: [4.700, 3.800], radius_m: 0.015, height_m: 0.72, surface: plain_white}
  - {name: table_2_leg_0, center_m: [4.150, 1.050], radius_m: 0.018, height_m: 0.72, surface: steel}
  - {name: table_2_leg_1, center_m: [5.050, 1.050], radius_m: 0.018, height_m: 0.72, surface: steel}
  - {name: table_2_leg_2, center_m: [4.150, 1.550], radius_m: 0.018, height_m: 0.72, surface: steel}
  - {name: table_2_leg_3, center_m: [5.050, 1.550], radius_m: 0.018, height_m: 0.72, surface: steel}
  - {name: chair_0_leg_0, center_m: [1.810, 1.810], radius_m: 0.012, height_m: 0.45, surface: steel}
  - {name: chair_0_leg_1, center_m: [2.190, 1.810], radius_m: 0.012, height_m: 0.45, surface: steel}
  - {name: chair_0_leg_2, center_m: [1.810, 2.190], radius_m: 0.012, height_m: 0.45, surface: steel}
  - {name: chair_0_leg_3, center_m: [2.190, 2.190], radius_m: 0.012, height_m: 0.45, surface: steel}
  - {name: chair_1_leg_0, center_m: [3.210, 3.310], radius_m: 0.013, height_m: 0.45, surface: plain_blue}
  - {name: chair_1_leg_1, center_m: [3.590, 3.310], radius_m: 0.013, height_m: 0.45, surface: plain_blue}
  - {name: chair_1_leg_2, center_m: [3.210, 3.690], radius_m: 0.013, height_m: 0.45, surface: plain_blue}
  - {name: chair_1_leg_3, center_m: [3.590, 3.690], radius_m: 0.013, height_m: 0.45, surface: plain_blue}
  - {name: chair_2_leg_0, center_m: [1.110, 3.610], radius_m: 0.012, height_m: 0.45, surface: steel}
  - {name: chair_2_leg_1, center_m: [1.490, 3.610], radius_m: 0.012, height_m: 0.45, surface: steel}
  - {name: chair_2_leg_2, center_m: [1.110, 3.990], radius_m: 0.012, height_m: 0.45, surface: steel}
  - {name: chair_2_leg_3, center_m: [1.490, 3.990], radius_m: 0.012, height_m: 0.45, surface: steel}
  - {name: chair_3_leg_0, center_m: [5.110, 2.210], radius_m: 0.014, height_m: 0.45, surface: plain_white}
  - {name: chair_3_leg_1, center_m: [5.490, 2.210], radius_m: 0.014, height_m: 0.45, surface: plain_white}
  - {name: chair_3_leg_2, center_m: [5.110, 2.590], radius_m: 0.014, height_m: 0.45, surface: plain_white}
  - {name: chair_3_leg_3, center_m: [5.490, 2.590], radius_m: 0.014, height_m: 0.45, surface: plain_white}
start: {x_m: 0.8, y_m: 2.4, yaw_deg: 0}
