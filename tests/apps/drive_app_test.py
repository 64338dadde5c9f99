#!/usr/bin/python3
"""End-to-end checks of svnav-drive (run by ctest, label apps).

    drive_app_test.py SVNAV_DRIVE SVLOG_READER WORKDIR CASE

CASE: dry_run_log | bad_args | sigint | replay | goal | goal_name | goal_unreachable |
      goal_in_wall
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import time


def run(exe, args, timeout=120):
    p = subprocess.run([exe] + args, capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


EXPECTED_PAIRS = 13  # left01..09, 11..14 in opencv-doc

SUMMARY_KEYS = ["mode", "dry_run", "end", "duration_s", "elapsed_s", "wall_s", "frames",
                "decisions", "distance_travelled_m", "odometry_distance_m", "collisions",
                "falls", "estops", "link_errors", "latency_ms", "log_frames_dropped"]


def read_log(reader, run_dir):
    out = subprocess.run(["/usr/bin/python3", reader, run_dir], capture_output=True, text=True,
                         check=True).stdout
    return json.loads(out)


def dry_run_log(exe, reader, work):
    d = os.path.join(work, "dry_run")
    shutil.rmtree(d, ignore_errors=True)
    code, out, err = run(exe, ["--sim", "office", "--duration", "3", "--dry-run", "--log", d,
                               "--annotate", os.path.join(work, "dry_run_annotate"),
                               "--status-period", "0.2"])
    check(code == 0, "exit %d: %s" % (code, err))
    check("svnav-drive: t=" in err, "no status line on stderr: " + err)
    summary = json.loads(out.strip().splitlines()[-1])
    with open(os.path.join(d, "summary.json")) as f:
        on_disk = json.load(f)
    check(summary == on_disk, "stdout summary differs from summary.json")
    for k in SUMMARY_KEYS:
        check(k in summary, "summary lacks " + k)
    check(summary["frames"] == 30, "frames %s" % summary["frames"])
    check(sum(summary["decisions"].values()) == 30, "decisions do not add up")
    check(summary["dry_run"] is True and summary["mode"] == "sim", "mode/dry_run")
    # Dry run: no DRIVE was sent, so the rover stayed put.
    check(summary["distance_travelled_m"] < 0.01, "dry run moved %s m" %
          summary["distance_travelled_m"])
    check(summary["collisions"] == 0 and summary["falls"] == 0, "collisions/falls")
    for k in ("p50", "p90", "p99", "max", "mean"):
        check(summary["latency_ms"][k] > 0, "latency " + k)
    check(len(os.listdir(os.path.join(work, "dry_run_annotate"))) == 30, "annotated PNGs")
    with open(os.path.join(d, "manifest.json")) as f:
        manifest = json.load(f)
    sim = manifest["sections"]["sim"]
    for k in ("mode", "world", "world_name", "world_yaml", "seed", "realism", "calibration",
              "camera", "physics_step_ns"):
        check(k in sim, "manifest sim section lacks " + k)
    # The real profile by default, driving with svnav's own calibration of the rendered rig.
    check(summary["realism"] == "real" and sim["realism"] == "real", "realism not real")
    calib = summary["calibration"]
    check(calib["calibrated"] and calib["depth_rms_rel_error_0_3m"] < 0.01 and
          calib["epipolar_rms_px"] < 0.5, "calibration %s" % calib)
    check(sim["mode"] == "sim" and sim["world_name"] == "office", "sim section values")
    check(manifest["config"]["matcher"]["num_disparities"] == 176, "config matcher")
    check(manifest["rig_yaml"], "manifest without rig")
    log = read_log(reader, d)
    check(log["closed_cleanly"], "log not closed cleanly")
    recs = log["records"]
    frames = [r for r in recs if r["type"] == "frame"]
    truth = [r for r in recs if r["type"] == "event" and r["name"] == "sim.truth"]
    check(len(frames) == 30 and len(truth) == 30, "frames %d truth %d" % (len(frames), len(truth)))
    for i, r in enumerate(recs):  # every frame record is followed by its truth event
        if r["type"] == "frame":
            t = recs[i + 1]
            check(t["type"] == "event" and t["code"] == 1000, "truth does not follow a frame")
            check(json.loads(t["text"])["sequence"] == r["sequence"], "truth sequence")
    check(frames[0]["disparity"]["codec"] == "png" and frames[0]["disparity"]["cv_type"] == 3,
          "disparity not a 16-bit PNG")
    check(frames[0]["left"]["cv_type"] == 16, "left image not BGR")
    check(any(r["type"] == "status" for r in recs), "no status records")
    check(any(r["type"] == "odometry" for r in recs), "no odometry records")
    # A second run into the same directory is refused, and nothing is overwritten.
    code, out, err = run(exe, ["--sim", "--duration", "1", "--log", d, "--quiet"])
    check(code != 0 and "error" in err, "reused log dir accepted: %d %s" % (code, err))
    with open(os.path.join(d, "summary.json")) as f:
        check(json.load(f) == on_disk, "summary.json overwritten")


def bad_args(exe, reader, work):
    cases = [
        ([], "choose a mode"),
        (["--sim", "no_such_world"], "no_such_world"),
        (["--sim", "--camera", "0,1"], "exclude each other"),
        (["--camera", "0,1"], "--calib"),
        (["--replay", "a.avi"], "--calib"),
        (["--sim", "--duration", "-1"], "--duration"),
        (["--sim", "--num-disparities", "64"], "band"),
        (["--sim", "--forward-pwm", "300"], "forward_pwm"),
        (["--sim", "--window", "4"], "window"),
        (["--sim", "--realism", "perfect"], "realism"),
        (["--sim", "--latency", "soon"], "--latency"),
        (["--sim", "--serial", "/dev/ttyUSB0,/dev/ttyUSB1"], "--serial"),
        (["--replay", "a.avi,b.avi", "--calib", "x.yaml"], "x.yaml"),
        (["--replay", "only_one", "--calib", "x.yaml"], "two comma-separated"),
        (["--sim", "--no-such-option"], "no-such-option"),
        (["--sim", "--goal", "abc"], "--topology FILE"),
        (["--sim", "--goal", "1,2,3"], "--goal expects X,Y"),
        (["--sim", "--goal", "1,nan"], "--goal expects X,Y"),
        (["--sim", "--goal", "1,2", "--explore"], "exclude each other"),
        (["--sim", "--goal", "1,2", "--goal-tolerance", "0"], "--goal-tolerance"),
        (["--sim", "office", "--goal"], "has none"),
        (["--replay", "a.avi,b.avi", "--calib", "x.yaml", "--goal", "1,2"], "--replay only"),
        (["--replay", "a.avi,b.avi", "--calib", "x.yaml", "--explore"], "--replay only"),
    ]
    # A real-robot run with a camera that does not exist (the rig from a short simulated run).
    d = os.path.join(work, "bad_args_rig")
    shutil.rmtree(d, ignore_errors=True)
    code, out, err = run(exe, ["--sim", "--duration", "0.3", "--log", d, "--quiet"])
    check(code == 0, "sim run for the rig: exit %d: %s" % (code, err))
    rig = os.path.join(d, "rig.yaml")
    cases += [
        (["--camera", "/dev/video97,/dev/video98", "--calib", rig, "--dry-run"], "video97"),
        (["--camera", "0,1", "--calib", rig], "--serial"),
        (["--replay", "nothing*.png,nothing*.png", "--calib", rig], "nothing"),
    ]
    for args, text in cases:
        code, out, err = run(exe, args + ["--quiet"])
        check(code != 0, "%s: exit code 0" % args)
        check(text.lower() in err.lower(), "%s: stderr does not mention %r: %s" % (args, text, err))
        check("Traceback" not in err and "terminate called" not in err, "%s crashed" % args)


def sigint(exe, reader, work):
    d = os.path.join(work, "sigint")
    shutil.rmtree(d, ignore_errors=True)
    p = subprocess.Popen([exe, "--sim", "corridor", "--duration", "240", "--log", d,
                          "--status-period", "0.5"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while time.time() < deadline and not os.path.exists(os.path.join(d, "manifest.json")):
        time.sleep(0.1)
    time.sleep(2.0)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    check(p.returncode == 0, "exit %d after SIGINT: %s" % (p.returncode, err))
    summary = json.loads(out.strip().splitlines()[-1])
    check(summary["end"] == "stop_requested", "end " + summary["end"])
    check(summary["frames"] > 0, "no frames before SIGINT")
    log = read_log(reader, d)
    check(log["closed_cleanly"], "log not closed cleanly after SIGINT")
    stops = [r for r in log["records"] if r["type"] == "event" and r["name"] == "session.stop"]
    check(stops and stops[-1]["text"] == "stop_requested", "no session.stop event")
    # The last STATUS the log holds shows the motors stopped (the STOP went out).
    status = [r for r in log["records"] if r["type"] == "status"]
    check(status and status[-1]["motor_pwm"] == [0, 0], "motors not stopped: %s" %
          (status[-1]["motor_pwm"] if status else None))


def replay(exe, reader, work):
    """Replays OpenCV's chessboard pairs (640x480 image sequences) as a recording, with the
    simulated rig a short --sim run writes into its log as rig.yaml."""
    d = os.path.join(work, "replay_rig_run")
    shutil.rmtree(d, ignore_errors=True)
    code, out, err = run(exe, ["--sim", "--duration", "0.3", "--log", d, "--quiet"])
    check(code == 0, "sim run for the rig: exit %d: %s" % (code, err))
    data = "/usr/share/doc/opencv-doc/examples/data"
    code, out, err = run(exe, ["--replay", data + "/left%02d.jpg," + data + "/right%02d.jpg",
                               "--calib", os.path.join(d, "rig.yaml"), "--quiet"])
    check(code == 0, "replay exit %d: %s" % (code, err))
    summary = json.loads(out.strip().splitlines()[-1])
    check(summary["end"] == "source_ended", "end " + summary["end"])
    check(summary["mode"] == "replay", "mode " + summary["mode"])
    check(summary["frames"] == EXPECTED_PAIRS, "frames %d" % summary["frames"])
    check(summary["collisions"] is None, "collisions in replay")


def goal(exe, reader, work):
    """A short goal run along the corridor: it ends when the goal is reached, with the goal
    fields in summary.json, map.png, and the goal events and map snapshots in the log."""
    d = os.path.join(work, "goal")
    shutil.rmtree(d, ignore_errors=True)
    code, out, err = run(exe, ["--sim", "corridor", "--goal", "2.0,0.9", "--duration", "40",
                               "--log", d, "--quiet"], timeout=600)
    check(code == 0, "goal run exit %d: %s" % (code, err))
    s = json.loads(out.strip().splitlines()[-1])
    check(s["end"] == "goal_reached" and s["goal_reached"] is True, "end %s" % s["end"])
    check(s["goal"] == [2.0, 0.9], "goal %s" % s["goal"])
    check(0 < s["time_to_goal_s"] < 40, "time_to_goal_s %s" % s["time_to_goal_s"])
    # 1.2 m from the start to the goal, ending within half the 0.3 m tolerance.
    check(1.0 < s["optimal_path_length_m"] < 1.2, "optimal %s" % s["optimal_path_length_m"])
    check(s["path_length_m"] > 0.9, "path length %s" % s["path_length_m"])
    for k in ("replans", "recoveries", "time_ratio", "path_ratio", "planning_ms"):
        check(k in s, "summary lacks " + k)
    check(s["collisions"] == 0 and s["falls"] == 0, "collisions/falls")
    check(os.path.getsize(os.path.join(d, "map.png")) > 1000, "no map.png")
    log = read_log(reader, d)
    names = [r["name"] for r in log["records"] if r["type"] == "event"]
    for n in ("goal.set", "nav.plan", "goal.end", "map.snapshot"):
        check(n in names, "log has no %s event" % n)
    snap = [r for r in log["records"] if r["type"] == "event" and r["name"] == "map.snapshot"]
    body = json.loads(snap[-1]["text"])
    check(body["format"] == "svnav.map_snapshot" and body["version"] == 1, "snapshot format")
    cells = 0
    num = ""
    for ch in body["cells"]:
        if ch.isdigit():
            num += ch
        else:
            check(ch in "fuio", "snapshot class %r" % ch)
            cells += int(num)
            num = ""
    check(cells == body["rows"] * body["cols"], "snapshot cells %d" % cells)


def write_topology(path):
    """A topology.json of two places (svnav-reconstruct's format, names optional)."""
    with open(path, "w") as f:
        json.dump({"format": "svnav.topology", "version": 1, "frame": "world",
                   "resolution_m": 0.05, "robot_radius_m": 0.15,
                   "places": [{"id": 0, "name": "end_1", "kind": "end", "x_m": 0.8, "y_m": 0.9,
                               "free_radius_m": 0.4, "degree": 1},
                              {"id": 1, "name": "end_2", "kind": "end", "x_m": 2.0, "y_m": 0.9,
                               "free_radius_m": 0.4, "degree": 1}],
                   "links": [{"from": 0, "to": 1, "length_m": 1.2, "min_free_radius_m": 0.4}]},
                  f)


def goal_name(exe, reader, work):
    """--goal NAME drives to a place of --topology's map; unknown names list the known ones."""
    os.makedirs(work, exist_ok=True)
    topo = os.path.join(work, "topology.json")
    write_topology(topo)
    for args, text in [
            (["--sim", "corridor", "--goal", "kitchen", "--topology", topo],
             "places: end_1, end_2"),
            (["--sim", "corridor", "--goal", "end_1", "--topology", topo + ".missing"],
             "cannot read"),
            (["--sim", "corridor", "--goal", "end_1"], "--topology FILE"),
            (["--sim", "corridor", "--goal", "1,2", "--topology", topo], "--goal NAME"),
    ]:
        code, out, err = run(exe, args + ["--quiet"])
        check(code not in (0, 4, 5, 6), "%s: exit code %d" % (args, code))
        check(text.lower() in err.lower(), "%s: stderr does not mention %r: %s" % (args, text, err))
    for name in ("end_2", "1"):  # by name and by id
        code, out, err = run(exe, ["--sim", "corridor", "--goal", name, "--topology", topo,
                                   "--duration", "0.5", "--quiet"])
        check(code == 6, "--goal %s: exit %d (expected 6: not reached in 0.5 s): %s" %
              (name, code, err))
        s = json.loads(out.strip().splitlines()[-1])
        check(s["goal"] == [2.0, 0.9], "--goal %s resolved to %s" % (name, s["goal"]))


def closet():
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "drive", "worlds",
                        "closet.yaml")


def unreachable_run(exe, goal_xy, duration, proof_text):
    code, out, err = run(exe, ["--sim", closet(), "--goal", goal_xy, "--duration",
                               str(duration), "--quiet"], timeout=900)
    check(code == 4, "closet goal %s: exit %d (expected 4, unreachable): %s" % (goal_xy, code, err))
    check("unreachable" in err and proof_text in err, "closet goal %s: stderr %s" % (goal_xy, err))
    s = json.loads(out.strip().splitlines()[-1])
    check(s["end"] == "goal_unreachable", "end %s" % s["end"])
    check(s["goal_reached"] is False, "goal_reached %s" % s["goal_reached"])
    check(s["collisions"] == 0, "collisions %s" % s["collisions"])
    return s


def goal_unreachable(exe, reader, work):
    """A goal outside the closed room ends unreachable (exit 4, no_path) well before
    --duration: the room's walls, seen from several viewpoints, close every way."""
    s = unreachable_run(exe, "4.0,1.2", 120, "no_path")
    check(s["elapsed_s"] < 100, "proof took %s s" % s["elapsed_s"])


def goal_in_wall(exe, reader, work):
    """A goal inside the closet's east wall ends unreachable (exit 4, goal_blocked) quickly."""
    s = unreachable_run(exe, "2.42,1.2", 60, "goal_blocked")
    check(s["elapsed_s"] < 30, "proof took %s s" % s["elapsed_s"])


def main():
    exe, reader, work, case = sys.argv[1:5]
    os.makedirs(work, exist_ok=True)
    {"dry_run_log": dry_run_log, "bad_args": bad_args, "sigint": sigint, "replay": replay,
     "goal": goal, "goal_name": goal_name, "goal_unreachable": goal_unreachable,
     "goal_in_wall": goal_in_wall}[case](exe, reader, work)
    print("ok", case)


if __name__ == "__main__":
    main()
