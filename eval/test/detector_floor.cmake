# Runs `pmon detector calibrate --json` (ARGS, a ;-list) and checks its cross-validated figures:
# hits / labelled >= MIN_HIT_RATE and false alarms per minute <= MAX_FA_PER_MIN.
#   cmake -DPMON=… -DARGS="detector;calibrate;--data;D.pmds;…" -DMIN_HIT_RATE=0.3
#         -DMAX_FA_PER_MIN=4 -P detector_floor.cmake
execute_process(COMMAND ${PMON} ${ARGS} OUTPUT_VARIABLE out ERROR_VARIABLE err
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "pmon ${ARGS} failed (${rc}): ${err}")
endif()
string(JSON hits GET "${out}" hits)
string(JSON labelled GET "${out}" labelled)
string(JSON fa_per_min GET "${out}" false_alarms_per_minute)
string(JSON detector GET "${out}" detector)
# hits / labelled >= MIN_HIT_RATE, in integer arithmetic (per mille)
string(REGEX REPLACE "^0?\\.([0-9])([0-9]?)([0-9]?).*$" "\\1\\2\\3" _permille "${MIN_HIT_RATE}000")
math(EXPR need "${labelled} * ${_permille}")
math(EXPR have "${hits} * 1000")
message(STATUS "hits ${hits} / ${labelled}, ${fa_per_min} false alarms per minute; detector ${detector}")
if(have LESS need)
  message(FATAL_ERROR "hit rate ${hits}/${labelled} under the floor ${MIN_HIT_RATE}")
endif()
if(fa_per_min GREATER MAX_FA_PER_MIN)
  message(FATAL_ERROR "${fa_per_min} false alarms per minute, more than ${MAX_FA_PER_MIN}")
endif()
