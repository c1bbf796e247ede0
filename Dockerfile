# Multi-stage build of the one `comeback` binary. No Docker engine runs on
# the development machines; this is checked on machines that have one:
#   docker build -t comeback . && docker run --rm -p 8080:8080 comeback
FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked -p comeback

FROM debian:bookworm-slim
WORKDIR /opt/comeback
COPY --from=build /src/target/release/comeback /usr/local/bin/comeback
COPY configs ./configs
COPY scenarios ./scenarios
COPY maps ./maps
ENTRYPOINT ["comeback"]
CMD ["sim"]
