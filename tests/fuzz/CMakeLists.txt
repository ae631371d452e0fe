# tests/fuzz: libFuzzer targets (README.md here), clang only, each built with
# -fsanitize=fuzzer,address,undefined (UB aborts):
#   fuzz_http_request  raw bytes -> request line + headers + body -> the edge's head checks
#                      (Transfer-Encoding, Host) and server::Router (a pure function over an
#                      in-memory registry: api::MatchRoute, the route's body / query parsers,
#                      the handlers) -> checks on the verdicts and the answer
#   fuzz_client_op     WebSocket client messages -> api::ParseClientOp
#   fuzz_snapshot      snapshot files and single record payloads -> api::DecodeSnapshot /
#                      DecodeSnapshotPayload -> restore, step, re-encode
#   fuzz_measurements  measurement bodies -> the JSON, stream-op items, Signal K, CSV and NMEA
#                      parsers of api/measurements.h -> checks on items and rejections
# Seed corpora: corpus/<target>/ (written by make_corpus, from tests/unit/api's hostile table).
#
# Two ways in:
#  - scripts/fuzz.sh configures THIS folder as its own project (cmake -S tests/fuzz): it compiles
#    only core/, api/ and the router's plain-C++ part of server/ (no Beast sessions, no tests, no
#    dashboard), which keeps the CI build small. SHIPTWIN_FUZZ defaults to ON there.
#  - From the main tree, as tests/fuzz with -DSHIPTWIN_FUZZ=ON (OFF by default) and clang.
# Either way the sources are compiled here again, instrumented (-fsanitize=fuzzer-no-link), so the
# ordinary targets of the main tree stay as they are.
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.25)
  project(shiptwin_fuzz LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
  get_filename_component(SHIPTWIN_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
  list(APPEND CMAKE_MODULE_PATH ${SHIPTWIN_ROOT}/cmake)
  set(SHIPTWIN_BUILD_TESTS OFF)
  set(SHIPTWIN_BUILD_BENCH OFF)
  option(SHIPTWIN_FUZZ "Build the libFuzzer targets (clang only)" ON)
  include(Warnings)
  include(Dependencies)
else()
  option(SHIPTWIN_FUZZ "Build the libFuzzer targets (clang only)" OFF)
  set(SHIPTWIN_ROOT ${PROJECT_SOURCE_DIR})
endif()

if(NOT SHIPTWIN_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(WARNING "SHIPTWIN_FUZZ needs clang (libFuzzer); configure with CXX=clang++. "
                  "No fuzz targets are built.")
  return()
endif()
if(SHIPTWIN_SANITIZER STREQUAL "tsan")
  message(WARNING "SHIPTWIN_FUZZ uses ASan; it cannot be combined with TSan. No fuzz targets.")
  return()
endif()

set(_fuzz_flags -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                -fno-omit-frame-pointer -g -O1)

# core/ (all of it: a twin needs CVODE too), api/ and the parts of server/ that the router uses.
# None of these includes Boost.Beast/Asio.
file(GLOB _core_sources CONFIGURE_DEPENDS ${SHIPTWIN_ROOT}/core/*.cpp)
file(GLOB _api_sources CONFIGURE_DEPENDS ${SHIPTWIN_ROOT}/api/*.cpp)
set(_server_sources)
foreach(f router twin_registry scheduler cost_model twin_entry measured history_ring stream_sink
          prometheus static_files http_policy config snapshotter logging signalk_rest jobs)
  list(APPEND _server_sources ${SHIPTWIN_ROOT}/server/${f}.cpp)
endforeach()

add_library(shiptwin_fuzz_support STATIC ${_core_sources} ${_api_sources} ${_server_sources})
target_include_directories(shiptwin_fuzz_support PUBLIC ${SHIPTWIN_ROOT})
target_compile_options(shiptwin_fuzz_support PUBLIC ${_fuzz_flags})
target_compile_definitions(shiptwin_fuzz_support PRIVATE SHIPTWIN_VERSION="fuzz"
                                                         SHIPTWIN_BUILD_TYPE="fuzz")
target_link_options(shiptwin_fuzz_support PUBLIC -fsanitize=address,undefined)
target_link_libraries(shiptwin_fuzz_support
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads shiptwin_flags
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunlinsoldense_shared
          SUNDIALS::sunmatrixdense_shared)

foreach(target fuzz_http_request fuzz_client_op fuzz_snapshot fuzz_measurements)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE shiptwin_fuzz_support)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()

# Writes the seed corpora and dictionaries (run by hand after a wire change; the output is
# committed): make_corpus <tests/fuzz>.
add_executable(make_corpus make_corpus.cpp ${SHIPTWIN_ROOT}/tests/unit/api/hostile_inputs.cpp)
target_link_libraries(make_corpus PRIVATE shiptwin_fuzz_support)
target_link_options(make_corpus PRIVATE -fsanitize=address,undefined)
