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
