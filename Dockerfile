# gta1 server image. Build:  docker build -t gta1 .
# Run:    docker run -p 8000:8000 -v gta1-hf:/data/hf gta1 --model HelloKKMe/GTA1-7B
# The build step is the README's: cargo build --release --locked --bin gta1

FROM rust:1-bookworm AS build
# libjpeg-turbo's decoder (JPEG decoded as Pillow does) is compiled by the mozjpeg-sys crate with the C
# compiler alone; nasm, when present, adds its SIMD code (same pixels, faster decoding).
RUN apt-get update && apt-get install -y --no-install-recommends nasm && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin gta1

# trixie's libdnnl3.6 package (oneDNN 3.7.2, installed as the versioned libdnnl.so.3.6 and .so.3.7), which gta1
# finds at run time by its versioned names for its fast matrix products (docs/performance.md).
FROM debian:trixie-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates curl libdnnl3.6 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --create-home --uid 10001 gta1 \
 && mkdir -p /data/hf && chown gta1:gta1 /data/hf
COPY --from=build /src/target/release/gta1 /usr/local/bin/gta1
USER gta1
# The Hugging Face cache (downloaded checkpoints) lives on a volume so restarts do not download again.
ENV HF_HOME=/data/hf GTA1_HOST=0.0.0.0 GTA1_PORT=8000
VOLUME ["/data/hf"]
EXPOSE 8000
# Loading and warming a 7B model on CPU takes minutes: give it a long start period.
HEALTHCHECK --interval=30s --timeout=5s --start-period=900s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8000/health || exit 1
ENTRYPOINT ["gta1", "serve"]
