# latticeray HTTP service. Multi-stage: compile with the Rust toolchain (SQLite is
# compiled in by rusqlite's `bundled` feature, so the runtime needs no system library
# beyond glibc), run from debian-slim as a non-root user.
#
#   docker build -t latticeray .
#   docker run -p 8080:8080 -v latticeray-data:/data [-e LATTICERAY_TOKEN=…] latticeray

FROM rust:1-slim-bookworm AS build
WORKDIR /src
# Dependencies first, in their own layer: placeholder sources with the same targets. The
# cargo configuration comes along: it sets the target CPU level the code is tuned for.
COPY Cargo.toml Cargo.lock ./
COPY .cargo ./.cargo
# The test binary's placeholder stays: Cargo.toml names it, and the image builds no tests.
RUN mkdir -p src benches tests/integration \
 && echo 'fn main() {}' > src/main.rs \
 && touch src/lib.rs \
 && echo 'fn main() {}' > tests/integration/main.rs \
 && for b in tracers resample surface render reconstruction; do echo 'fn main() {}' > "benches/$b.rs"; done \
 && cargo build --release --locked --bin latticeray \
 && rm -rf src benches
COPY src ./src
COPY benches ./benches
# The placeholders' build outputs are older than the real sources only by mtime: touch.
RUN touch src/main.rs src/lib.rs \
 && cargo build --release --locked --bin latticeray \
 && strip target/release/latticeray

FROM debian:bookworm-slim
RUN useradd --system --uid 10001 --user-group --home-dir /data --no-create-home latticeray \
 && mkdir -p /data \
 && chown latticeray:latticeray /data
COPY --from=build /src/target/release/latticeray /usr/local/bin/latticeray
USER latticeray
WORKDIR /data
VOLUME ["/data"]
EXPOSE 8080
# No curl in the image: the binary checks its own /healthz.
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
  CMD ["latticeray", "healthcheck", "--addr", "127.0.0.1:8080"]
ENTRYPOINT ["latticeray"]
CMD ["serve", "--addr", "0.0.0.0:8080", "--data", "/data"]
