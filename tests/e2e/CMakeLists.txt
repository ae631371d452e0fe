# Browser end-to-end test of the dashboard (docs/dashboard.md): Node + playwright-core (pinned in
# the root package.json, installed by `npm ci`, which the web_static target runs when missing)
# driving Debian's headless Chromium against a shiptwin-server the test starts on a free loopback
# port. Skipped (exit 77) only when no Chromium executable exists; scripts/test.sh installs it.
find_program(SHIPTWIN_NODE NAMES node nodejs)
if(NOT SHIPTWIN_NODE)
  set(SHIPTWIN_NODE node)  # not found now: ctest reports it, which is right (the test must run)
endif()
if(TARGET shiptwin-server)
  add_test(NAME e2e_dashboard
    COMMAND ${SHIPTWIN_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard_e2e.js
            --server $<TARGET_FILE:shiptwin-server>
            --static-dir ${PROJECT_SOURCE_DIR}/web_static
            --screenshot ${CMAKE_BINARY_DIR}/e2e/dashboard.png
            --time-scale 20
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e_dashboard PROPERTIES LABELS e2e SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
else()
  message(WARNING "tests/e2e: no shiptwin-server target, the dashboard e2e test is not registered")
endif()
