# Integration tests: the real shiptwin-server binary on a free loopback port (--port 0), driven by
# /usr/bin/python3 (http.client + Debian's python3-websockets). Each test bounds its own waits.
function(shiptwin_add_integration name script timeout)
  shiptwin_add_server_script(integration.${name} ${CMAKE_CURRENT_SOURCE_DIR}/${script} ${timeout}
    LABELS integration server PROPERTIES ${ARGN})
endfunction()

shiptwin_add_integration(rest test_rest.py 180)
shiptwin_add_integration(stream test_stream.py 240 RUN_SERIAL TRUE)
# The binary telemetry subprotocol shiptwin.bin.v1 (values against JSON, resume, fleet, 1008).
shiptwin_add_integration(stream_binary test_stream_binary.py 180)
shiptwin_add_integration(forecast test_forecast.py 240)
# Polar jobs: 202 + Location, progress on the stream, cells equal to forecasts, cancel, 429.
# Every test that runs polar jobs runs alone (RUN_SERIAL): job threads are SCHED_IDLE
# (server/jobs.h), so beside another CPU-bound test they would get almost no CPU.
shiptwin_add_integration(polar test_polar.py 240 RUN_SERIAL TRUE)
shiptwin_add_integration(lifecycle test_lifecycle.py 180)
shiptwin_add_integration(readme test_readme.py 180 RUN_SERIAL TRUE)
shiptwin_add_integration(fleet_load test_fleet_load.py 240 RUN_SERIAL TRUE)
# A stalled reader (queue cap, drops, 1008, RSS, the others' rate), the edge policy
# (keys, origins, CORS, rate limit, limits), hostile requests to a paused twin over real sockets,
# and --state-dir restores (bit for bit, SIGTERM, kill -9, damaged snapshots).
shiptwin_add_integration(slow_client test_slow_client.py 180 RUN_SERIAL TRUE)
shiptwin_add_integration(restore test_restore.py 240)
# tests/fixtures/state/: the snapshot files a released server wrote, restored by this build.
shiptwin_add_integration(golden_state test_golden_state.py 120)
# Every answer of a scripted session (REST and stream messages) against the served OpenAPI
# document, with python3-jsonschema and additionalProperties: false on the response schemas.
shiptwin_add_integration(contract test_contract.py 180 RUN_SERIAL TRUE)
# NMEA 0183 out: the HTTP stream and --nmea-port, every sentence through Debian's python3-nmea2
# (pynmea2) with its checksum check, signs, rates, refusals, keys, stall, deletion, shutdown.
shiptwin_add_integration(nmea test_nmea.py 240)
shiptwin_add_integration(security test_security.py 180)
# Signal K v1: discovery, the REST model, the delta stream and its subscription protocol, keys.
shiptwin_add_integration(signalk test_signalk.py 240)
shiptwin_add_integration(hostile test_hostile.py 240)
# Measured twins: JSON/CSV/NMEA batches, one-by-one rejects and their counts, refusals, the
# stream op and Signal K deltas in (keys), staleness, feed_from tracking, restore, fork.
shiptwin_add_integration(measured test_measured.py 300)
# Nothing holds the server: tiny time scales, CVODE twins and forecasts weighed by their cost,
# overloaded twins faulted, forecasts cancelled when their client goes, paged telemetry, fleet
# subscription bursts, SIGTERM with a saturated worker.
shiptwin_add_integration(no_freeze test_no_freeze.py 900 RUN_SERIAL TRUE)
