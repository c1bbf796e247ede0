# Multi-stage build of the one `comeback` binary; the console is built in.
# No Docker engine runs on the development machines: scripts/test checks
# what can be checked without one (backend/tests/deploy.rs). On a machine
# with Docker (README, "Run on a rover"):
#   docker build --build-arg COMEBACK_GIT_COMMIT=$(git rev-parse --short=12 HEAD) -t comeback .
#   docker run --rm -p 8080:8080 -v comeback-data:/var/lib/comeback comeback
FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
ARG COMEBACK_GIT_COMMIT=unknown
ARG SOURCE_DATE_EPOCH=0
ENV COMEBACK_GIT_COMMIT=${COMEBACK_GIT_COMMIT} SOURCE_DATE_EPOCH=${SOURCE_DATE_EPOCH}
RUN scripts/build-release

FROM debian:bookworm-slim
# curl for the HEALTHCHECK only; the binary needs no system library.
RUN apt-get update \
    && apt-get install -y --no-install-recommends curl \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --user-group --groups dialout,video \
        --home-dir /var/lib/comeback --shell /usr/sbin/nologin comeback \
    && mkdir -p /var/lib/comeback \
    && chown comeback:comeback /var/lib/comeback
COPY --from=build /src/target/release/comeback /usr/local/bin/comeback
# The read-only defaults, where the binary looks for them
# (/usr/local/bin/../share/comeback).
COPY configs /usr/local/share/comeback/configs
COPY scenarios /usr/local/share/comeback/scenarios
COPY maps /usr/local/share/comeback/maps
# Runs, maps, calibration profiles: the data folder, on a volume.
ENV COMEBACK_DATA_DIR=/var/lib/comeback COMEBACK_BIND=0.0.0.0:8080
VOLUME /var/lib/comeback
WORKDIR /var/lib/comeback
USER comeback
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD curl -fsS http://127.0.0.1:8080/api/health || exit 1
ENTRYPOINT ["comeback"]
CMD ["sim", "--bind", "0.0.0.0:8080", "--data-dir", "/var/lib/comeback"]
