# Multi-stage build: compile with the Rust toolchain, run from a small image.
FROM rust:1-slim-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY src ./src
COPY benches ./benches
RUN cargo build --release --locked --bin latticeray

FROM debian:bookworm-slim
RUN useradd --system --uid 10001 --home-dir /data latticeray && mkdir -p /data && chown latticeray /data
COPY --from=build /src/target/release/latticeray /usr/local/bin/latticeray
USER latticeray
VOLUME ["/data"]
ENTRYPOINT ["latticeray"]
