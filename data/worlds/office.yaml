# The default world: a cluttered 7 x 5 m office. Two desks on thin legs (the rover fits under
# their tops), a chair, a steel cabinet (it bends the compass field), a bookshelf, a square
# pillar, cardboard boxes, a bin and a potted plant.
format_version: 1
name: office
description: "Cluttered 7 x 5 m office with desks, chair, shelf, pillar, boxes, bin and plant"
surfaces:
  desk_top: {base: wood, color: [150, 110, 70], color2: [210, 170, 120]}
  steel: {base: metal, color: [96, 104, 112], color2: [160, 168, 176]}
  pot: {base: cardboard, color: [150, 74, 44], color2: [200, 110, 70]}
  leaves: {base: fabric, color: [40, 90, 40], color2: [90, 160, 70], scale: 2}
  seat: {base: fabric, color: [40, 40, 48], color2: [90, 90, 110]}
room:
  polygon_m: [[0, 0], [7, 0], [7, 5], [0, 5]]
  height_m: 2.7
  wall: plaster
  walls: [plaster, wallpaper, plaster, brick]
  floor: carpet
  ceiling: ceiling
boxes:
  - {name: desk_south, center_m: [1.6, 0.40], size_m: [1.4, 0.7, 0.03], z_min_m: 0.72, surface: desk_top}
  - {name: desk_east, center_m: [6.6, 2.6], size_m: [0.7, 1.6, 0.03], z_min_m: 0.72, surface: desk_top}
  - {name: chair_seat, center_m: [1.6, 1.12], size_m: [0.45, 0.45, 0.05], z_min_m: 0.43, surface: seat}
  - {name: chair_back, center_m: [1.6, 1.33], size_m: [0.45, 0.04, 0.42], z_min_m: 0.48, surface: seat}
  - {name: cabinet, center_m: [0.30, 4.55], size_m: [0.5, 0.8, 1.25], surface: steel}
  - {name: bookshelf, center_m: [3.2, 4.80], size_m: [1.4, 0.36, 1.8], surface: wood}
  - {name: pillar, center_m: [3.8, 2.4], size_m: [0.4, 0.4, 2.7], surface: concrete}
  - {name: box_1, center_m: [5.2, 1.0], size_m: [0.5, 0.4, 0.42], yaw_deg: 20, surface: cardboard}
  - {name: box_2, center_m: [2.4, 3.3], size_m: [0.6, 0.45, 0.35], yaw_deg: -15, surface: cardboard}
cylinders:
  - {name: desk_south_leg_1, center_m: [0.95, 0.10], radius_m: 0.025, height_m: 0.72, surface: steel}
  - {name: desk_south_leg_2, center_m: [2.25, 0.10], radius_m: 0.025, height_m: 0.72, surface: steel}
  - {name: desk_south_leg_3, center_m: [0.95, 0.70], radius_m: 0.025, height_m: 0.72, surface: steel}
  - {name: desk_south_leg_4, center_m: [2.25, 0.70], radius_m: 0.025, height_m: 0.72, surface: steel}
  - {name: desk_east_leg_1, center_m: [6.30, 1.85], radius_m: 0.025, height_m: 0.72, surface: steel}
  - {name: desk_east_leg_2, center_m: [6.90, 1.85], radius_m: 0.025, height_m: 0.72, surface: steel}
  - {name: desk_east_leg_3, center_m: [6.30, 3.35], radius_m: 0.025, height_m: 0.72, surface: steel}
  - {name: desk_east_leg_4, center_m: [6.90, 3.35], radius_m: 0.025, height_m: 0.72, surface: steel}
  - {name: chair_leg_1, center_m: [1.40, 0.92], radius_m: 0.015, height_m: 0.43, surface: steel}
  - {name: chair_leg_2, center_m: [1.80, 0.92], radius_m: 0.015, height_m: 0.43, surface: steel}
  - {name: chair_leg_3, center_m: [1.40, 1.32], radius_m: 0.015, height_m: 0.43, surface: steel}
  - {name: chair_leg_4, center_m: [1.80, 1.32], radius_m: 0.015, height_m: 0.43, surface: steel}
  - {name: bin, center_m: [5.9, 0.35], radius_m: 0.16, height_m: 0.38, surface: plastic}
  - {name: plant_pot, center_m: [0.45, 2.6], radius_m: 0.2, height_m: 0.42, surface: pot}
  - {name: plant, center_m: [0.45, 2.6], radius_m: 0.3, height_m: 0.6, z_min_m: 0.42, surface: leaves}
magnetic_disturbances:
  - {center_m: [0.30, 4.55], radius_m: 0.8, field_gauss: [0.08, -0.05]}
start: {x_m: 2.0, y_m: 2.2, yaw_deg: 0}
