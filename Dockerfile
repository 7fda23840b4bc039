# mcmot serve, CPU only (the CUDA image is Dockerfile.cuda). Not built or run here: this
# project's machines have no Docker; tests/deploy_manifests.rs lints and checks this file.
#
#   docker build -t mcmot:0.1.0 .
#   docker run --rm -p 8080:8080 mcmot:0.1.0
#
# Why torch comes from PyTorch's CPU index and not PyPI: PyPI's Linux torch wheel is the CUDA
# build, and CUDA cannot be pruned out of it afterwards: its libtorch_cpu.so itself needs
# libcudart and libcupti, and libtorch.so needs libtorch_cuda.so and so cuBLAS, cuDNN, NCCL...
# (about 3 GB). The CPU wheel of the same version has no CUDA in it at all.

# Keep in step with the Makefile's TORCH_VERSION (a test checks it).
ARG TORCH_VERSION=2.15.0

FROM rust:1.95.0-bookworm AS build
ARG TORCH_VERSION
ARG TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu
# Debian's own packages of this pinned release; pinning each version too would only break
# the build at Debian's next security update.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends python3 python3-venv \
    && rm -rf /var/lib/apt/lists/*
# The venv's absolute path ends up in the binary's rpath (build.rs), so the runtime stage puts
# torch's libraries at this same path. Torch first: the slow layer stays cached across edits.
WORKDIR /opt/mcmot
RUN python3 -m venv .venv \
    && .venv/bin/pip install --no-cache-dir --index-url "$TORCH_INDEX_URL" "torch==${TORCH_VERSION}" \
    && test ! -e .venv/lib/python3.11/site-packages/torch/lib/libtorch_cuda.so
# What the Makefile exports for tch: link against the venv's torch.
ENV LIBTORCH_USE_PYTORCH=1 \
    PATH=/opt/mcmot/.venv/bin:$PATH
COPY . .
RUN cargo build --release --locked
# Only torch's shared libraries, at the rpath's path; no Python is needed to run.
RUN mkdir -p /stage \
    && cp -a --parents .venv/lib/python3.11/site-packages/torch/lib /stage/

FROM debian:bookworm-20261027-slim
# curl for the HEALTHCHECK; libgomp1 backs up the OpenMP that torch's lib dir ships.
# hadolint ignore=DL3008
RUN apt-get update \
    && apt-get install -y --no-install-recommends curl libgomp1 \
    && rm -rf /var/lib/apt/lists/* \
    && groupadd --gid 10001 mcmot \
    && useradd --uid 10001 --gid 10001 --no-create-home --home-dir /nonexistent \
        --shell /usr/sbin/nologin mcmot
WORKDIR /opt/mcmot
COPY --from=build /stage/ /opt/mcmot/
COPY --from=build /opt/mcmot/target/release/mcmot /usr/local/bin/mcmot
COPY configs ./configs
COPY models ./models
# Fails the build here, not at the first start, if a library does not resolve.
RUN ["mcmot", "--version"]
# The bundled config listens on loopback; a container must listen on all its interfaces.
# Nothing is written to the image: HOME (for anything that wants one) is /tmp.
ENV MCMOT_SERVE_LISTEN=0.0.0.0:8080 \
    HOME=/tmp
USER 10001:10001
EXPOSE 8080
STOPSIGNAL SIGTERM
# For plain Docker; Kubernetes ignores it and uses the probes of deploy/mcmot.yaml.
HEALTHCHECK --interval=10s --timeout=3s --start-period=60s --retries=3 \
    CMD ["curl", "-fsS", "-o", "/dev/null", "http://127.0.0.1:8080/healthz"]
ENTRYPOINT ["mcmot"]
CMD ["serve", "--config", "configs/serve.toml"]
