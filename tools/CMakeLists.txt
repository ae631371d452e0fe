# tools: command-line programs built on api/ and core/ (no server code).
#   shiptwin-sim      batch simulation of a scenario file, and the paper's Tables 1-2
#   shiptwin-openapi  writes the OpenAPI document (for linting and publishing)
add_executable(shiptwin-openapi openapi_main.cpp)
target_link_libraries(shiptwin-openapi PRIVATE shiptwin_api shiptwin_flags)
