# The `pmon` command line: one binary; each subcommand group is a file pmon/<group>_commands.cc
# that registers itself (pmon/commands.h), so a new group needs no edit here.
file(GLOB PMON_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pmon/*_commands.cc)
add_executable(pmon pmon/main.cc pmon/command_support.cc ${PMON_COMMAND_SOURCES})
target_link_libraries(pmon PRIVATE pmon::framework pmon::paths pmon::flags pmon::service_common CLI11::CLI11
                      nlohmann_json::nlohmann_json absl::strings)
target_compile_definitions(pmon PRIVATE PMON_VERSION="${PROJECT_VERSION}")
# Command groups that need more than the framework: their libraries are linked when they exist
# (evaluated at generate time, so the order of add_subdirectory does not matter).
foreach(lib pmon_hmm_core pmon_sim pmon_logs pmon_eval pmon_uci pmon_dec pmon_report pmon_demo)
  target_link_libraries(pmon PRIVATE $<TARGET_NAME_IF_EXISTS:${lib}>)
endforeach()

# `pmon dataset triggers` on a tiny record-hold set (e1, e19; 2 examples each): every example
# carries its motion start, e1 triggers on every example, and e19 — whose commanded motion loads
# the contact first — triggers before its labelled onset (a negative median offset). A bad
# detector is a usage error naming the field.
if(PMON_BUILD_TESTS AND TARGET pmon_sim)
  set(_trig_data ${CMAKE_BINARY_DIR}/dataset_triggers_data)
  file(MAKE_DIRECTORY ${_trig_data})
  add_test(NAME dataset_triggers_data
    COMMAND pmon simulate --task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto
            --events e1,e19 --examples-per-event 2 --seed 5 --record-hold --quiet
            --out ${_trig_data}/held.pmds)
  set_tests_properties(dataset_triggers_data PROPERTIES FIXTURES_SETUP dataset_triggers_data)
  add_test(NAME dataset_triggers_json
    COMMAND pmon dataset triggers ${_trig_data}/held.pmds
            --detector "{\"delta_f\":20,\"holdoff_samples\":340}" --json)
  set_tests_properties(dataset_triggers_json PROPERTIES FIXTURES_REQUIRED dataset_triggers_data
    PASS_REGULAR_EXPRESSION
    "\"e1\":{[^}]*\"triggered\":2,\"with_motion_start\":2}.*\"e19\":{[^}]*\"offset_ms_p50\":-[0-9]")
  add_test(NAME dataset_triggers_bad_detector
    COMMAND pmon dataset triggers ${_trig_data}/held.pmds --detector "{\"delta_f\":-1}")
  set_tests_properties(dataset_triggers_bad_detector PROPERTIES
    FIXTURES_REQUIRED dataset_triggers_data
    PASS_REGULAR_EXPRESSION "--detector: detector.delta_f = -1")
endif()

# The command-line contract (commands.h, issue 18): exit codes 0/1/2, an unknown command named,
# unsigned seeds, output paths checked before the work, --version, --json keys, progress without
# carriage returns into a file. Each runs the real binary through tools/test/expect.cmake.
if(PMON_BUILD_TESTS)
  function(pmon_cli_test name)
    cmake_parse_arguments(T "NO_CR" "EXIT;MATCH;MAX_S" "" ${ARGN})
    set(defs -DEXIT=${T_EXIT})
    if(DEFINED T_MATCH)
      list(APPEND defs "-DMATCH=${T_MATCH}")
    endif()
    if(T_NO_CR)
      list(APPEND defs -DNO_CR=ON)
    endif()
    if(DEFINED T_MAX_S)
      list(APPEND defs -DMAX_S=${T_MAX_S})
    endif()
    add_test(NAME ${name}
      COMMAND ${CMAKE_COMMAND} ${defs} -P ${CMAKE_CURRENT_SOURCE_DIR}/test/expect.cmake --
              $<TARGET_FILE:pmon> ${T_UNPARSED_ARGUMENTS}
      WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  endfunction()
  set(_task ${CMAKE_SOURCE_DIR}/tasks/l_shape_planar.textproto)
  find_program(PMON_PYTHON3 python3 REQUIRED)
  set(_cli_out ${CMAKE_BINARY_DIR}/pmon_cli_test)
  file(MAKE_DIRECTORY ${_cli_out})
  pmon_cli_test(pmon_cli_unknown_command bogus EXIT 2 MATCH "pmon: unknown command 'bogus'")
  pmon_cli_test(pmon_cli_unknown_subcommand hmm bogus EXIT 2
                MATCH "pmon hmm: unknown command 'bogus'")
  pmon_cli_test(pmon_cli_unknown_option task check ${_task} --no-such-flag EXIT 2
                MATCH "--no-such-flag")
  pmon_cli_test(pmon_cli_missing_required hmm score EXIT 2 MATCH "--model")
  pmon_cli_test(pmon_cli_help --help EXIT 0 MATCH "simulate")
  pmon_cli_test(pmon_cli_version --version EXIT 0 MATCH "^pmon ${PROJECT_VERSION}")
  pmon_cli_test(pmon_cli_negative_seed simulate --task ${_task} --seed -1 EXIT 2
                MATCH "seed = -1\\. Violated constraint: an unsigned integer")
  # Issue 17: a task with a NaN velocity, a negative timeout or mass is invalid (exit 1).
  file(READ ${_task} _task_text)
  foreach(_case "vy: -0.025 wz: 0 timeout_s: 3;vy: nan wz: 0 timeout_s: 3;nan_velocity;event 'e1'.primitive.vy = nan\\. Violated constraint: finite"
                "timeout_s: 3;timeout_s: -3;negative_timeout;event 'e1'.primitive.timeout_s = -3\\. Violated constraint: finite and >= 0"
                "mass_kg: 0.15;mass_kg: -0.15;negative_mass;workpiece.mass_kg = -0.15\\. Violated constraint: finite and >= 0 \\(kg\\)")
    list(GET _case 0 _from)
    list(GET _case 1 _to)
    list(GET _case 2 _name)
    list(GET _case 3 _match)
    string(FIND "${_task_text}" "${_from}" _at)
    string(SUBSTRING "${_task_text}" 0 ${_at} _head)
    string(LENGTH "${_from}" _len)
    math(EXPR _tail_at "${_at} + ${_len}")
    string(SUBSTRING "${_task_text}" ${_tail_at} -1 _tail)
    file(WRITE ${_cli_out}/task_${_name}.textproto "${_head}${_to}${_tail}")
    pmon_cli_test(pmon_cli_task_check_${_name} task check ${_cli_out}/task_${_name}.textproto
                  EXIT 1 MATCH "pmon task check: [^\n]*task_${_name}.textproto: ${_match}")
  endforeach()
  # Issue 17: dim = 2^32 + 2 is refused, not read as 2.
  pmon_cli_test(pmon_cli_hmm_score_dim_beyond_int hmm score
                --model ${CMAKE_CURRENT_SOURCE_DIR}/test/hmm_model_dim_2e32.json
                --data ${_cli_out}/none.csv EXIT 2
                MATCH "pmon hmm score: [^\n]*hmm_model_dim_2e32.json: dim = 4294967298\\. Violated constraint: an integer in \\[1, 2147483647\\]")
  # Issue 17: one flipped bit in a dataset (test/dataset_flipped_bit.pmds: one example of four
  # samples, written by the Python client, bit 2 of byte 211 flipped) is bad input naming the
  # example, its record and byte; every command that reads datasets refuses it so (ReadDataset).
  pmon_cli_test(pmon_cli_dataset_info_flipped_bit dataset info
                ${CMAKE_CURRENT_SOURCE_DIR}/test/dataset_flipped_bit.pmds EXIT 2
                MATCH "pmon dataset info: [^\n]*dataset_flipped_bit.pmds: example 0: checksum mismatch \\(stored 0xeea6f92a, computed 0xe8c7628a\\) \\(record 1 at byte 94\\)")
  # export-csv --json: one object naming what was written (the fuzz seed: one example of event
  # "a", four samples, onset at sample 1, and one trial record).
  pmon_cli_test(pmon_cli_dataset_export_csv_json dataset export-csv
                ${PROJECT_SOURCE_DIR}/fuzz/corpus/dataset_fuzzer/v2_example_and_trial.pmds
                --example 0 --out ${_cli_out}/export.csv --json EXIT 0
                MATCH "^\\{\"event\":\"a\",\"example\":\"[^\"]*\",\"frame_id\":\"[^\"]*\",\"onset_index\":1,\"out\":\"[^\"]*export.csv\",\"samples\":4\\}\n")
  pmon_cli_test(pmon_cli_hmm_sample_negative_seed hmm sample
                --model ${CMAKE_CURRENT_SOURCE_DIR}/test/hmm_model.json --sequences 2 --length 3
                --seed -1 --out ${_cli_out}/seqs.csv EXIT 2 MATCH "seed = -1")
  # A missing output folder fails at once, naming the flag and the folder, before any work.
  pmon_cli_test(pmon_cli_simulate_missing_out_folder simulate --task ${_task}
                --examples-per-event 20 --out ${_cli_out}/absent/x.pmds EXIT 2 MAX_S 5
                MATCH "pmon simulate: --out = [^\n]*absent/x.pmds: folder '[^']*absent' does not exist")
  pmon_cli_test(pmon_cli_eval_missing_csv_folder eval --train ${_cli_out}/a.pmds
                --test ${_cli_out}/b.pmds --csv ${_cli_out}/absent/x.csv EXIT 2 MAX_S 5
                MATCH "pmon eval: --csv = [^\n]*absent/x.csv: folder '[^']*absent' does not exist")
  pmon_cli_test(pmon_cli_hmm_fit_missing_out_folder hmm fit
                --model ${CMAKE_CURRENT_SOURCE_DIR}/test/hmm_model.json --data ${_cli_out}/none.csv
                --iterations 2 --out ${_cli_out}/absent/m.json EXIT 2
                MATCH "pmon hmm fit: --out = [^\n]*absent/m.json")
  if(TARGET pmon_demo)
    # Usage errors of pmon demo come before any simulation or child process.
    pmon_cli_test(pmon_cli_demo_bad_trials demo --trials 0 --out ${_cli_out}/demo EXIT 2 MAX_S 5
                  MATCH "pmon demo: --trials = 0\\. Violated constraint: >= 1")
  endif()
  if(TARGET pmon_sim)
    # simulate --json: the keys in order, one example of e1 (stdout); its progress (not --quiet)
    # goes to stderr as a plain line, since ctest's stderr is not a terminal (stdout is matched
    # first, then stderr).
    pmon_cli_test(pmon_cli_simulate_json simulate --task ${_task} --events e1
                  --examples-per-event 1 --seed 3 --json --out ${_cli_out}/one.pmds EXIT 0 NO_CR
                  MATCH "^\\{\"examples\":1,\"dropped_attempts\":[0-9]+,\"failed_examples\":0,\"simulated_s\":[0-9.e+-]+,\"wall_s\":[0-9.e+-]+,\"cpu_s\":[0-9.e+-]+,\"out\":\"[^\"]*one.pmds\",\"per_event\":\\{\"e1\":\\{\"from\":\"g1\",\"to\":\"g2\",\"examples\":1,\"attempts\":[0-9]+,\"dropped\":\\{[^}]*\\}\\}\\}\\}\n.*pmon simulate: 1/1 examples \\([0-9.]+ s\\)\n")
  endif()
  # The defaults are found beside the binary, never through the current folder (pmon/paths):
  # `pmon task check` without a task, from `/`.
  add_test(NAME pmon_cli_task_check_default COMMAND pmon task check WORKING_DIRECTORY /)
  set_tests_properties(pmon_cli_task_check_default PROPERTIES
    PASS_REGULAR_EXPRESSION "^task l_shape_planar: valid")
  if(TARGET pmon_sim AND TARGET pmon_hmm)
    # pmon eval without --config uses the validated eval/configs/sim_default.json; --config paper
    # is the shipped eval/configs/paper.json (the e4/e5 sets of eval/CMakeLists.txt).
    set(_sim ${CMAKE_BINARY_DIR}/sim_eval_data)
    pmon_cli_test(pmon_cli_eval_default_config eval --train ${_sim}/s101.pmds
                  --calibration ${_sim}/s202.pmds --test ${_sim}/s303.pmds --monitors hmm --json
                  --standalone-trials 0 --quiet EXIT 0 MATCH "\"config\":\"[^\"]*/eval/configs/sim_default.json\"")
    pmon_cli_test(pmon_cli_eval_config_by_name eval --train ${_sim}/s101.pmds
                  --calibration ${_sim}/s202.pmds --test ${_sim}/s303.pmds --monitors hmm
                  --config paper --standalone-trials 0 --json --quiet EXIT 0
                  MATCH "\"config\":\"[^\"]*/eval/configs/paper.json\"")
    set_tests_properties(pmon_cli_eval_default_config pmon_cli_eval_config_by_name PROPERTIES
                         FIXTURES_REQUIRED sim_eval_data)
  endif()
  if(TARGET pmon_hmm_core)
    pmon_cli_test(pmon_cli_hmm_sample_json hmm sample
                  --model ${CMAKE_CURRENT_SOURCE_DIR}/test/hmm_model.json --sequences 4 --length 6
                  --seed 2 --out ${_cli_out}/seqs.csv --json EXIT 0
                  MATCH "^\\{\"sequences\":4,\"length\":6,\"seed\":2,\"out\":\"[^\"]*seqs.csv\"\\}")
    set_tests_properties(pmon_cli_hmm_sample_json PROPERTIES FIXTURES_SETUP pmon_cli_seqs)
    pmon_cli_test(pmon_cli_hmm_score_json hmm score
                  --model ${CMAKE_CURRENT_SOURCE_DIR}/test/hmm_model.json --data ${_cli_out}/seqs.csv
                  --json EXIT 0 MATCH "^\\{\"loglik\":-[0-9.e+-]+,\"sequences\":4,\"dim\":1\\}")
    pmon_cli_test(pmon_cli_hmm_fit_json hmm fit
                  --model ${CMAKE_CURRENT_SOURCE_DIR}/test/hmm_model.json --data ${_cli_out}/seqs.csv
                  --iterations 3 --out ${_cli_out}/fitted.json --json EXIT 0
                  MATCH "^\\{\"iterations\":\\[\\{\"iteration\":1,\"loglik\":-[0-9.e+-]+,\"ms\":[0-9.e+-]+\\}.*\\],\"final_loglik\":-[0-9.e+-]+,\"converged\":(true|false),\"kernels\":\"[a-z0-9+]+\",\"out\":\"[^\"]*fitted.json\"\\}")
    set_tests_properties(pmon_cli_hmm_score_json pmon_cli_hmm_fit_json PROPERTIES
                         FIXTURES_REQUIRED pmon_cli_seqs)
    # Logging of the long commands (commands.h, docs/observability.md): with --log-format json
    # and no progress (--quiet --log-level info) every stderr line is a JSON object with the
    # promised fields, stdout stays the one --json object; a failure is logged before the exit.
    set(_json_logs ${PMON_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test/json_logs.py)
    add_test(NAME pmon_cli_hmm_fit_json_logs
      COMMAND ${_json_logs} --exit 0 --stdout-json --all-json
              --expect command_start:model,data,covariance,max_iterations
              --expect training_done:iterations,final_loglik,converged,seconds
              --expect file_written:flag,path,bytes
              --expect command_done:exit_code,duration_s,iterations,final_loglik,converged --
              $<TARGET_FILE:pmon> hmm fit --model ${CMAKE_CURRENT_SOURCE_DIR}/test/hmm_model.json
              --data ${_cli_out}/seqs.csv --iterations 3 --out ${_cli_out}/fitted_logs.json --json
              --log-format json --quiet --log-level info)
    add_test(NAME pmon_cli_hmm_fit_failure_logged
      COMMAND ${_json_logs} --exit 2 --expect command_start:model,data
              --expect command_failed:exit_code,duration_s,error --
              $<TARGET_FILE:pmon> hmm fit --model ${CMAKE_CURRENT_SOURCE_DIR}/test/hmm_model.json
              --data ${_cli_out}/absent.csv --iterations 2 --out ${_cli_out}/never.json
              --log-format json)
    set_tests_properties(pmon_cli_hmm_fit_json_logs PROPERTIES FIXTURES_REQUIRED pmon_cli_seqs)
  endif()
  if(TARGET pmon_sim)
    # simulate --json with JSON logs and its progress (not --quiet): the plain progress line stays
    # on stderr beside the log lines, with no carriage return; stdout parses.
    add_test(NAME pmon_cli_simulate_json_logs
      COMMAND ${PMON_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test/json_logs.py --exit 0 --stdout-json
              --forbid "\\r"
              --expect command_start:mode,task,seed,examples_per_event,out
              --expect file_written:flag,path,bytes
              --expect command_done:exit_code,duration_s,examples,failed_examples,wall_s --
              $<TARGET_FILE:pmon> simulate --task ${_task} --events e1 --examples-per-event 1
              --seed 3 --json --out ${_cli_out}/one_logs.pmds --log-format json)
    set_tests_properties(pmon_cli_simulate_json_logs PROPERTIES FIXTURES_SETUP pmon_cli_one_logs)
    # log export --json: the figures on stdout, the written manifest in the log.
    add_test(NAME pmon_cli_log_export_json
      COMMAND ${PMON_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test/json_logs.py --exit 0 --stdout-json
              --expect command_start:data,out --expect file_written:flag,path
              --expect command_done:exit_code,duration_s,trials,samples --
              $<TARGET_FILE:pmon> log export --data ${_cli_out}/one_logs.pmds
              --out ${_cli_out}/exported --json --log-format json)
    set_tests_properties(pmon_cli_log_export_json PROPERTIES FIXTURES_REQUIRED pmon_cli_one_logs)
  endif()
endif()
