# A closed 2.4 x 2.4 m room (textured walls, nothing inside): a goal outside it is unreachable,
# which the online map can prove once the four walls are seen (goal-navigation tests).
format_version: 1
name: closet
description: "Closed 2.4 x 2.4 m room, goal outside"
room:
  polygon_m: [[0, 0], [2.4, 0], [2.4, 2.4], [0, 2.4]]
  height_m: 2.5
  wall: brick
  walls: [brick, wallpaper, brick, wallpaper]
  floor: tiles
  ceiling: ceiling
start: {x_m: 1.2, y_m: 1.2, yaw_deg: 0}
goal: {x_m: 4.0, y_m: 1.2}
