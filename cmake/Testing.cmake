# shiptwin_add_gtest(NAME SOURCES src... LIBS lib... [LABELS l...] [TIMEOUT s])
# One GoogleTest executable registered with ctest test by test (gtest_discover_tests).
include(GoogleTest)
function(shiptwin_add_gtest name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main shiptwin_flags)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  # gtest_discover_tests passes PROPERTIES through a generated script that splits lists, so only
  # a first label would survive: join them into one ("unit-core"). `ctest -L` matches labels as
  # regular expressions, so `ctest -L core` and `ctest -L unit` both select it.
  list(JOIN T_LABELS "-" _labels)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${_labels}" TIMEOUT ${T_TIMEOUT}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endfunction()

# shiptwin_add_server_script(NAME SCRIPT TIMEOUT LABELS l... [ENV var=value...] [PROPERTIES p...])
# A Python script against the real shiptwin-server on a free loopback port, run by Debian's
# /usr/bin/python3 (its python3-websockets and friends; PyPI is not reachable): the server binary,
# the dashboard's files and the sanitizer in its environment, plus ENV; PROPERTIES are further
# test properties (e.g. RUN_SERIAL TRUE). The script bounds its own waits.
function(shiptwin_add_server_script name script timeout)
  cmake_parse_arguments(T "" "" "LABELS;ENV;PROPERTIES" ${ARGN})
  add_test(NAME ${name} COMMAND /usr/bin/python3 ${script})
  set(_env
    "SHIPTWIN_SERVER_BIN=$<TARGET_FILE:shiptwin-server>"
    "SHIPTWIN_STATIC_DIR=${PROJECT_SOURCE_DIR}/web_static"
    ${T_ENV}
    "SHIPTWIN_SANITIZER=${SHIPTWIN_SANITIZER}"
    "PYTHONDONTWRITEBYTECODE=1")
  set_tests_properties(${name} PROPERTIES
    LABELS "${T_LABELS}" ENVIRONMENT "${_env}" TIMEOUT ${timeout} ${T_PROPERTIES})
endfunction()
