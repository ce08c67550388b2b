pmon_add_test(eval_test
  augment_test.cc
  baselines_test.cc
  cross_validation_test.cc
  evaluator_test.cc
  lambda_choice_test.cc
  metrics_test.cc
  naive_bayes_test.cc
  recorded_eval_test.cc
  sha256_test.cc
  uci_test.cc
  LIBS pmon::eval pmon::framework)
target_compile_definitions(eval_test PRIVATE
  PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  PMON_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/test_plugins")
add_dependencies(eval_test pmon_test_centroid)

# The reduced UCI protocol through the HMM plugin: built whenever the plugin is part of the tree.
if(TARGET pmon_hmm)
  pmon_add_test(eval_uci_hmm_test uci_hmm_test.cc LIBS pmon::eval pmon::framework)
  target_compile_definitions(eval_uci_hmm_test PRIVATE PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(eval_uci_hmm_test pmon_hmm)
endif()

# The command line end to end: `pmon eval --uci lp2.data --json` with the centroid test plugin,
# one repeat; the JSONL line must name the file and its de-duplicated n. (tools/ is added after
# eval/, so the pmon target is referenced by generator expression.)
add_test(NAME eval_cli_uci_json
  COMMAND $<TARGET_FILE:pmon> eval --uci ${CMAKE_SOURCE_DIR}/../shared/data/uci-robot-execution-failures/lp2.data
          --config ${CMAKE_SOURCE_DIR}/eval/configs/uci_centroid.json
          --plugin-dir ${CMAKE_BINARY_DIR}/test_plugins --repeats 1 --permutation-repeats 1 --json --quiet)
set_tests_properties(eval_cli_uci_json PROPERTIES
  PASS_REGULAR_EXPRESSION "^\\{\"file\":\"lp2\",\"n\":46,\"accuracy_mean\":0\\.[0-9]+"
  FAIL_REGULAR_EXPRESSION "pmon eval:")

# The baselines of every UCI figure (#16 command contract): baselines.<name> beside accuracy_mean.
add_test(NAME eval_cli_uci_baselines
  COMMAND $<TARGET_FILE:pmon> eval --uci ${CMAKE_SOURCE_DIR}/../shared/data/uci-robot-execution-failures/lp2.data
          --config ${CMAKE_SOURCE_DIR}/eval/configs/uci_centroid.json
          --plugin-dir ${CMAKE_BINARY_DIR}/test_plugins --repeats 1 --permutation-repeats 0 --json --quiet)
set_tests_properties(eval_cli_uci_baselines PROPERTIES
  PASS_REGULAR_EXPRESSION "\"accuracy_mean\":0\\.[0-9]+.*\"baselines\":{\"majority\":0\\.[0-9]+,\"nearest_centroid\":0\\.[0-9]+,\"naive_bayes\":0\\.[0-9]+,\"knn\":0\\.[0-9]+}"
  FAIL_REGULAR_EXPRESSION "pmon eval:")

# `pmon eval --data` on an imported UCI file (each instance its own trial) with the centroid test
# plugin: the contract keys (monitors.<name>.accuracy, baselines.majority,
# baselines.nearest_centroid) and no trial on both sides of a split.
set(_data_eval ${CMAKE_BINARY_DIR}/eval_data_cli)
file(MAKE_DIRECTORY ${_data_eval})
add_test(NAME eval_cli_data_import_lp2
  COMMAND $<TARGET_FILE:pmon> dataset import-uci
          ${CMAKE_SOURCE_DIR}/../shared/data/uci-robot-execution-failures/lp2.data
          --out ${_data_eval}/lp2.pmds)
set_tests_properties(eval_cli_data_import_lp2 PROPERTIES FIXTURES_SETUP eval_data_lp2)
add_test(NAME eval_cli_data_json
  COMMAND $<TARGET_FILE:pmon> eval --data ${_data_eval}/lp2.pmds --task classification
          --config ${CMAKE_SOURCE_DIR}/eval/configs/uci_centroid.json --monitors centroid
          --plugin-dir ${CMAKE_BINARY_DIR}/test_plugins --folds 5 --json --quiet)
set_tests_properties(eval_cli_data_json PROPERTIES FIXTURES_REQUIRED eval_data_lp2
  PASS_REGULAR_EXPRESSION "\"majority\":0\\.[0-9]+,\"nearest_centroid\":0\\.[0-9]+}.*\"monitors\":{\"centroid\":{\"accuracy\":0\\.[0-9]+.*\"trials_in_train_and_test\":0,"
  FAIL_REGULAR_EXPRESSION "pmon eval")
