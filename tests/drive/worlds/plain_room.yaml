# Development world of the perception tests: a 6 x 5 m room in which every surface is plain
# paint (walls, floor, ceiling, boxes): no texture at all, only the camera's sensor noise. The
# failure case of issue 15: a matcher that accepts noise matches sees obstacles everywhere.
format_version: 1
name: plain_room
description: "6 x 5 m room, plain painted walls, floor, ceiling and boxes"
room:
  polygon_m: [[0, 0], [6, 0], [6, 5], [0, 5]]
  height_m: 2.5
  wall: plain_white
  walls: [plain_white, plain_grey, plain_white, plain_blue]
  floor: plain_grey
  ceiling: plain_white
boxes:
  - {name: box_1, center_m: [4.2, 1.2], size_m: [0.5, 0.4, 0.45], yaw_deg: 20, surface: plain_blue}
  - {name: box_2, center_m: [2.0, 3.6], size_m: [0.6, 0.45, 0.4], yaw_deg: -10, surface: plain_white}
  - {name: cabinet, center_m: [5.6, 4.4], size_m: [0.6, 0.5, 1.2], surface: plain_grey}
  - {name: box_3, center_m: [1.2, 1.0], size_m: [0.4, 0.4, 0.5], surface: plain_grey}
  - {name: pillar, center_m: [3.4, 2.6], size_m: [0.35, 0.35, 2.5], surface: plain_white}
start: {x_m: 1.0, y_m: 2.5, yaw_deg: 0}
