# aeropilot servers and trainer as one image.
#
#   docker build -f deploy/Dockerfile -t aeropilot:latest .      (from the repo root)
#
# Default command: an env server on 0.0.0.0:50051 (plaintext, no token:
# --insecure-public). The same image runs the
# eval server and the trainer (see deploy/compose.yaml, deploy/k8s/).
# Data in /usr/local/share/aeropilot: configs/*.yaml (trainer) and
# baseline_gains.csv (eval server: --baseline-table; the compiled-in default
# points into the build tree, which the runtime image does not have).
# Needs a local debian:bookworm-slim; deploy/build-base-image.sh makes one when
# no registry is reachable.

# ---- build stage: Debian's -dev packages and the project's CMake -------------
FROM debian:bookworm-slim AS build
# The C++ list of tools/install_deps.sh, gtest/benchmark included so the
# build stage matches a developer machine (tests and benchmarks are not built
# here: they need the shared reference data outside the build context).
RUN apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      cmake g++ make pkg-config \
      libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler \
      libeigen3-dev libspdlog-dev libfmt-dev libcli11-dev libyaml-cpp-dev nlohmann-json3-dev \
      libgtest-dev libgmock-dev libbenchmark-dev \
      prometheus-cpp-dev \
 && rm -rf /var/lib/apt/lists/*

# Images run on other machines: never -march=native here. The project's one
# numeric level (CMakeLists.txt): an image gives the same numbers as a local
# build, and its binaries refuse to start on a CPU below the level.
ARG AEROPILOT_MARCH=x86-64-v3
ARG JOBS=2
# The programs the image ships (CMake target = binary name).
ARG AEROPILOT_PROGRAMS="aeropilot-env-server aeropilot-eval-server aeropilot-train aeropilot-health-probe aeropilot-env-stats aeropilot-evaluate"
WORKDIR /src
COPY . /src
RUN cmake -S /src -B /build -DCMAKE_BUILD_TYPE=Release \
      -DAEROPILOT_MARCH=${AEROPILOT_MARCH} \
      -DAEROPILOT_BUILD_TESTS=OFF -DAEROPILOT_BUILD_BENCH=OFF \
 && cmake --build /build -j${JOBS} --target ${AEROPILOT_PROGRAMS} \
 && mkdir -p /out/bin \
 && for p in ${AEROPILOT_PROGRAMS}; do cp /build/bin/$p /out/bin/; done \
 && strip /out/bin/* \
 && mkdir -p /out/share \
 && cp -r /src/trainer/configs /out/share/configs \
 && cp /src/server/eval/data/baseline_gains.csv /out/share/

# ---- runtime stage: shared libraries only ------------------------------------
FROM debian:bookworm-slim AS runtime
# tini is PID 1: it forwards SIGTERM to the server (which shuts down cleanly)
# and reaps zombies.
RUN apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      libgrpc++1.51 libprotobuf32 libspdlog1.10 libfmt9 libyaml-cpp0.7 tini \
      libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 \
 && rm -rf /var/lib/apt/lists/*
RUN groupadd --system --gid 10001 aeropilot \
 && useradd --system --uid 10001 --gid aeropilot --create-home \
      --home-dir /var/lib/aeropilot --shell /usr/sbin/nologin aeropilot \
 && install -d -o aeropilot -g aeropilot /var/lib/aeropilot/runs
COPY --from=build /out/bin/ /usr/local/bin/
COPY --from=build /out/share/ /usr/local/share/aeropilot/
# Fail the build, not the first start, if a runtime library is missing.
RUN if ldd /usr/local/bin/aeropilot-* | grep 'not found'; then exit 1; fi

USER aeropilot
WORKDIR /var/lib/aeropilot
# Training output goes to /var/lib/aeropilot/runs (a named volume in compose,
# a PVC or emptyDir in k8s); no VOLUME here, so server replicas leave no
# anonymous volumes behind.
EXPOSE 50051
# Every server in this image listens on 50051 inside its own container.
HEALTHCHECK --interval=5s --timeout=4s --start-period=10s --retries=3 \
  CMD ["aeropilot-health-probe", "--address", "127.0.0.1:50051", "--timeout-ms", "3000", "--quiet"]
ENTRYPOINT ["/usr/bin/tini", "--"]
# Plaintext without a token inside the container (--insecure-public: the
# server refuses 0.0.0.0 otherwise); publish it to the host's loopback only
# (-p 127.0.0.1:50051:50051), or run it with TLS and a token (docs/deploy.md).
CMD ["aeropilot-env-server", "--address", "0.0.0.0:50051", "--insecure-public"]
