# shiptwin-server as one container (docs/deployment.md, "Compose").
#   docker compose -f docker/compose.yaml up -d --build      (or: podman-compose -f docker/compose.yaml up -d)
#   open http://localhost:8080/
# Configuration is by environment: every server flag is SHIPTWIN_<NAME> (flag > env > default);
# the image already sets SHIPTWIN_HOST=0.0.0.0, SHIPTWIN_PORT=8080, SHIPTWIN_STATIC_DIR and
# SHIPTWIN_STATE_DIR=/var/lib/shiptwin/state (the volume below).
name: shiptwin

services:
  shiptwin:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: shiptwin:latest
    restart: unless-stopped
    ports:
      # Loopback only; put a TLS-terminating proxy in front to publish it.
      - "127.0.0.1:8080:8080"
    environment:
      SHIPTWIN_SNAPSHOT_INTERVAL_S: "10"
      SHIPTWIN_SHUTDOWN_TIMEOUT_S: "8"
      SHIPTWIN_DRAIN_DELAY_S: "0"
      SHIPTWIN_HISTORY_S: "300"
      SHIPTWIN_LOG_LEVEL: "info"
      SHIPTWIN_LOG_FORMAT: "json"
      # SHIPTWIN_API_KEY: "..."            # set to require a key for every API call
      # SHIPTWIN_ALLOWED_ORIGINS: "https://twins.example.org"
      # Behind a proxy that passes the public Host (docker/nginx does), list that name too;
      # the default (localhost, 127.0.0.1, [::1]) covers http://localhost:8080/ and the probe.
      # SHIPTWIN_ALLOWED_HOSTS: "twins.example.org,localhost,127.0.0.1"
    volumes:
      - shiptwin-state:/var/lib/shiptwin/state
    # The same probe as the image's HEALTHCHECK: /readyz answers 2xx once the snapshots are
    # restored and stops doing so while the server drains.
    healthcheck:
      test: ["CMD", "/usr/local/bin/shiptwin-server", "--probe", "http://127.0.0.1:8080/readyz"]
      interval: 10s
      timeout: 5s
      start_period: 30s
      retries: 3
    stop_signal: SIGTERM
    # Longer than drain delay + --shutdown-timeout-s (0 + 8 s): the final snapshot is written
    # before the engine would send SIGKILL.
    stop_grace_period: 20s

volumes:
  shiptwin-state:
