# An empty L-shaped corridor, 1.8 m wide: 10 m east, then 4.2 m north. Textured walls,
# tiled floor, wooden doors at both ends. Nothing in the way but the walls.
format_version: 1
name: corridor
description: "Empty L-shaped corridor, 1.8 m wide, 10 m + 4.2 m long"
surfaces:
  door: {base: wood, color: [120, 84, 52], color2: [176, 130, 86]}
room:
  polygon_m: [[0, 0], [10, 0], [10, 6], [8.2, 6], [8.2, 1.8], [0, 1.8]]
  height_m: 2.6
  wall: wallpaper
  walls: [wallpaper, brick, door, wallpaper, plaster, door]
  floor: tiles
  ceiling: ceiling
start: {x_m: 0.8, y_m: 0.9, yaw_deg: 0}
