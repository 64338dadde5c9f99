# A 5 x 4 m room whose east wall is painted a single plain colour: the stereo failure case of
# the paper (no texture, no disparity). The rover starts facing it; the ultrasound sensors have
# to catch it. Two cardboard boxes stand against the other walls.
format_version: 1
name: plain_wall
description: "5 x 4 m room with one plain painted wall (no texture) facing the start"
room:
  polygon_m: [[0, 0], [5, 0], [5, 4], [0, 4]]
  height_m: 2.5
  walls: [brick, plain_white, plaster, wallpaper]
  floor: wood
  ceiling: ceiling
boxes:
  - {name: box_west, center_m: [0.5, 3.4], size_m: [0.5, 0.5, 0.5], yaw_deg: 10, surface: cardboard}
  - {name: box_south, center_m: [2.5, 0.35], size_m: [0.6, 0.4, 0.45], surface: cardboard}
start: {x_m: 1.0, y_m: 2.0, yaw_deg: 0}
