# Multi-stage build of quill-server, quill-bridge, quill-viewer and quill (offline learn).
#   docker build -f deploy/Dockerfile -t quill .
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked -p quill-server -p quill-robot-bridge -p quill-viewer -p quill-cli \
 && mkdir /out && cp target/release/quill-server target/release/quill-bridge target/release/quill-viewer target/release/quill /out/

FROM debian:bookworm-slim
RUN useradd --system --create-home --home-dir /var/lib/quill quill \
 && apt-get update && apt-get install -y --no-install-recommends ca-certificates && rm -rf /var/lib/apt/lists/*
COPY --from=build /out/ /usr/local/bin/
USER quill
WORKDIR /var/lib/quill
EXPOSE 8080
CMD ["quill-server", "serve", "--config", "/etc/quill/quill.toml"]
