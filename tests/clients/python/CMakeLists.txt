# The Python client (clients/python): its README's examples run as written after the documented
# venv install (offline, into a temporary folder), error mapping, stream resume through a proxy
# that cuts connections, the shiptwin.bin.v1 decoder against JSON frames, the OpenAPI coverage
# and schema checks. The real shiptwin-server on a free loopback port, /usr/bin/python3 with
# Debian's packages only (scripts/install-deps.sh test installs python3-venv, -pip, -setuptools,
# -wheel). Each test bounds its own waits.
set(_py /usr/bin/python3)
set(_env
  "SHIPTWIN_SERVER_BIN=$<TARGET_FILE:shiptwin-server>"
  "SHIPTWIN_STATIC_DIR=${PROJECT_SOURCE_DIR}/web_static"
  "SHIPTWIN_SANITIZER=${SHIPTWIN_SANITIZER}"
  "PYTHONDONTWRITEBYTECODE=1")

function(shiptwin_add_client_test name script timeout)
  add_test(NAME client.python.${name} COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/${script})
  set_tests_properties(client.python.${name} PROPERTIES
    LABELS "integration;client" ENVIRONMENT "${_env}" TIMEOUT ${timeout} ${ARGN})
endfunction()

shiptwin_add_client_test(readme test_readme.py 240)
shiptwin_add_client_test(errors test_errors.py 120)
shiptwin_add_client_test(stream_resume test_stream_resume.py 180)
shiptwin_add_client_test(binary test_binary.py 120)
shiptwin_add_client_test(openapi test_openapi.py 120)
shiptwin_add_client_test(client test_client.py 120)
