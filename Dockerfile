# mcmot serve in a container. The build stage runs the Makefile's own `make build` (venv with
# the pinned torch wheel, then `cargo build --release`), so the image is built exactly as a
# developer builds. Not built or run here: this project's machines have no Docker.
#
#   docker build -t mcmot .
#   docker run --rm -p 8080:8080 mcmot

FROM rust:1-bookworm AS build
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3 python3-venv \
    && rm -rf /var/lib/apt/lists/*
# The venv's absolute path is in the binary's rpath (build.rs), so the runtime stage keeps it.
WORKDIR /opt/mcmot
COPY . .
RUN make build

FROM debian:bookworm-slim
WORKDIR /opt/mcmot
# libtorch (and the CUDA libraries the wheel ships) at the path the rpath names.
COPY --from=build /opt/mcmot/.venv /opt/mcmot/.venv
COPY --from=build /opt/mcmot/target/release/mcmot /usr/local/bin/mcmot
COPY configs ./configs
COPY models ./models
# The bundled config listens on loopback; a container must listen on all its interfaces.
ENV MCMOT_SERVE_LISTEN=0.0.0.0:8080
EXPOSE 8080
STOPSIGNAL SIGTERM
CMD ["mcmot", "serve", "--config", "configs/serve.toml"]
