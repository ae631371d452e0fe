cmake_minimum_required(VERSION 3.25)
project(shiptwin VERSION 0.1.0 DESCRIPTION "Live digital twins of a ship with fins-rudder VSC"
        LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
# -O2 for Release (CMake's default -O3 is not what the figures were measured with).
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

option(SHIPTWIN_BUILD_TESTS "Build the test suite" ON)
option(SHIPTWIN_BUILD_BENCH "Build the micro benchmarks" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(Warnings)
include(Dependencies)

# Dependency direction: server -> api -> core (README.md, "What is in the box"). The link lines enforce it.
add_subdirectory(core)
add_subdirectory(api)
add_subdirectory(server)
add_subdirectory(tools)
add_subdirectory(web_static)
if(SHIPTWIN_BUILD_TESTS)
  enable_testing()
  include(Testing)
  add_subdirectory(tests)
endif()
if(SHIPTWIN_BUILD_BENCH)
  add_subdirectory(bench)
endif()
