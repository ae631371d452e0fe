# Deployment tests (docs/deployment.md). The container test is not here: it builds the image,
# which compiles the whole project again (scripts/container-test.sh).
find_program(SHIPTWIN_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT SHIPTWIN_SYSTEM_PYTHON)
  set(SHIPTWIN_SYSTEM_PYTHON /usr/bin/python3)  # Debian's, which sees python3-yaml/-websockets
endif()

# Dockerfile, compose, nginx routing and Kubernetes manifests carry what docs/deployment.md describes.
add_test(NAME deploy.manifests
  COMMAND ${SHIPTWIN_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/manifests_test.py
          --root ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy.manifests PROPERTIES LABELS deploy TIMEOUT 60)

# Two replicas behind Debian's nginx on loopback (about 10 s); skipped (77) without nginx.
if(TARGET shiptwin-server)
  add_test(NAME deploy.scaleout
    COMMAND ${SHIPTWIN_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/scaleout_test.py
            --server $<TARGET_FILE:shiptwin-server> --root ${PROJECT_SOURCE_DIR})
  set_tests_properties(deploy.scaleout PROPERTIES LABELS deploy TIMEOUT 180 SKIP_RETURN_CODE 77)
endif()
