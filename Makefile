# mcmot: every target sets up what it needs (the pinned libtorch venv, the build) on first use.
TORCH_VERSION := 2.15.0
VENV          := .venv
PYTHON        := $(VENV)/bin/python
TORCH_STAMP   := $(VENV)/.torch-$(TORCH_VERSION)
# What scripts/bench_pytorch.py needs beside torch (the bench test runs it too).
BENCH_STAMP   := $(VENV)/.bench-requirements
# What tests/deploy_manifests.rs runs to check deploy/ and the Dockerfiles offline.
DEPLOY_STAMP  := $(VENV)/.deploy-requirements
# What the Python client (clients/python) and tests/python_client.rs need: httpx, mypy.
CLIENT_STAMP  := $(VENV)/.client-requirements
# What tests/openapi_client.rs runs: openapi-python-client, which generates a client from the spec.
OPENAPI_STAMP := $(VENV)/.openapi-requirements
# torchvision for tests/train_init_backbone.rs, --no-deps on top of the pinned torch.
TORCHVISION_STAMP := $(VENV)/.torchvision-requirements
# TrackEval for tests/export_trackeval.rs, in a venv of its own: it needs numpy < 2.
EVAL_VENV       := .venv-eval
TRACKEVAL_STAMP := $(EVAL_VENV)/.trackeval-requirements
# What tests/viewer_browser.rs drives: Debian's Chromium, headless (a system package: root).
CHROMIUM      := /usr/bin/chromium
# What tests/python_client_video.rs makes its H.264 test videos with: Debian's ffmpeg (root).
FFMPEG        := /usr/bin/ffmpeg
# What scripts/cluster.sh runs for tests/cluster.rs (the session store and the router), and
# what tests/deploy_manifests.rs checks deploy/haproxy.cfg with: Debian's packages (root).
REDIS         := /usr/bin/redis-server
HAPROXY       := /usr/sbin/haproxy
# tch builds against the venv's torch; its python must come first on PATH.
export LIBTORCH_USE_PYTORCH := 1
export PATH := $(abspath $(VENV))/bin:$(PATH)
BIN := target/release/mcmot
DEMO_DIR := out/demo

.PHONY: setup build test demo train-default fmt clippy bench clean-venv

setup: $(TORCH_STAMP) $(BENCH_STAMP)

$(TORCH_STAMP):
	python3 -m venv $(VENV)
	$(PYTHON) -m pip install --quiet --upgrade pip setuptools
	$(PYTHON) -m pip install --quiet torch==$(TORCH_VERSION)
	touch $@

$(BENCH_STAMP): $(TORCH_STAMP) scripts/requirements-bench.txt
	$(PYTHON) -m pip install --quiet -r scripts/requirements-bench.txt
	touch $@

$(DEPLOY_STAMP): $(TORCH_STAMP) scripts/requirements-deploy.txt
	$(PYTHON) -m pip install --quiet -r scripts/requirements-deploy.txt
	touch $@

$(CLIENT_STAMP): $(TORCH_STAMP) scripts/requirements-client.txt
	$(PYTHON) -m pip install --quiet -r scripts/requirements-client.txt
	touch $@

$(OPENAPI_STAMP): $(TORCH_STAMP) scripts/requirements-openapi.txt
	$(PYTHON) -m pip install --quiet -r scripts/requirements-openapi.txt
	touch $@

$(TORCHVISION_STAMP): $(TORCH_STAMP) $(BENCH_STAMP) scripts/requirements-torchvision.txt
	$(PYTHON) -m pip install --quiet --no-deps -r scripts/requirements-torchvision.txt
	touch $@

$(TRACKEVAL_STAMP): scripts/requirements-trackeval.txt
	python3 -m venv $(EVAL_VENV)
	$(EVAL_VENV)/bin/python -m pip install --quiet --no-deps -r scripts/requirements-trackeval.txt
	touch $@

$(CHROMIUM):
	DEBIAN_FRONTEND=noninteractive apt-get update --quiet
	DEBIAN_FRONTEND=noninteractive apt-get install --quiet --yes chromium

$(FFMPEG):
	DEBIAN_FRONTEND=noninteractive apt-get update --quiet
	DEBIAN_FRONTEND=noninteractive apt-get install --quiet --yes ffmpeg

$(REDIS):
	DEBIAN_FRONTEND=noninteractive apt-get update --quiet
	DEBIAN_FRONTEND=noninteractive apt-get install --quiet --yes redis-server

$(HAPROXY):
	DEBIAN_FRONTEND=noninteractive apt-get update --quiet
	DEBIAN_FRONTEND=noninteractive apt-get install --quiet --yes haproxy

build: $(TORCH_STAMP)
	cargo build --release

test: $(TORCH_STAMP) $(BENCH_STAMP) $(DEPLOY_STAMP) $(CLIENT_STAMP) $(OPENAPI_STAMP) $(TORCHVISION_STAMP) $(TRACKEVAL_STAMP) $(CHROMIUM) $(FFMPEG) $(REDIS) $(HAPROXY)
	cargo fmt --check
	cargo clippy --all-targets -- -D warnings
	cargo test --no-fail-fast

demo: build
	bash scripts/demo.sh $(BIN) $(DEMO_DIR)

# Retrains the bundled model from scratch with its four-stage recipe and tunes it (about 3 h on 2 idle cores by the stages' rates, not yet timed end to end).
train-default: build
	bash scripts/train_default.sh $(BIN) out/train-default

# Our model vs PyTorch eager, the matmul peak, decode and HTTP end to end: one table.
bench: build $(BENCH_STAMP)
	$(BIN) bench --model models/default.safetensors

fmt:
	cargo fmt

clean-venv:
	rm -rf $(VENV) $(EVAL_VENV)
