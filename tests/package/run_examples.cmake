# Runs the examples built by consume.cmake on real data and checks what they print.
# Included from consume.cmake: uses WORK_DIR, prefix, DATA_DIR, MAKE_EXAMPLE_DATA, and
# MAKE_SIM_RUN and FIRMWARE_LOOP (optional).
set(bin ${WORK_DIR}/build)
set(data ${WORK_DIR}/data)
file(MAKE_DIRECTORY ${data})

# run_example(<name> <expected exit code> <args>...): runs examples/<name>, prints its output,
# fails unless it exits with the expected code; the output (stdout + stderr) is left in `out`.
function(run_example name expected_rc)
  execute_process(COMMAND ${bin}/${name}/${name} ${ARGN} RESULT_VARIABLE rc
                  OUTPUT_VARIABLE o ERROR_VARIABLE e TIMEOUT 120)
  message(STATUS "$ ${name} ${ARGN}\n${o}${e}")
  if(NOT "${rc}" STREQUAL "${expected_rc}")
    message(FATAL_ERROR "${name} exited with '${rc}', expected ${expected_rc}")
  endif()
  set(out "${o}${e}" PARENT_SCOPE)
endfunction()

# expect(<text> <regex> <what>): fails with <what> unless <text> matches.
function(expect text regex what)
  if(NOT text MATCHES "${regex}")
    message(FATAL_ERROR "${what}: output does not match '${regex}'")
  endif()
endfunction()

# number_after(<var> <text> <prefix regex>): the number printed after the prefix.
function(number_after var text prefix)
  if(NOT text MATCHES "${prefix}([-+0-9.e]+)")
    message(FATAL_ERROR "no number after '${prefix}' in the output")
  endif()
  set(${var} ${CMAKE_MATCH_1} PARENT_SCOPE)
endfunction()

function(expect_between value lo hi what)
  if(value LESS lo OR value GREATER hi)
    message(FATAL_ERROR "${what} is ${value}, expected ${lo}..${hi}")
  endif()
endfunction()

if(NOT DATA_DIR OR NOT EXISTS ${DATA_DIR}/aloeL.jpg OR NOT EXISTS ${DATA_DIR}/left01.jpg)
  message(FATAL_ERROR "opencv-doc sample data not found in '${DATA_DIR}' (scripts/install-deps.sh)")
endif()

# ---- disparity_from_two_images on the Aloe pair (already rectified) ---------------------------
# Aloe's ground truth (aloeGT.png, full-size disparities) has its median at 59 px and 95 % of
# its pixels below 125 px; 224 disparities cover all of it.
run_example(disparity_from_two_images 0 ${DATA_DIR}/aloeL.jpg ${DATA_DIR}/aloeR.jpg
            ${data}/aloe_disparity.png --disparities 224)
number_after(median_px "${out}" "median disparity ")
expect_between(${median_px} 54 64 "Aloe median disparity (ground truth 59 px)")
number_after(matched "${out}" "px \\(")
expect_between(${matched} 50 100 "Aloe matched percentage")
file(SIZE ${data}/aloe_disparity.png png_bytes)
expect_between(${png_bytes} 10000 100000000 "size of aloe_disparity.png")

# ---- a rig calibrated by the installed svnav-calibrate from the chessboard pairs -------------
set(calibrate ${prefix}/bin/svnav-calibrate)
if(EXISTS ${calibrate})
  run(${calibrate} --left ${DATA_DIR}/left%02d.jpg --right ${DATA_DIR}/right%02d.jpg
      --board 9x6 --square 0.025 --output ${data}/rig.yaml --report ${data}/report.json)
  # Raw pair 01 through the rig: rectified, then matched over 144 disparities (0.3 m and
  # farther). The board is 0.39 m away (its 25 mm squares are 33 px apart at f = 515 px), the
  # person and the room behind it farther.
  run_example(disparity_from_two_images 0 ${DATA_DIR}/left01.jpg ${DATA_DIR}/right01.jpg
              ${data}/pair01_disparity.png --rig ${data}/rig.yaml --disparities 144)
  expect("${out}" "baseline 0.08[0-9]* m" "baseline of the calibrated rig (83 mm)")
  number_after(depth "${out}" "median depth ")
  expect_between(${depth} 0.39 3.0 "median depth of pair 01")
  # The hand holding the board, and the board's edge, are inside the 0.20-0.40 m band: the
  # rover must not drive on.
  run_example(obstacle_decision_from_a_pair 0 ${DATA_DIR}/left01.jpg ${DATA_DIR}/right01.jpg
              ${data}/rig.yaml)
  expect("${out}" "\n[1-9][0-9]* blob\\(s\\)" "pair 01 has near obstacles")
  expect("${out}" "decision: TURN_" "pair 01 decision")
  # Aloe (1282x1110) through a 640x480 rig: refused with the reason.
  run_example(disparity_from_two_images 1 ${DATA_DIR}/aloeL.jpg ${DATA_DIR}/aloeR.jpg
              ${data}/x.png --rig ${data}/rig.yaml)
  expect("${out}" "1282x1110|size" "size mismatch message")
else()
  message(STATUS "svnav-calibrate not installed (SVNAV_BUILD_APPS off): rig checks skipped")
endif()

# ---- generated data: an ideal rig for Aloe and run logs --------------------------------------
run(${MAKE_EXAMPLE_DATA} ${data})
set(generated "${last_output}")
message(STATUS "${generated}")

# Aloe through an ideal rig with f = 1000 px and 40 mm baseline: the band 0.20-0.40 m is
# disparity 100-200 px, which by the ground truth holds leaves in both image halves.
run_example(obstacle_decision_from_a_pair 0 ${DATA_DIR}/aloeL.jpg ${DATA_DIR}/aloeR.jpg
            ${data}/aloe_rig.yaml)
expect("${out}" "band 100\\.?[0-9]*\\.\\.200" "band disparities")
expect("${out}" "left  half" "a blob in the left half")
expect("${out}" "right half" "a blob in the right half")
expect("${out}" "vision rule: TURN_90" "vision rule on Aloe")
expect("${out}" "decision: TURN_90_(LEFT|RIGHT) \\(blobs_both_sides\\)" "Aloe decision")

# The paper's failure case: a plain wall 0.2-0.4 m ahead gives the matcher nothing to match
# (texture threshold), so vision sees no obstacle and says FORWARD; only the sonars can stop
# the rover here (docs/troubleshooting.md).
run_example(obstacle_decision_from_a_pair 0 ${data}/wall_left.png ${data}/wall_right.png
            ${data}/paper_rig.yaml)
expect("${out}" "\n0 blob\\(s\\)" "no blob on a plain wall")
expect("${out}" "decision: FORWARD \\(path_clear\\)" "plain wall decision")
# The README's example: the same pair through svnav::Perception with svnav-drive's defaults
# (no speckle filter, 9x9 dilation), which may join the scattered noise matches into a blob; the
# output must list the blobs, then the per-frame rule's action and the latency.
run_example(quickstart 0 ${data}/wall_left.png ${data}/wall_right.png ${data}/paper_rig.yaml)
expect("${out}"
       "^(obstacle at 0\\.[23][0-9]* m, centre x [0-9.]+ px\n)*(FORWARD|TURN_LEFT|TURN_RIGHT|TURN_90) in [0-9.]+ ms"
       "quickstart output")
run_example(quickstart 2 ${data}/wall_left.png)
run_example(quickstart 1 ${data}/wall_left.png ${data}/no_such.png ${data}/paper_rig.yaml)
expect("${out}" "cannot read the images" "quickstart unreadable image")
# On the wall the sensor noise is texture: the uniqueness and left-right checks leave a few
# scattered random matches (Aloe: 73 %), which the speckle filter removes.
run_example(disparity_from_two_images 0 ${data}/wall_left.png ${data}/wall_right.png
            ${data}/wall.png --rig ${data}/paper_rig.yaml)
number_after(matched "${out}" "px \\(")
expect_between(${matched} 0 15 "plain wall matched percentage")
run_example(disparity_from_two_images 1 ${data}/wall_left.png ${data}/wall_right.png
            ${data}/wall.png --rig ${data}/paper_rig.yaml --speckle 100)
expect("${out}" "no pixel matched" "plain wall with the speckle filter")

# read_run_log: counts equal the writer's; the cut copy reports its tail and keeps a prefix.
foreach(kind frames odometry status events)
  number_after(written_${kind} "${generated}" "${kind} ")
endforeach()
run_example(read_run_log 0 ${data}/run)
expect("${out}" "frames ${written_frames} over" "frame count")
expect("${out}" "odometry ${written_odometry} records" "odometry count")
expect("${out}" "status ${written_status} records" "status count")
expect("${out}" "events ${written_events}," "event count")
expect("${out}" "closed cleanly; writer dropped 0 frames and 0 records" "clean end")
expect("${out}" "decisions FORWARD [0-9]+ STOP [0-9]+" "decision histogram")
run_example(read_run_log 0 ${data}/run_killed)
expect("${out}" "truncated tail: [0-9]+ bytes at offset" "tail of the cut log")
number_after(kept "${out}" "\nframes ")
math(EXPR last_frame "${written_frames} - 1")
expect_between(${kept} 1 ${last_frame} "frames kept from the cut log")
run_example(read_run_log 1 ${data})  # not a run directory
expect("${out}" "read_run_log: " "message for a directory without a run")

# ---- reconstruct_a_run on a simulated run (svnav::reconstruction) ----------------------------
if(MAKE_SIM_RUN)
  if(NOT EXISTS ${bin}/reconstruct_a_run/reconstruct_a_run)
    message(FATAL_ERROR "svnav::reconstruction is installed but reconstruct_a_run was not built")
  endif()
  # 6 s in the simulated office at 10 Hz: forward, then spinning on the spot (60 frames).
  run(${MAKE_SIM_RUN} ${data}/simrun 6 10 spin office)
  run_example(reconstruct_a_run 0 ${data}/simrun ${data}/recon)
  expect("${out}" "60 frames, [0-9]+ cloud points, [1-9][0-9]* sonar readings" "reconstruct_a_run")
  number_after(points "${out}" "60 frames, ")
  expect_between(${points} 1000 10000000 "cloud points")
  expect("${out}" "p\\(occupied\\) = [0-9.e-]+" "the map used in code")
  foreach(f cloud.ply cloud.pcd cloud.png map.pgm map.yaml map_fused.pgm map_fused.yaml map.png
            report.json)
    if(NOT EXISTS ${data}/recon/${f})
      message(FATAL_ERROR "reconstruct_a_run did not write ${f}")
    endif()
  endforeach()
  # The example is svnav-reconstruct's call: the installed tool writes the same maps and cloud.
  if(EXISTS ${prefix}/bin/svnav-reconstruct)
    run(${prefix}/bin/svnav-reconstruct ${data}/simrun -o ${data}/recon-tool)
    foreach(f map.pgm map_fused.pgm cloud.ply)
      file(SHA256 ${data}/recon/${f} a)
      file(SHA256 ${data}/recon-tool/${f} b)
      if(NOT a STREQUAL b)
        message(FATAL_ERROR "reconstruct_a_run and svnav-reconstruct wrote different ${f}")
      endif()
    endforeach()
  endif()
  run_example(reconstruct_a_run 0 ${data}/simrun ${data}/recon-2d --no-cloud)
  expect("${out}" "60 frames, 0 cloud points" "reconstruct_a_run --no-cloud")
  if(EXISTS ${data}/recon-2d/cloud.ply OR NOT EXISTS ${data}/recon-2d/map.pgm)
    message(FATAL_ERROR "reconstruct_a_run --no-cloud: a map and no cloud expected")
  endif()
  run_example(reconstruct_a_run 1 ${data} ${data}/recon-x)  # not a run directory
  expect("${out}" "reconstruct_a_run: .*manifest" "message for a directory without a run")
  run_example(reconstruct_a_run 2 ${data}/simrun)
  expect("${out}" "usage:" "usage text")
endif()

# ---- bad arguments ---------------------------------------------------------------------------
run_example(disparity_from_two_images 2)
expect("${out}" "usage:" "usage text")
run_example(disparity_from_two_images 1 ${data}/missing.png ${DATA_DIR}/aloeR.jpg ${data}/x.png)
expect("${out}" "missing.png': cannot read" "unreadable image message")
run_example(disparity_from_two_images 1 ${DATA_DIR}/aloeL.jpg ${DATA_DIR}/aloeR.jpg
            ${data}/x.png --disparities 0)
expect("${out}" "MatcherParams.num_disparities" "validate() message")
run_example(obstacle_decision_from_a_pair 2 ${DATA_DIR}/aloeL.jpg)
run_example(obstacle_decision_from_a_pair 1 ${DATA_DIR}/aloeL.jpg ${DATA_DIR}/aloeR.jpg
            ${data}/no_rig.yaml)
run_example(read_run_log 2)
run_example(drive_a_robot_link 2)
expect("${out}" "usage: drive_a_robot_link PORT PORT" "usage text")
run_example(drive_a_robot_link 2 /dev/null /dev/null 3 0)
expect("${out}" "SPEED in 1..255" "speed range message")
# Ports that never answer: gives up after 5 s with the reason (exit 1).
run_example(drive_a_robot_link 1 ${data}/no_such_tty_a ${data}/no_such_tty_b 1)
expect("${out}" "no HELLO from both boards" "no-board message")

# ---- drive_a_robot_link against the real firmware on simulated boards ------------------------
if(FIRMWARE_LOOP)
  execute_process(COMMAND ${FIRMWARE_LOOP} ${data}/fil ${bin}/drive_a_robot_link/drive_a_robot_link
                  RESULT_VARIABLE rc OUTPUT_VARIABLE o ERROR_VARIABLE e TIMEOUT 120)
  message(STATUS "$ firmware_loop drive_a_robot_link\n${o}${e}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "drive_a_robot_link on the simulated boards failed (${rc})")
  endif()
  # Ctrl-C while driving: STOP is sent and confirmed, exit code 130.
  execute_process(COMMAND ${FIRMWARE_LOOP} ${data}/fil ${bin}/drive_a_robot_link/drive_a_robot_link
                          --interrupt
                  RESULT_VARIABLE rc OUTPUT_VARIABLE o ERROR_VARIABLE e TIMEOUT 120)
  message(STATUS "$ firmware_loop drive_a_robot_link, SIGINT while driving\n${o}${e}")
  if(NOT rc EQUAL 0 OR NOT o MATCHES "interrupted: stopped")
    message(FATAL_ERROR "drive_a_robot_link did not stop on SIGINT (${rc})")
  endif()
endif()
