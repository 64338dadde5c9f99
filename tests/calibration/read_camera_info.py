"""Reads ROS camera_info YAML files with ROS's own parser and prints them as JSON.

Usage: /usr/bin/python3 read_camera_info.py FILE... > out.json
Exit code 2 when a file cannot be parsed.
"""
import json
import sys

import camera_calibration_parsers

out = []
for path in sys.argv[1:]:
    parsed = camera_calibration_parsers.readCalibration(path)
    if parsed is None:
        sys.stderr.write("camera_calibration_parsers could not parse %s\n" % path)
        sys.exit(2)
    name, info = parsed
    out.append({
        "camera_name": name,
        "width": info.width,
        "height": info.height,
        "distortion_model": info.distortion_model,
        "D": list(info.D),
        "K": list(info.K),
        "R": list(info.R),
        "P": list(info.P),
    })
json.dump(out, sys.stdout)
