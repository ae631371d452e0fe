# Tests mirror sources: unit/<folder> per source folder; integration/ and probe/ (the real server
# on loopback: REST, streams, raw-socket protocol probes); e2e/ (browser); web/ (the dashboard's
# pure modules under node --test); deploy/ (manifests and two replicas behind nginx); fuzz/
# (libFuzzer, clang only, -DSHIPTWIN_FUZZ=ON or scripts/fuzz.sh); clients/python/ (the Python
# client of clients/python against the real server).
foreach(dir unit/core unit/api unit/server integration probe e2e web deploy clients/python)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
if(SHIPTWIN_FUZZ)
  add_subdirectory(fuzz)
endif()
