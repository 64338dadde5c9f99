#!/usr/bin/python3
"""Command-line tests of svnav-reconstruct and svnav-bench map on a short simulated run.

reconstruct_cli.py CASE --reconstruct EXE --bench EXE --make-run EXE --work DIR
CASE is one of: make-run, reconstruct, score, interop, map-yaml, errors, truncated, interrupt,
golden, golden-update, target-wander, target-drive (the last needs --drive EXE).
"""
import argparse
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kw)


def check(cond, what):
    if not cond:
        print("FAILED:", what)
        sys.exit(1)
    print("ok:", what)


def case_make_run(t):
    run_dir = os.path.join(t["work"], "run")
    shutil.rmtree(t["work"], ignore_errors=True)
    os.makedirs(t["work"])
    # 30 s of sonar-driven wandering in the office, frames at 2 Hz, STATUS (sonar) at 20 Hz.
    p = run([t["make_run"], run_dir, "30", "2", "wander", "office"])
    print(p.stdout, p.stderr)
    check(p.returncode == 0, "make_sim_run wrote the run")


def copy_run(src, dst, copy_records=False):
    """A copy of run directory src whose records file is a symbolic link unless copy_records
    (runs are tens of MB)."""
    shutil.rmtree(dst, ignore_errors=True)
    os.makedirs(dst)
    for name in os.listdir(src):
        if name == "records.svlog" and not copy_records:
            os.symlink(os.path.join(src, name), os.path.join(dst, name))
        else:
            shutil.copy(os.path.join(src, name), os.path.join(dst, name))


def reconstruct(t, run_dir, out_dir, *extra):
    return run([t["reconstruct"], run_dir, "-o", out_dir, *extra])


def case_reconstruct(t):
    run_dir, out_dir = os.path.join(t["work"], "run"), os.path.join(t["work"], "out")
    shutil.rmtree(out_dir, ignore_errors=True)
    p = reconstruct(t, run_dir, out_dir, "--pose-correction")
    print(p.stdout, p.stderr)
    check(p.returncode == 0, "svnav-reconstruct exits 0")
    check("\r" not in p.stdout and "[#" not in p.stdout, "no progress bar when stdout is a pipe")
    for name in ["cloud.ply", "cloud.pcd", "cloud.png", "map.pgm", "map.yaml", "map.png",
                 "map_fused.pgm", "map_fused.yaml", "topology.json", "report.json"]:
        check(os.path.getsize(os.path.join(out_dir, name)) > 0, name + " written")
    check(not [f for f in os.listdir(out_dir) if f.endswith(".tmp")], "no temporary files left")
    r = json.load(open(os.path.join(out_dir, "report.json")))
    print(json.dumps(r["timing_ms"], indent=1))
    check(r["frames_read"] == 60 and r["frames_3d"] == 60, "60 frames read and reconstructed")
    check(r["status_records_read"] == 600, "600 STATUS records read")
    check(r["log"]["truncated_records_skipped"] == 0 and r["log"]["closed_cleanly"],
          "clean log reported as clean")
    check(r["map2d"]["sonar_source"] == "status" and r["map2d"]["sonar_updates"] == 600,
          "2D map from the 600 STATUS records")
    pts = r["points"]
    check(pts["valid_disparities"] >= pts["in_range"] >= pts["after_clusters"]
          >= pts["after_outliers"] > 0, "points shrink through the filters")
    check(0 < pts["merged_voxels"] < pts["after_outliers"], "voxel merge reduces the points")
    for key in ["cloud_per_frame", "map2d_per_sonar_reading", "map2d_per_frame_of_3_readings",
                "map2d_per_stereo_frame"]:
        s = r["timing_ms"][key]
        check(s["count"] > 0 and 0 < s["median"] <= s["p95"], key + " timing has median <= p95")
    for key in ["cloud_ply", "cloud_pcd", "cloud_png", "map_yaml", "map_pgm", "map_png", "topology",
                "report"]:
        check(os.path.exists(r["outputs"][key]), "report lists " + key)
    # The topological map (docs/reconstruction.md, topology.json): places with names, links with
    # their skeleton paths; report and stdout count the same.
    topo = json.load(open(os.path.join(out_dir, "topology.json")))
    check(topo["format"] == "svnav.topology" and topo["version"] == 1, "topology.json format 1")
    names = [p["name"] for p in topo["places"]]
    check(len(names) == len(set(names)) == r["topology"]["places"] >= 2,
          "topology: %d places with unique names, as the report says" % len(names))
    ids = {p["id"] for p in topo["places"]}
    check(all(l["from"] in ids and l["to"] in ids and len(l["path_m"]) >= 2
              and l["length_m"] > 0 for l in topo["links"]), "topology links join places")
    check(len(topo["links"]) == r["topology"]["links"], "report counts the links")
    check("topology: %d places" % len(names) in p.stdout, "stdout counts the places")
    without = os.path.join(t["work"], "out-no-topology")
    shutil.rmtree(without, ignore_errors=True)
    q = reconstruct(t, run_dir, without, "--no-cloud", "--no-topology")
    check(q.returncode == 0 and not os.path.exists(os.path.join(without, "topology.json"))
          and os.path.exists(os.path.join(without, "map.png")),
          "--no-topology: map.png without topology.json")
    check(r["map2d"]["stereo_obstacle_cells"] > 0, "stereo obstacle layer has cells")
    pc = r["pose_correction"]
    err = pc["error_vs_truth"]
    print(json.dumps({k: pc[k] for k in ["frames", "accepted", "moved", "error_vs_truth"]}))
    check(err["logged"]["position_m"]["count"] == 60 and err["used"]["position_m"]["count"] == 60,
          "odometry and used pose errors against sim.truth reported")
    check(0 < err["logged"]["final_position_m"] < 0.5, "the odometry drifts, but not wildly")
    # The pose correction (--pose-correction): statistics in the report, its own timing, and it
    # does not take the poses farther from the truth than the odometry on this run.
    check(pc["enabled"] and pc["frames"] == 60 and 0 <= pc["moved"] <= pc["accepted"] <= 60
          and pc["map_cells"] > 0, "pose correction statistics reported")
    check(r["timing_ms"]["pose_correction_per_frame"]["count"] == 60,
          "pose correction timed as its own stage")
    check(err["used"]["position_m"]["mean"] <= err["logged"]["position_m"]["mean"] + 0.005,
          "corrected poses not worse than the odometry")
    pcc = pc
    # By default (and with --no-pose-correction) the logged poses are used.
    plain_dir = os.path.join(t["work"], "out-plain")
    for flags in [(), ("--no-pose-correction",)]:
        shutil.rmtree(plain_dir, ignore_errors=True)
        p = reconstruct(t, run_dir, plain_dir, *flags)
        check(p.returncode == 0, "svnav-reconstruct %s exits 0" % " ".join(flags))
        rp = json.load(open(os.path.join(plain_dir, "report.json")))["pose_correction"]
        check(not rp["enabled"] and rp["error_vs_truth"]["used"] == rp["error_vs_truth"]["logged"],
              "%s: the logged poses" % (" ".join(flags) or "default"))
    # Corrections are bounded by the search window limits (0.3 m, 12 deg per frame).
    check(pcc["step_m"] is None or pcc["step_m"]["max"] <= 0.31, "bounded correction steps")


def bench_map(t, run_dir, out_dir):
    """svnav-bench map RUN_DIR OUT_DIR: checks the exit code, returns the parsed score."""
    p = run([t["bench"], "map", run_dir, out_dir])
    print(p.stdout, p.stderr)
    check(p.returncode == 0, "svnav-bench map exits 0")
    return json.loads(p.stdout)


def case_score(t):
    run_dir, out_dir = os.path.join(t["work"], "run"), os.path.join(t["work"], "out")
    s = bench_map(t, run_dir, out_dir)
    near = s["cloud"]["near"]
    # The run is simulated under the real profile (docs/simulation.md). Measured on it: 4359
    # points within 1 m at a median of 2.18 cm, sonar IoU 0.34, fused 0.49 (under ideal 119679
    # points at 0.08 cm, 0.58 and 0.73): the real camera's plain walls leave the matcher few
    # confident pixels, and the sonar misses smooth walls at glancing angles. Floors below the
    # real values; the 2 cm target is not met under real.
    check(near["points"] > 1000, "enough points within 1 m of the camera")
    check(near["median_distance_m"] <= 0.03, "median distance to the true surface <= 3 cm")
    sonar, fused = s["map2d"]["mapped_part"]["tolerance_1"]["iou"], s["map2d_fused"]["mapped_part"]["tolerance_1"]["iou"]
    print("2D occupied-cell IoU over the mapped floor plan: sonar %.3f, sonar + stereo %.3f "
          "(target 0.8 on paper-length runs; this 30 s run: see docs/reconstruction.md)"
          % (sonar, fused))
    check(sonar >= 0.3, "sonar map IoU >= 0.3")
    check(fused >= 0.45 and fused > sonar + 0.1, "the stereo layer raises the IoU to >= 0.45")
    # Under the real profile the fused map has more false positives than the sonar map (48
    # against 34 on this run) but many more true ones (159 against 92): its precision is not
    # lower (0.77 against 0.73). Under ideal the stereo floor cleared sonar false positives.
    def precision(m):
        return m["mapped_part"]["tolerance_1"]["precision"]
    check(precision(s["map2d_fused"]) >= precision(s["map2d"]),
          "the stereo layer does not lower the precision (TP / (TP + FP)) of the mapped part")
    check(s["map2d"]["whole_plan"]["tolerance_1"]["iou"] <= sonar, "whole-floor-plan IoU is not above it")


def case_interop(t):
    out_dir = os.path.join(t["work"], "out")
    r = json.load(open(os.path.join(out_dir, "report.json")))
    n = r["points"]["merged_voxels"]
    try:
        import open3d  # noqa: F401
    except ImportError:
        print("SKIPPED: python3-open3d is not installed (scripts/install-deps.sh); "
              "Open3D interop not tested")
        return
    code = ("import open3d as o3d, numpy as np, sys\n"
            "for f in sys.argv[1:]:\n"
            "    c = o3d.io.read_point_cloud(f)\n"
            "    p, col = np.asarray(c.points), np.asarray(c.colors)\n"
            "    print(f, len(p), len(col), float(col.mean()))\n")
    p = run(["/usr/bin/python3", "-c", code, os.path.join(out_dir, "cloud.ply"),
             os.path.join(out_dir, "cloud.pcd")])
    print(p.stdout, p.stderr)
    check(p.returncode == 0, "Open3D reads both files")
    lines = [l.split() for l in p.stdout.strip().splitlines()]
    for f, points, colours, mean in lines:
        check(int(points) == n and int(colours) == n, f + ": Open3D sees %d points with colour" % n)
        check(0.05 < float(mean) < 0.95, f + ": colours are not all black or white")


def case_map_yaml(t):
    out_dir = os.path.join(t["work"], "out")
    lines = [l for l in open(os.path.join(out_dir, "map.yaml")).read().splitlines() if l.strip()]
    keys = [l.split(":", 1)[0].strip() for l in lines if not l.startswith("#")]
    required = ["image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"]
    for k in required:
        check(k in keys, "map.yaml has key " + k)
    check(set(keys) <= set(required + ["mode"]), "map.yaml has only map_server keys: %s" % keys)
    vals = dict(l.split(":", 1) for l in lines if not l.startswith("#"))
    check(vals["image"].strip() == "map.pgm", "image is the relative PGM name")
    check(abs(float(vals["resolution"]) - 0.05) < 1e-9, "resolution 0.05")
    origin = json.loads(vals["origin"])
    check(len(origin) == 3, "origin is [x, y, yaw]")
    with open(os.path.join(out_dir, "map.pgm"), "rb") as f:
        check(f.read(2) == b"P5", "map.pgm is a binary PGM")


def case_errors(t):
    work = t["work"]
    run_dir = os.path.join(work, "run")
    out = os.path.join(work, "out-err")

    def fails(args, text, what):
        p = reconstruct(t, *args)
        print(p.stderr.strip())
        check(p.returncode != 0 and text in p.stderr, what)
        check(not os.path.exists(os.path.join(out, "report.json")), what + ": nothing written")

    fails([os.path.join(work, "nope"), out], "does not exist", "missing run directory")
    plain = os.path.join(work, "plain-dir")
    os.makedirs(plain, exist_ok=True)
    fails([plain, out], "not a svnav run directory", "directory without a manifest")
    garbled = os.path.join(work, "garbled")
    copy_run(run_dir, garbled)
    with open(os.path.join(garbled, "manifest.json"), "w") as f:
        f.write('{"format": "svnav-runlog", "format_ver')
    fails([garbled, out], "manifest.json", "unreadable manifest")
    nocal = os.path.join(work, "nocal")
    copy_run(run_dir, nocal)
    m = json.load(open(os.path.join(nocal, "manifest.json")))
    m["rig_yaml"], m["rig_file"] = None, None
    json.dump(m, open(os.path.join(nocal, "manifest.json"), "w"))
    os.remove(os.path.join(nocal, "rig.yaml"))
    fails([nocal, out], "no stereo calibration", "run without calibration")
    p = reconstruct(t, nocal, out, "--no-cloud")
    check(p.returncode == 0 and os.path.exists(os.path.join(out, "map.yaml"))
          and not os.path.exists(os.path.join(out, "cloud.ply")),
          "--no-cloud builds the 2D map of a run without calibration")
    shutil.rmtree(out)
    fails([run_dir, out, "--voxel", "0"], "voxel_size_m", "bad parameter named")
    fails([run_dir, out, "--stereo-miss", "0.5"], "PointLayerParams.log_odds_miss",
          "bad stereo layer parameter named")
    fails([run_dir, out, "--sonar-update-distance", "-1"],
          "RunReconstructionParams.sonar_update_distance_m", "negative sonar update distance")
    # The scorer needs a simulated run.
    real = os.path.join(work, "not-sim")
    copy_run(run_dir, real)
    m = json.load(open(os.path.join(real, "manifest.json")))
    del m["sections"]["sim"]
    json.dump(m, open(os.path.join(real, "manifest.json"), "w"))
    p = run([t["bench"], "map", real, out])
    print(p.stderr.strip())
    check(p.returncode != 0 and "not a simulated run" in p.stderr,
          "svnav-bench map refuses a run without ground truth")
    fails([run_dir, out, "--pose", "gps"], "--pose", "bad pose source named")
    fails([run_dir, out, "--match-min-overlap", "2"],
          "PoseCorrectionParams.min_overlap", "bad pose correction parameter named")


def case_truncated(t):
    work = t["work"]
    cut = os.path.join(work, "cut")
    copy_run(os.path.join(work, "run"), cut, copy_records=True)
    records = os.path.join(cut, "records.svlog")
    size = os.path.getsize(records)
    os.truncate(records, size - 60000)  # end record, last truth event and part of a frame
    out = os.path.join(work, "out-cut")
    shutil.rmtree(out, ignore_errors=True)
    p = reconstruct(t, cut, out)
    print(p.stdout, p.stderr)
    check(p.returncode == 0, "a truncated log is reconstructed")
    check("truncated" in p.stderr, "the truncation is reported on stderr")
    r = json.load(open(os.path.join(out, "report.json")))
    check(r["log"]["truncated_records_skipped"] == 1 and r["log"]["tail"] is not None,
          "report.json records the damaged tail")
    check(not r["log"]["closed_cleanly"], "report.json says the log was not closed")
    check(55 <= r["frames_read"] < 60, "frames up to the last complete record (%d)"
          % r["frames_read"])
    check(r["frames_3d"] == r["frames_read"], "every complete frame is reconstructed")
    # Nothing but the file header left: an empty cloud, no map, still a report.
    os.truncate(records, 16)
    shutil.rmtree(out)
    p = reconstruct(t, cut, out)
    print(p.stdout, p.stderr)
    r = json.load(open(os.path.join(out, "report.json")))
    check(p.returncode == 0 and r["frames_read"] == 0 and r["points"]["merged_voxels"] == 0,
          "a log without records gives an empty cloud and a report")
    check(not os.path.exists(os.path.join(out, "map.yaml")) and "no 2D map" in p.stderr,
          "no map without sonar readings, and a warning")
    p = reconstruct(t, cut, records)
    check(p.returncode == 1 and "not a directory" in p.stderr, "an output path that is a file")


def case_interrupt(t):
    """Ctrl-C while the frames are being processed: sent only after the progress bar (shown on a
    terminal, so the tool runs on a pseudo-terminal here) reported a frame done and before it
    reported the last, so the signal handler was installed and the run not finished; the tool
    must then stop at a later frame short of the last, exit 130 and write nothing."""
    import pty
    import re
    work = t["work"]
    out = os.path.join(work, "out-int")
    shutil.rmtree(out, ignore_errors=True)
    master, slave = pty.openpty()
    p = subprocess.Popen([t["reconstruct"], os.path.join(work, "run"), "-o", out,
                          "--outlier-removal"], stdout=slave, stderr=subprocess.PIPE, text=True)
    os.close(slave)
    seen, text, deadline = None, "", time.time() + 120
    while seen is None and time.time() < deadline:
        try:
            chunk = os.read(master, 4096).decode(errors="replace")
        except OSError:  # the tool closed the terminal: it ended before a frame was reported
            break
        if not chunk:
            break
        text += chunk
        done = [int(d) for d, total in re.findall(r"(\d+)/(\d+) frames", text)
                if int(total) == 60]
        if done and 1 <= done[-1] <= 50:
            seen = done[-1]
            p.send_signal(signal.SIGINT)
    check(seen is not None, "the progress bar reported frames 1..50 of 60 before the signal "
          "(%r)" % text[-200:])
    stderr = p.communicate(timeout=120)[1]
    os.close(master)
    print(stderr, "exit code", p.returncode, "signal after frame", seen)
    check(p.returncode == 130, "Ctrl-C during processing exits 130 (got %d)" % p.returncode)
    m = re.search(r"interrupted at frame (\d+) of (\d+); no output written", stderr)
    check(m is not None, "the tool says where it was interrupted")
    stopped, total = int(m.group(1)), int(m.group(2))
    check(total == 60 and seen <= stopped < 60,
          "stopped at frame %d: after the frame reported before the signal (%d), before the "
          "last" % (stopped, seen))
    check(not os.path.exists(out) or not os.listdir(out), "nothing written after Ctrl-C")


GOLDEN = os.path.join(os.path.dirname(os.path.abspath(__file__)), "reconstruct_golden.json")


def golden_outputs(t, update):
    """Runs every case of reconstruct_golden.json on its fixture run; yields (case, file,
    expected sha256, actual sha256 or None when the file is missing)."""
    doc = json.load(open(GOLDEN))
    runs = {}
    for case in doc["cases"]:
        name = case["run"]
        if name not in runs:
            if doc["runs"][name] == ["30", "2", "wander", "office"]:
                runs[name] = os.path.join(t["work"], "run")  # the make-run fixture
            else:
                runs[name] = os.path.join(t["work"], "golden", "run-" + name)
                shutil.rmtree(runs[name], ignore_errors=True)
                p = run([t["make_run"], runs[name], *doc["runs"][name]])
                check(p.returncode == 0, "make_sim_run %s" % " ".join(doc["runs"][name]))
        out = os.path.join(t["work"], "golden", "out-" + case["name"])
        shutil.rmtree(out, ignore_errors=True)
        p = reconstruct(t, runs[name], out, *case["args"])
        check(p.returncode == 0, "%s: svnav-reconstruct %s exits 0" % (case["name"],
                                                                        " ".join(case["args"])))
        for f, expected in case["sha256"].items():
            path = os.path.join(out, f)
            actual = hashlib.sha256(open(path, "rb").read()).hexdigest() \
                if os.path.exists(path) else None
            if update:
                case["sha256"][f] = actual
            yield case["name"], f, expected, actual
    if update:
        json.dump(doc, open(GOLDEN, "w"), indent=1)
        open(GOLDEN, "a").write("\n")


def case_golden(t):
    """The maps and the cloud are byte-identical to those the app wrote before the
    reconstruction moved into the library (reconstruct_golden.json says how they were made)."""
    for name, f, expected, actual in golden_outputs(t, update=False):
        check(actual == expected, "%s: %s byte-identical to the golden output (sha256 %s, got %s)"
              % (name, f, expected[:12], actual[:12] if actual else "no file"))


def case_golden_update(t):
    """Rewrites reconstruct_golden.json from the current build: only after a deliberate change
    of the outputs, named in the commit."""
    for name, f, expected, actual in golden_outputs(t, update=True):
        print("%s %s: %s -> %s" % (name, f, expected[:12], actual[:12] if actual else None))


def score_against_target(t, run_dir, out_dir):
    """svnav-reconstruct with its defaults, then svnav-bench map: the issue's accuracy targets
    (3D median <= 2 cm within 1 m of the camera, fused 2D IoU >= 0.8 over the mapped part)."""
    shutil.rmtree(out_dir, ignore_errors=True)
    p = reconstruct(t, run_dir, out_dir)
    check(p.returncode == 0, "svnav-reconstruct exits 0")
    s = bench_map(t, run_dir, out_dir)
    near, fused = s["cloud"]["near"], s["map2d_fused"]["mapped_part"]["tolerance_1"]
    print("3D median %.4f m over %d points within 1 m; fused 2D IoU %.3f (TP %d FP %d FN %d), "
          "sonar alone %.3f" % (near["median_distance_m"], near["points"], fused["iou"],
                                fused["true_positive"], fused["false_positive"],
                                fused["false_negative"], s["map2d"]["mapped_part"]["tolerance_1"]["iou"]))
    check(near["points"] > 10000 and near["median_distance_m"] <= 0.02,
          "3D: median distance to the true surface <= 2 cm")
    check(fused["iou"] >= 0.8, "2D: fused occupied-cell IoU >= 0.8")


def case_target_wander(t):
    # 90 s of sonar-driven wandering in the office with encoder + compass odometry (measured
    # 0.816 fused IoU, 0.81 with the true poses). Under the ideal profile: the targets are not
    # met under real (measured 2026-12-21: 3D median 2.34 cm over 7833 points within 1 m, fused
    # mapped-part IoU 0.433, whole-plan 0.112; docs/reconstruction.md).
    work = os.path.join(t["work"], "target-wander")
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    run_dir = os.path.join(work, "run")
    p = run([t["make_run"], run_dir, "90", "2", "wander", "office", "ideal"])
    check(p.returncode == 0, "make_sim_run wrote the 90 s run")
    score_against_target(t, run_dir, os.path.join(work, "out"))


def case_target_drive(t):
    # Four minutes of svnav-drive in the simulated office, logged, with its defaults but the
    # ideal profile: the targets are not met under real (docs/reconstruction.md). The drive
    # passes the office's steel cabinet: without the odometry's field-strength check its bent
    # compass left 10 cm of position error and the map scored 0.756 (docs/navigation.md).
    work = os.path.join(t["work"], "target-drive")
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    run_dir = os.path.join(work, "run")
    p = run([t["drive"], "--sim", "office", "--duration", "240", "--log", run_dir, "--quiet",
             "--realism", "ideal"])
    check(p.returncode == 0, "svnav-drive --sim office --duration 240 --realism ideal exits 0")
    score_against_target(t, run_dir, os.path.join(work, "out"))
    shutil.rmtree(work, ignore_errors=True)  # ~1 GB of frames


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    for key in ["reconstruct", "bench", "make-run", "work"]:
        ap.add_argument("--" + key, required=True)
    ap.add_argument("--drive")
    a = ap.parse_args()
    t = {"reconstruct": a.reconstruct, "bench": a.bench, "make_run": a.make_run, "work": a.work,
         "drive": a.drive}
    globals()["case_" + a.case.replace("-", "_")](t)


if __name__ == "__main__":
    main()
