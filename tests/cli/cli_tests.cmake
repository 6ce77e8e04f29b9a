# End-to-end tests of the foresight executable (included from tests/CMakeLists.txt).
#
# This file has two roles. Included by CMake, it registers the tests; each test runs this same
# file as a script (cmake -P) that runs one command and checks its exit code and that its
# output (stdout and stderr together) matches every one of a list of regular expressions
# (PASS_REGULAR_EXPRESSION alone passes on any one of them, and ignores the exit code).
#
# Patterns must not contain square brackets: CMake lists do not split inside them.
# Script variables: CMD (the command, arguments separated by "@@"), RC (the expected exit code),
# EXPECT (regular expressions separated by "@@"), and optionally ROOT: a scratch data root made
# fresh with an empty folder per subject, and GOOD_FILE / BAD_FILE copied into it as
# dataset/S1/eating_1.txt and dataset/S1/walking_1.txt.

if(CMAKE_SCRIPT_MODE_FILE)
  if(DEFINED ROOT)
    file(REMOVE_RECURSE "${ROOT}")
    foreach(subject S1 S5 S6 S7 S8 S9 S11)
      file(MAKE_DIRECTORY "${ROOT}/dataset/${subject}")
    endforeach()
    if(DEFINED GOOD_FILE)
      file(COPY_FILE "${GOOD_FILE}" "${ROOT}/dataset/S1/eating_1.txt")
    endif()
    if(DEFINED BAD_FILE)
      file(COPY_FILE "${BAD_FILE}" "${ROOT}/dataset/S1/walking_1.txt")
    endif()
  endif()
  string(REPLACE "@@" ";" command "${CMD}")
  execute_process(COMMAND ${command} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  set(all "${out}${err}")
  if(NOT rc STREQUAL "${RC}")
    message(FATAL_ERROR "exit code ${rc}, expected ${RC}\n--- output:\n${all}")
  endif()
  string(REPLACE "@@" ";" patterns "${EXPECT}")
  foreach(pattern IN LISTS patterns)
    if(NOT all MATCHES "${pattern}")
      message(FATAL_ERROR "output does not match '${pattern}'\n--- output:\n${all}")
    endif()
  endforeach()
  return()
endif()

set(_foresight "${CMAKE_BINARY_DIR}/foresight")
set(_scratch "${CMAKE_BINARY_DIR}/test_scratch/cli")
set(_testdata "${CMAKE_SOURCE_DIR}/tests/testdata")

# foresight_cli_test(<name> RC <code> CMD <args...> EXPECT <regex...> [ROOT <dir>]
#                    [GOOD_FILE <f>] [BAD_FILE <f>] [ENVIRONMENT <k=v...>])
function(foresight_cli_test name)
  cmake_parse_arguments(T "" "RC;ROOT;GOOD_FILE;BAD_FILE" "CMD;EXPECT;ENVIRONMENT" ${ARGN})
  list(JOIN T_CMD "@@" cmd)
  list(JOIN T_EXPECT "@@" expect)
  set(defines -DCMD=${_foresight}@@${cmd} -DRC=${T_RC} -DEXPECT=${expect})
  foreach(var ROOT GOOD_FILE BAD_FILE)
    if(DEFINED T_${var})
      list(APPEND defines -D${var}=${T_${var}})
    endif()
  endforeach()
  add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} ${defines} -P ${CMAKE_CURRENT_LIST_FILE})
  if(T_ENVIRONMENT)
    set_tests_properties(${name} PROPERTIES ENVIRONMENT "${T_ENVIRONMENT}")
  endif()
  set_tests_properties(${name} PROPERTIES LABELS cli)
endfunction()

foresight_cli_test(cli_help RC 0 CMD --help EXPECT "info" "Usage:")
foresight_cli_test(cli_info_help RC 0 CMD info --help
                   EXPECT "--data" "--json" "frame counts per subject")
foresight_cli_test(cli_no_subcommand RC 106 CMD EXPECT "subcommand")

# The real archive: the headline numbers of evaluation.md 1, 5 and 6 on this copy.
foresight_cli_test(cli_info_json_counts RC 0 CMD info --json
  EXPECT
    "\"num_files_present\": 184"
    "\"num_files_missing\": 26"
    "\"excluded\": .\n *\"S11/directions_2\""
    "\"p1\": {.*\"6d\": 96"
    "\"p1\": {.*\"expmap\": 48"
    "\"p1\": {.*\"train_windows\": 142763"
    "\"p1\": {.*\"test_windows\": 2137"
    "\"S9\": 1137"
    "\"S11\": 1000"
    "\"p2\": {.*\"6d\": 96"
    "\"p2\": {.*\"test_windows\": 2816"
    "\"num_test_actions\": 11"
    "\"action\": \"directions\""
    "\"walking_1\": {\n *\"frames_50hz\": 3476,\n *\"frames_25hz\": 1738")

# A tiny root (one good file): text output, missing files counted, nothing to evaluate.
foresight_cli_test(cli_info_text_small_root RC 0 CMD info --data ${_scratch}/small
  ROOT ${_scratch}/small GOOD_FILE ${_testdata}/good.txt
  EXPECT "1 of 210 files present, 209 missing" "S1   eating +4 / 2" "test windows .*: 0")

# Bad input: exit code 2 and a message naming the folder, or the file and line.
foresight_cli_test(cli_info_missing_data RC 2 CMD info --data /nonexistent/h36m
  EXPECT "error: /nonexistent/h36m: no such folder \\(data root from --data\\)")
foresight_cli_test(cli_info_missing_h36m_dir RC 2 CMD info
  ENVIRONMENT H36M_DIR=/nonexistent/env_h36m
  EXPECT "error: /nonexistent/env_h36m: no such folder \\(data root from \\$H36M_DIR\\)")
foresight_cli_test(cli_info_no_dataset_folder RC 2 CMD info --data ${_testdata}
  EXPECT "error: .*testdata: no dataset/ folder here")
foresight_cli_test(cli_info_bad_file RC 2 CMD info --data ${_scratch}/bad
  ROOT ${_scratch}/bad GOOD_FILE ${_testdata}/good.txt BAD_FILE ${_testdata}/wrong_count.txt
  EXPECT "error: .*dataset/S1/walking_1.txt:2: expected 99 values, found 98")
foresight_cli_test(cli_info_corrupt_gzip RC 2 CMD info --data ${_scratch}/corrupt
  ROOT ${_scratch}/corrupt BAD_FILE ${_testdata}/corrupt.txt.gz
  EXPECT "error: .*walking_1.txt: corrupt gzip data")

# foresight run on scenarios/smoke.yaml (3 s at 25 frames/s): complete, every output written, and
# the MP4 decodes to exactly 75 frames (ffprobe counts them by decoding).
add_test(NAME cli_run_smoke
  COMMAND sh -c "rm -rf \"$0\" && \"$1\" run \"$2\" --out \"$0\" --quiet && test -s \"$0/log.csv\" && test -s \"$0/scenario.yaml\" && grep -q '\"complete\": true' \"$0/summary.json\" && frames=$(ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames -of csv=p=0 \"$0/video.mp4\") && echo \"frames: $frames\" && test \"$frames\" = 75"
          ${_scratch}/run_smoke ${_foresight} ${CMAKE_SOURCE_DIR}/scenarios/smoke.yaml)
set_tests_properties(cli_run_smoke PROPERTIES LABELS cli TIMEOUT 300)
# ffmpeg missing (issue 12): the run completes without video, says why on stderr and in
# summary.json, and exits 1 because a requested output is missing.
foresight_cli_test(cli_run_without_ffmpeg RC 1 ENVIRONMENT "PATH=/nonexistent"
  CMD run ${CMAKE_SOURCE_DIR}/scenarios/smoke.yaml --out ${_scratch}/run_without_ffmpeg --quiet
  EXPECT "error: video disabled: cannot start 'ffmpeg' \\(No such file or directory\\): is ffmpeg installed"
         "outputs in .*run_without_ffmpeg: log.csv, predictions.csv, summary.json, scenario.yaml")
add_test(NAME cli_run_without_ffmpeg_summary
  COMMAND sh -c "grep -q '\"written\": false' \"$0/summary.json\" && grep -q '\"error\": \"cannot start .ffmpeg.' \"$0/summary.json\" && test ! -e \"$0/video.mp4\""
          ${_scratch}/run_without_ffmpeg)
set_tests_properties(cli_run_without_ffmpeg_summary PROPERTIES LABELS cli DEPENDS cli_run_without_ffmpeg)
# The default GP predictor: its summary block and log columns, and where the model came from.
add_test(NAME cli_run_smoke_predictor
  COMMAND sh -c "rm -rf \"$0\" && \"$1\" run \"$2\" --out \"$0\" --quiet --no-video 2>\"$0.err\" && grep -q 'predictor: gp, model .*models/p1_6d.fsgp' \"$0.err\" && grep -q '\"forecaster\": \"gp\"' \"$0/summary.json\" && grep -q '\"num_updates\": 75' \"$0/summary.json\" && head -1 \"$0/log.csv\" | grep -q ',cycles,pred_age,pred_d_min,alpha_guard,alpha_pred,t_c,fallback,moving,obs_age$'"
          ${_scratch}/run_smoke_predictor ${_foresight} ${CMAKE_SOURCE_DIR}/scenarios/smoke.yaml)
set_tests_properties(cli_run_smoke_predictor PROPERTIES LABELS cli TIMEOUT 300)
# --no-predictor (with the reactive controller; the GP mode needs the GP): the summary says so
# and has no numbers.
add_test(NAME cli_run_no_predictor
  COMMAND sh -c "rm -rf \"$0\" && \"$1\" run \"$2\" --out \"$0\" --quiet --no-video --controller reactive --no-predictor && grep -q '\"forecaster\": \"none\"' \"$0/summary.json\" && ! grep -q 'num_updates' \"$0/summary.json\""
          ${_scratch}/run_no_predictor ${_foresight} ${CMAKE_SOURCE_DIR}/scenarios/smoke.yaml)
set_tests_properties(cli_run_no_predictor PROPERTIES LABELS cli TIMEOUT 300)
# A missing model is an input error naming the scenario and the path, before any output.
foresight_cli_test(cli_run_missing_model RC 2
  CMD run ${CMAKE_SOURCE_DIR}/scenarios/smoke.yaml --out ${_scratch}/run_missing_model
      --model /nonexistent/model.fsgp
  EXPECT "error: .*smoke.yaml: predictor.model '/nonexistent/model.fsgp' not found")
add_test(NAME cli_run_missing_model_writes_nothing
  COMMAND sh -c "rm -rf \"$0\"; \"$1\" run \"$2\" --out \"$0\" --model /nonexistent/model.fsgp; test $? = 2 && ! test -e \"$0\""
          ${_scratch}/run_missing_model_nothing ${_foresight} ${CMAKE_SOURCE_DIR}/scenarios/smoke.yaml)
set_tests_properties(cli_run_missing_model_writes_nothing PROPERTIES LABELS cli)
foresight_cli_test(cli_run_help RC 0 CMD run --help
  EXPECT "--model" "--no-predictor" "--controller" "constant_velocity" "--no-plots"
         "previous run's video.mp4" "other files are left alone" "\\.foresight\\.lock")
# foresight report (issue 14; the page itself: tests/cli/report_test.cc, report_browser_test.cc).
foresight_cli_test(cli_report_help RC 0 CMD report --help
  EXPECT "run_dir" "report.html" "self-contained")
# foresight compare (issue 14, side by side; the outputs: tests/cli/compare_test.cc).
foresight_cli_test(cli_compare_help RC 0 CMD compare --help
  EXPECT "--controllers" "2 to 4" "constant_velocity" "compare.mp4" "compare.md" "compare.json"
         "\\.foresight\\.lock" "ffmpeg" "4096")
# foresight sweep (issue 11; the runs, resumption, --emit and --collect: sweep_command_test.cc).
foresight_cli_test(cli_sweep_help RC 0 CMD sweep --help
  EXPECT "--controllers" "--seeds" "--jobs" "--emit" "--collect" "sweep.csv" "sweep.md"
         "sweep.png" "resumable" "GNU parallel" "Slurm")
# --seed overrides the scenario's seed: the resolved scenario.yaml holds the one used.
add_test(NAME cli_run_seed_override
  COMMAND sh -c "rm -rf \"$0\" && \"$1\" run \"$2\" --out \"$0\" --quiet --no-video --no-predictor --controller none --seed 7 && grep -q '^seed: 7$' \"$0/scenario.yaml\""
          ${_scratch}/run_seed_override ${_foresight} ${CMAKE_SOURCE_DIR}/scenarios/smoke.yaml)
set_tests_properties(cli_run_seed_override PROPERTIES LABELS cli)
# --controller gp: the GP-driven predictive controller on the smoke scenario; the summary holds
# every safety.md 7 block (hindsight, split violation time, stops and reroutes, task numbers).
add_test(NAME cli_run_smoke_controller_gp
  COMMAND sh -c "rm -rf \"$0\" && \"$1\" run \"$2\" --out \"$0\" --quiet --no-video --controller gp 2>\"$0.err\" && grep -q 'controller: gp' \"$0.err\" && s=\"$0/summary.json\" && grep -q '\"complete\": true' $s && grep -q '\"controller_mode\": \"gp\"' $s && grep -q '\"forecaster\": \"gp\"' $s && for k in d_min t_violation t_violation_moving t_intrusion_stopped t_unsafe n_unsafe hindsight_margin_min n_pstop_by_cause pstop_time_by_cause n_reroute_attempted n_reroute_accepted stops reroute_attempts contact_energy_ratio_max n_collision_static n_collision_self cycles_nominal t_task_nominal t_task success slowdown task_cycles rtf prediction; do grep -q \"\\\"$k\\\":\" $s || { echo \"missing $k\"; exit 1; }; done"
          ${_scratch}/run_smoke_controller_gp ${_foresight} ${CMAKE_SOURCE_DIR}/scenarios/smoke.yaml)
set_tests_properties(cli_run_smoke_controller_gp PROPERTIES LABELS cli TIMEOUT 300)
# The GP mode needs the GP forecaster.
foresight_cli_test(cli_run_controller_gp_without_predictor RC 2
  CMD run ${CMAKE_SOURCE_DIR}/scenarios/smoke.yaml --out ${_scratch}/run_gp_no_predictor
      --controller gp --no-predictor
  EXPECT "error: controller mode gp acts on the GP forecast")

# validate: every shipped scenario passes; a bad key and a missing model are named with their file.
foreach(_scenario smoke walking_approach shared_table reach_across)
  foresight_cli_test(cli_validate_${_scenario} RC 0
    CMD validate ${CMAKE_SOURCE_DIR}/scenarios/${_scenario}.yaml EXPECT "^ok")
endforeach()
foresight_cli_test(cli_validate_unknown_key RC 2
  CMD validate ${_testdata}/scenarios/unknown_key.yaml
  EXPECT "error: .*unknown_key.yaml:11:3: unknown key 'reaction_tme' in controller")
foresight_cli_test(cli_validate_missing_model RC 2
  CMD validate ${_testdata}/scenarios/missing_model.yaml
  EXPECT "error: .*missing_model.yaml: predictor.model 'models/no_such_model.fsgp' not found")
foresight_cli_test(cli_validate_learned_root_without_one RC 2
  CMD validate ${_testdata}/scenarios/learned_root_without_one.yaml
  EXPECT "error: .*learned_root_without_one.yaml: predictor.root_model is 'learned' but .*p1_6d_paper.fsgp has no root forecaster")
foresight_cli_test(cli_run_learned_root_without_one RC 2
  CMD run ${_testdata}/scenarios/learned_root_without_one.yaml --out ${_scratch}/never_run --no-video
  EXPECT "error: .*learned_root_without_one.yaml: predictor.root_model is 'learned' but .*p1_6d_paper.fsgp has no root forecaster")
foresight_cli_test(cli_validate_print RC 0
  CMD validate ${CMAKE_SOURCE_DIR}/scenarios/smoke.yaml --print
  EXPECT "predictor:" "forecaster: gp" "regions: true" "ok")

# The predictor commands, on the committed default model.
set(_default_model "${CMAKE_SOURCE_DIR}/models/p1_6d.fsgp")
foresight_cli_test(cli_info_model RC 0 CMD info --model ${_default_model}
  EXPECT "96 groups \\(6d\\), H = 12, F = 50, L = 3, M = 25, kernel matern32 \\+ linear, shared inducing inputs, noise low_rank \\(rank 24\\)"
         "351648 as GPyTorch counts them"
         "trained on S1 S5 S6 S7 S8" "no test subjects"
         "speed-dependent variance in 6 speed bins \\(edges 0.1 0.2 0.35 0.5 0.8 m/s\\)"
         "windows of S1, .* windows of S8 \\(every 5th frame\\), each forecast by a body and root trained without that subject"
         "body activity >= 0.52 m/s")
foresight_cli_test(cli_predict_json RC 0
  CMD predict --model ${_default_model} --subject S9 --action walking --sub 1 --frame 100
      --samples 2 --stat-samples 50 --json
  EXPECT "\"num_steps\":50" "\"joint_names\":" "\"truth\":" "\"radius95\":" "\"samples\":")
foresight_cli_test(cli_predict_text RC 0
  CMD predict --model ${_default_model} --subject S9 --action walking --sub 1 --frame 300
      --stat-samples 100
  EXPECT "S9/walking_1 frame 300 \\(25 Hz\\): forecast of 50 steps \\(2.00 s\\) from 12"
         "RightHand +2.00 "
         "mean position error at 1.00 s over the 16 kept joints: 0\\.0[0-9]+ m")
# A quick P1 evaluation of the default model: every output but the plots, and the window of the
# skeleton figure.
foresight_cli_test(cli_eval_p1_quick RC 0
  CMD eval --model ${_default_model} --protocol p1 --max-windows 6 --samples 40
      --latency-repeats 10 --no-plots --out ${_scratch}/eval_p1
  EXPECT "protocol p1 on S9, S11: 2137 windows selected \\(evaluating the first 6\\)"
         "P1 done in .* over 6 windows" "wrote .*eval_p1/metrics.json and .*eval_p1/report.md"
         "wrote .*eval_p1/skeleton_strip.json \\(S9/walking_1 frame 300, 50 samples\\)")
foresight_cli_test(cli_predict_frame_out_of_range RC 2
  CMD predict --model ${_default_model} --frame 100000
  EXPECT "error: --frame 100000 is out of range for S9/walking_1")
foresight_cli_test(cli_predict_not_a_model RC 2
  CMD predict --model ${CMAKE_SOURCE_DIR}/scenarios/smoke.yaml
  EXPECT "error: .*smoke.yaml: not a foresight model file")
foresight_cli_test(cli_train_unknown_action RC 2
  CMD train --actions walkin --out ${_scratch}/never.fsgp
  EXPECT "error: unknown action 'walkin'")
# Cross-conformal calibration: every body given must leave out one subject of --calibrate-on,
# checked before anything is trained.
foresight_cli_test(cli_train_calibration_body_mismatch RC 2
  CMD train --protocol p1 --body-from ${_default_model} --no-root --calibrate-on S5,S6
      --calibration-body ${CMAKE_SOURCE_DIR}/models/p1_6d_paper.fsgp --out ${_scratch}/never.fsgp
  EXPECT "error: .*p1_6d_paper.fsgp: was trained on S1 S5 S6 S7 S8, which is not the training subjects \\(S1 S5 S6 S7 S8\\) less one subject of --calibrate-on S5,S6")
foresight_cli_test(cli_train_calibrate_on_twice RC 2
  CMD train --protocol p1 --body-from ${_default_model} --no-root --calibrate-on S5,S5
      --out ${_scratch}/never.fsgp
  EXPECT "error: --calibrate-on names S5 twice")
foresight_cli_test(cli_train_slice RC 0
  CMD train --subjects S1 --actions walking --epochs 1 --minibatch 1024 --inducing 8
      --val-from none --out ${_scratch}/slice.fsgp
  EXPECT "epoch +1 " "train: wrote .*slice.fsgp")
# The low-rank noise model (issue 10): trains, is written with its rank, and info names it.
foresight_cli_test(cli_train_slice_low_rank RC 0
  CMD train --subjects S1 --actions walking --epochs 1 --minibatch 1024 --inducing 8
      --val-from train --noise low_rank --noise-rank 2 --no-root --no-calibration
      --out ${_scratch}/slice_low_rank.fsgp
  EXPECT "epoch +1 .*val nll"
         "train: low-rank noise \\(rank 2\\) fitted on [0-9]+ windows in .* s; val nll -?[0-9.]+ \\(per-step noise: -?[0-9.]+\\)"
         "train: wrote .*slice_low_rank.fsgp")
foresight_cli_test(cli_info_low_rank RC 0
  CMD info --model ${_scratch}/slice_low_rank.fsgp
  EXPECT "noise low_rank \\(rank 2\\)")
set_tests_properties(cli_info_low_rank PROPERTIES DEPENDS cli_train_slice_low_rank)
foresight_cli_test(cli_train_noise_rank_out_of_range RC 105
  CMD train --noise low_rank --noise-rank 0 --out ${_scratch}/never.fsgp
  EXPECT "--noise-rank: Value 0 not in range")

# p1g (issue 10): P1's windows with the root motion kept, on a few windows; and predict --global.
foresight_cli_test(cli_eval_p1g_quick RC 0
  CMD eval --model ${_default_model} --protocol p1g --max-windows 6 --no-plots
      --out ${_scratch}/eval_p1g
  EXPECT "protocol p1g on S9, S11: 2137 windows selected \\(evaluating the first 6\\)"
         "methods: zero_velocity constant_velocity" "p1g done in .* over 6 windows"
         "overall \\(6 windows\\)" "wrote .*eval_p1g/metrics.json and .*eval_p1g/report.md")
# spheres (issue 10): the simulation's joint spheres per step before and after calibration.
foresight_cli_test(cli_eval_spheres_quick RC 0
  CMD eval --model ${_default_model} --protocol spheres --max-windows 60 --no-plots
      --out ${_scratch}/eval_spheres
  EXPECT "protocol spheres on S9, S11: [0-9]+ windows \\(every 5 frames\\) \\(measuring the first 60\\)"
         "spheres done in .* over 60 windows"
         "root applied, no sphere factors +40 ms 0\\.[0-9]+ +0\\.4 s"
         "frozen root, calibrated, hands +40 ms"
         "wrote .*eval_spheres/metrics.json and .*eval_spheres/report.md")
foresight_cli_test(cli_predict_global_json RC 0
  CMD predict --model ${_default_model} --subject S9 --action walking --sub 1 --frame 300
      --stat-samples 50 --global --json
  EXPECT "\"global\":" "\"frame\":\"L\"" "\"root_method\":\"(learned|constant_velocity)\""
         "\"sd\":" "\"lateral\":" "\"root_truth\":")
foresight_cli_test(cli_predict_global_text RC 0
  CMD predict --model ${_default_model} --subject S9 --action walking --sub 1 --frame 300
      --stat-samples 50 --global
  EXPECT "global \\((learned|constant_velocity) root; positions in the heading frame"
         "     2.00 ")
