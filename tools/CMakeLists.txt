# tools: command-line programs built on api/ and core/ (no server code).
#   shiptwin-sim      batch simulation of a scenario file, the paper's Tables 1-2 (and under model
#                     mismatch), the estimator over a recorded log (track)
#   shiptwin-openapi  writes the OpenAPI document (for linting and publishing)
add_library(shiptwin_sim_lib STATIC sim_run.cpp paper.cpp track.cpp polar_run.cpp)
target_include_directories(shiptwin_sim_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shiptwin_sim_lib PUBLIC shiptwin_api shiptwin_flags Threads::Threads)

add_executable(shiptwin-sim sim_main.cpp)
target_link_libraries(shiptwin-sim PRIVATE shiptwin_sim_lib shiptwin_flags)

add_executable(shiptwin-openapi openapi_main.cpp)
target_link_libraries(shiptwin-openapi PRIVATE shiptwin_api shiptwin_flags)
