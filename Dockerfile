# syntax=docker/dockerfile:1
# gta1 server image (CPU). Build:  deploy/build-image.sh -t gta1   (docker, else podman/buildah; docs/deploy.md)
# Run:    docker run -p 8000:8000 -v gta1-hf:/data/hf gta1 --model HelloKKMe/GTA1-7B
# The image runs with a read-only root (`--read-only`): it writes only to /data/hf (the checkpoints) and /tmp.

FROM rust:1-bookworm AS build
# deploy/build-image.sh sets it with the crates fetched beforehand and mounted, so the build needs no network.
ARG CARGO_NET_OFFLINE=false
# libjpeg-turbo's decoder (JPEG decoded as Pillow does) is compiled by the mozjpeg-sys crate with the C
# compiler alone; nasm, when present, adds its SIMD code (same pixels, faster decoding).
RUN apt-get update && apt-get install -y --no-install-recommends nasm && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# The `dist` profile: release code without debug info (Cargo.toml). The target folder is a build cache kept
# between builds (only gta1 itself is compiled again after a change); the binary is copied out of it.
RUN --mount=type=cache,id=gta1-target-cpu,target=/src/target \
    cargo build --profile dist --locked --bin gta1 \
 && install -D target/dist/gta1 /out/gta1

# trixie's libdnnl3.6 package (oneDNN 3.7.2, installed as the versioned libdnnl.so.3.6 and .so.3.7), which gta1
# finds at run time by its versioned names for its fast matrix products (docs/performance.md).
FROM debian:trixie-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates curl libdnnl3.6 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --no-log-init --create-home --uid 10001 --user-group gta1 \
 && mkdir -p /data/hf && chown 10001:10001 /data/hf
COPY --from=build /out/gta1 /usr/local/bin/gta1
# Numeric, so that Kubernetes' runAsNonRoot can check it.
USER 10001:10001
# The Hugging Face cache (downloaded checkpoints) lives on a volume so restarts do not download again. A
# container listens on all its interfaces (the binary's own default is loopback).
ENV HF_HOME=/data/hf GTA1_HOST=0.0.0.0 GTA1_PORT=8000
VOLUME ["/data/hf"]
EXPOSE 8000
STOPSIGNAL SIGTERM
# Loading and warming a 7B model on CPU takes minutes: give it a long start period.
HEALTHCHECK --interval=30s --timeout=5s --start-period=900s --retries=3 \
  CMD curl -fsS "http://127.0.0.1:${GTA1_PORT:-8000}/health" || exit 1
ENTRYPOINT ["gta1", "serve"]
