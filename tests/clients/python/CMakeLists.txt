# The Python client (clients/python): its README's examples run as written after the documented
# venv install (offline, into a temporary folder), error mapping, stream resume through a proxy
# that cuts connections, the shiptwin.bin.v1 decoder against JSON frames, the OpenAPI coverage
# and schema checks. The real shiptwin-server on a free loopback port, /usr/bin/python3 with
# Debian's packages only (scripts/install-deps.sh test installs python3-venv, -pip, -setuptools,
# -wheel). Each test bounds its own waits.
function(shiptwin_add_client_test name script timeout)
  shiptwin_add_server_script(client.python.${name} ${CMAKE_CURRENT_SOURCE_DIR}/${script} ${timeout}
    LABELS integration client PROPERTIES ${ARGN})
endfunction()

# The two that run polar jobs run alone: job threads are SCHED_IDLE (server/jobs.h), so beside
# another CPU-bound test they would get almost no CPU.
shiptwin_add_client_test(readme test_readme.py 240 RUN_SERIAL TRUE)
shiptwin_add_client_test(errors test_errors.py 120)
shiptwin_add_client_test(stream_resume test_stream_resume.py 180)
shiptwin_add_client_test(binary test_binary.py 120)
shiptwin_add_client_test(openapi test_openapi.py 120)
shiptwin_add_client_test(client test_client.py 120 RUN_SERIAL TRUE)
