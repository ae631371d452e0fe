# Tests mirror sources: unit/<folder> per source folder, integration/ (real sockets on loopback),
# golden/ (small data with stated tolerances), e2e/ (browser), fuzz/ (libFuzzer, clang only).
foreach(dir unit/core unit/api unit/server integration e2e)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
