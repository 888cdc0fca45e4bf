# The container the Kubernetes templates run: machband built from this repository.
#   docker build -f docs/farm/Dockerfile -t machband:latest .
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked

FROM debian:bookworm-slim
COPY --from=build /src/target/release/machband /usr/local/bin/machband
ENTRYPOINT []
