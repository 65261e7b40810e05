# The batch image that assets/cluster/k8s_indexed_job.yaml names: the `optiworld` binary
# without the editor (no Bevy, no display needed) and the bundled scenes.
#
#   docker build -f Containerfile -t optiworld:latest .      (or: podman build …)
#   docker tag optiworld:latest REGISTRY/optiworld:latest && docker push REGISTRY/optiworld:latest
#
# then set the Job's `image:` to REGISTRY/optiworld:latest. The build flags are the ones
# CI tests the core with (`cargo test --release --no-default-features`, .ci/run).

FROM docker.io/library/rust:1.95-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY src src
COPY assets assets
COPY scenes scenes
RUN cargo build --release --locked --no-default-features --bin optiworld

FROM docker.io/library/debian:bookworm-slim
RUN apt-get update && apt-get install -y --no-install-recommends ca-certificates \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/target/release/optiworld /usr/local/bin/optiworld
COPY scenes /opt/optiworld/scenes
COPY assets /opt/optiworld/assets
# `scenes` resolves here (the bundled scenes); cases name their scenes by path.
WORKDIR /opt/optiworld
CMD ["optiworld", "--help"]
