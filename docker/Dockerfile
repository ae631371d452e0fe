# shiptwin-server image (docs/deployment.md). Multi-stage:
#   build    Release build with the project's preset, then the unit tests (ctest -L unit)
#   runtime  debian:bookworm-slim with the server, the assembled dashboard and the shared
#            libraries the server binary links (found with ldd in the build stage), non-root
#
# Docker:  docker build -f docker/Dockerfile -t shiptwin .
# Podman (these machines, see docs/deployment.md):
#          podman build --format docker --isolation chroot --pull=never -f docker/Dockerfile -t shiptwin .
# Layers are ordered from least to most often changed: packages, uPlot, CMake files, sources.
#
# The dashboard's chart library comes from the build context's node_modules/uplot, the package
# `npm ci` installs from package-lock.json (scripts/run.sh, scripts/test.sh and the CMake build
# run it; .dockerignore lets only that package through). The image build itself fetches nothing
# but Debian packages.

# ---------------------------------------------------------------------------------------------
FROM debian:bookworm-slim AS build
# The build packages of scripts/install-deps.sh without the benchmark library (bench is off here).
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      build-essential cmake pkg-config libeigen3-dev libsundials-dev libboost-dev \
      nlohmann-json3-dev libgtest-dev libgmock-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY node_modules/uplot/ node_modules/uplot/
COPY CMakeLists.txt CMakePresets.json ./
COPY cmake/ cmake/
COPY core/ core/
COPY api/ api/
COPY server/ server/
COPY tools/ tools/
COPY web_static/ web_static/
COPY scenarios/ scenarios/
# The wave calibration tables a core unit test compares the compiled table with.
COPY docs/wave-calibration/ docs/wave-calibration/
COPY tests/ tests/
# The release preset is the one CI builds (warnings as errors, -O2); its build preset uses 2 jobs.
RUN cmake --preset release -DSHIPTWIN_BUILD_BENCH=OFF \
 && cmake --build --preset release
# Unit tests only (no sockets, no browser); the integration and e2e tests run in CI.
RUN ctest --test-dir build/release -L unit --output-on-failure --timeout 600
# What goes into the runtime stage: the server, the servable dashboard files, and the Debian
# packages that own the shared libraries the server links (read from ldd, so the list follows
# the link line instead of being kept by hand).
RUN set -e; mkdir -p /out/bin /out/web_static; \
    cp build/release/server/shiptwin-server /out/bin/; \
    strip /out/bin/shiptwin-server; \
    cp -r web_static/. /out/web_static/; \
    rm -f /out/web_static/CMakeLists.txt /out/web_static/*.cmake; \
    test -f /out/web_static/index.html; test -f /out/web_static/vendor/uPlot.iife.min.js; \
    for lib in $(ldd /out/bin/shiptwin-server | awk '$3 ~ /^\// {print $3}'); do \
      dpkg -S "$lib" 2>/dev/null || dpkg -S "$(readlink -f "$lib")"; \
    done | cut -d: -f1 | sort -u > /out/runtime-packages; \
    echo "runtime packages:"; cat /out/runtime-packages

# ---------------------------------------------------------------------------------------------
FROM debian:bookworm-slim AS runtime
COPY --from=build /out/runtime-packages /tmp/runtime-packages
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive xargs -a /tmp/runtime-packages apt-get install -y -q --no-install-recommends \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin /var/log/apt /var/log/dpkg.log /tmp/runtime-packages
# A fixed numeric uid/gid so Kubernetes' runAsNonRoot and fsGroup can name it.
RUN groupadd --gid 10001 shiptwin \
 && useradd --uid 10001 --gid shiptwin --home-dir /var/lib/shiptwin --no-create-home \
            --shell /usr/sbin/nologin shiptwin \
 && mkdir -p /var/lib/shiptwin/state \
 && chown -R shiptwin:shiptwin /var/lib/shiptwin
COPY --from=build /out/bin/shiptwin-server /usr/local/bin/shiptwin-server
COPY --from=build /out/web_static/ /usr/share/shiptwin/web_static/
# Every flag is also SHIPTWIN_<NAME> (flag > environment > default). Inside a container the
# server must listen on all interfaces; publish the port with -p 127.0.0.1:8080:8080 or similar.
ENV SHIPTWIN_HOST=0.0.0.0 \
    SHIPTWIN_PORT=8080 \
    SHIPTWIN_STATIC_DIR=/usr/share/shiptwin/web_static \
    SHIPTWIN_STATE_DIR=/var/lib/shiptwin/state \
    SHIPTWIN_LOG_FORMAT=json
# Fails the image build if a shared library is missing, and shows the version in the build log.
RUN ! ldd /usr/local/bin/shiptwin-server | grep -q 'not found' \
 && /usr/local/bin/shiptwin-server --version
USER 10001:10001
WORKDIR /var/lib/shiptwin
EXPOSE 8080
VOLUME ["/var/lib/shiptwin/state"]
STOPSIGNAL SIGTERM
# The server's own client (the image has no curl): exit 0 only when /readyz answers 2xx, i.e.
# after the restore and not while draining. The container port is 8080 (SHIPTWIN_PORT above).
HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=3 \
  CMD ["/usr/local/bin/shiptwin-server", "--probe", "http://127.0.0.1:8080/readyz"]
ENTRYPOINT ["/usr/local/bin/shiptwin-server"]
