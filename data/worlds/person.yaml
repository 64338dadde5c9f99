# A 6 x 5 m room where a person walks a loop around the middle, pausing at the corners. People
# keep clear of the rover (they wait while it is within 0.3 m of their next step).
format_version: 1
name: person
description: "6 x 5 m room with a person walking a loop around two boxes"
room:
  polygon_m: [[0, 0], [6, 0], [6, 5], [0, 5]]
  height_m: 2.6
  walls: [plaster, wallpaper, brick, plaster]
  floor: carpet
  ceiling: ceiling
boxes:
  - {name: box_1, center_m: [2.4, 2.5], size_m: [0.6, 0.5, 0.5], surface: cardboard}
  - {name: box_2, center_m: [3.8, 2.6], size_m: [0.5, 0.5, 0.7], yaw_deg: 30, surface: wood}
people:
  - name: walker
    path_m: [[1.0, 1.0], [5.0, 1.0], [5.0, 4.0], [1.0, 4.0]]
    speed_mps: 0.5
    pause_s: 2.0
    loop: true
start: {x_m: 1.0, y_m: 2.5, yaw_deg: 0}
