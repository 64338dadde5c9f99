# A 6 x 4.5 m room with two drop-offs: a 0.5 m loading-dock edge across the east end and a
# 0.15 m step down in the north-west corner. Only the IR cliff sensors can see them coming.
format_version: 1
name: ledge
description: "6 x 4.5 m room with a 0.5 m dock edge and a 0.15 m step down"
room:
  polygon_m: [[0, 0], [6, 0], [6, 4.5], [0, 4.5]]
  height_m: 2.8
  walls: [concrete, brick, concrete, plaster]
  floor: tiles
  ceiling: ceiling
ledges:
  - {name: dock, polygon_m: [[4.6, 0], [6, 0], [6, 4.5], [4.6, 4.5]], drop_m: 0.5, surface: concrete}
  - {name: step, polygon_m: [[0, 3.4], [1.4, 3.4], [1.4, 4.5], [0, 4.5]], drop_m: 0.15, surface: concrete}
boxes:
  - {name: crate_1, center_m: [2.4, 0.5], size_m: [0.6, 0.6, 0.6], surface: wood}
  - {name: crate_2, center_m: [3.0, 3.6], size_m: [0.5, 0.7, 0.5], yaw_deg: 25, surface: cardboard}
cylinders:
  - {name: drum, center_m: [1.2, 1.8], radius_m: 0.25, height_m: 0.8, surface: metal}
start: {x_m: 1.0, y_m: 0.9, yaw_deg: 0}
