# The tempera command in a small image, for deploy/kubernetes (or any
# container scheduler): docker build -f deploy/Dockerfile -t tempera:latest .
FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release -p tempera

FROM debian:bookworm-slim
COPY --from=build /src/target/release/tempera /usr/local/bin/tempera
WORKDIR /parts
CMD ["tempera", "--help"]
