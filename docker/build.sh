#!/usr/bin/env bash
# Build the wavebed image with no container registry and no network in the build.
#
#   docker/build.sh                                  # base from debootstrap, image wavebed:latest
#   BASE_IMAGE=python:3.11-slim docker/build.sh      # if you can pull from a registry
#
# 1. the base image: docker/base-image.sh (debootstrap + docker import, cached by
#    the hash of its recipe), unless BASE_IMAGE names one (then the build may use
#    the network, for the two system libraries python:3.11-slim lacks);
# 2. the wheels, on the host: the project's dependencies with `pip download`
#    into docker/wheels/deps (reused while pyproject.toml's dependencies are
#    unchanged) and the project itself with `pip wheel` into docker/wheels/project;
# 3. `docker build --network none` from a context of exactly the Dockerfile,
#    the wheels and the scenarios (streamed as a tar, nothing else is sent;
#    the layout is in the Dockerfile); its dependency stage is tagged
#    wavebed-deps:<hash>, so `docker image prune` keeps that slow layer.
#
# Environment: BASE_IMAGE, IMAGE (default wavebed:latest), PYTHON (the host
# Python that runs pip, default: the project's .venv or python3), PIP_PLATFORMS
# (wheel platform tags, default manylinux for glibc 2.17..2.36, i.e. bookworm),
# BUILD_NETWORK (docker build --network; default none on the local base).
set -euo pipefail

HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(dirname "$HERE")"
IMAGE="${IMAGE:-wavebed:latest}"
WHEELS="$HERE/wheels"
log() { echo "build: $*" >&2; }

if [[ -z "${PYTHON:-}" ]]; then
    if [[ -x "$ROOT/.venv/bin/python" ]]; then PYTHON="$ROOT/.venv/bin/python"; else PYTHON=python3; fi
fi
began=$SECONDS

# -- 1. base image ------------------------------------------------------------
if [[ -n "${BASE_IMAGE:-}" ]]; then
    NETWORK="${BUILD_NETWORK:-default}"
else
    BASE_IMAGE="$("$HERE/base-image.sh")"
    NETWORK="${BUILD_NETWORK:-none}"
fi
log "base image $BASE_IMAGE"

# -- 2. wheels (on the host, the only step that needs PyPI) --------------------
PLATFORMS=(${PIP_PLATFORMS:-$(for m in $(seq 36 -1 17); do echo "manylinux_2_${m}_x86_64"; done) manylinux2014_x86_64})
REQUIREMENTS="$("$PYTHON" - "$ROOT/pyproject.toml" <<'PY'
import sys, tomllib
with open(sys.argv[1], "rb") as f:
    print("\n".join(tomllib.load(f)["project"]["dependencies"]))
PY
)"
STAMP="$(printf '%s\n' "$REQUIREMENTS" "${PLATFORMS[@]}" | sha256sum | cut -c1-16)"
if [[ "$(cat "$WHEELS/deps/.stamp" 2>/dev/null)" != "$STAMP" ]]; then
    log "pip download the dependencies into docker/wheels/deps"
    rm -rf "$WHEELS/deps"
    mkdir -p "$WHEELS/deps"
    printf '%s\n' "$REQUIREMENTS" >"$WHEELS/deps/requirements.txt"
    platform_args=()
    for p in "${PLATFORMS[@]}"; do platform_args+=(--platform "$p"); done
    "$PYTHON" -m pip download --quiet --disable-pip-version-check --dest "$WHEELS/deps" \
        --only-binary=:all: --python-version 3.11 --implementation cp "${platform_args[@]}" \
        -r "$WHEELS/deps/requirements.txt"
    echo "$STAMP" >"$WHEELS/deps/.stamp"
else
    log "dependency wheels are up to date (docker/wheels/deps)"
fi
# from a clean copy of the sources (a stale build/ could add deleted modules),
# with fixed timestamps: the same sources give the same wheel, and a cached layer
SRC="$(mktemp -d)"
trap 'rm -rf "$SRC"' EXIT
tar -c -C "$ROOT" --exclude=./.venv --exclude=./.git --exclude=./build --exclude=./results \
    --exclude=./docker --exclude=./bench/results --exclude='*.egg-info' --exclude=__pycache__ \
    --exclude='.*_cache' --exclude=./.hypothesis --exclude=./bench/quick --exclude='*.so' . | tar -x -C "$SRC"
# the same sources give the same wheel: it is built again only when they change
SOURCES="$(cd "$SRC" && find . -type f -print0 | LC_ALL=C sort -z | xargs -0 sha256sum | sha256sum | cut -c1-16)"
if [[ "$(cat "$WHEELS/project/.stamp" 2>/dev/null)" == "$SOURCES" ]] && compgen -G "$WHEELS/project/*.whl" >/dev/null; then
    log "the project's wheel is up to date (docker/wheels/project)"
else
    log "pip wheel the project into docker/wheels/project"
    rm -rf "$WHEELS/project"
    SOURCE_DATE_EPOCH=315532800 "$PYTHON" -m pip wheel --quiet --disable-pip-version-check \
        --no-deps --wheel-dir "$WHEELS/project" "$SRC"
    echo "$SOURCES" >"$WHEELS/project/.stamp"
fi

# -- 3. the image, built with no network ----------------------------------------
context() {
    tar -c --owner=0 --group=0 \
        -C "$HERE" Dockerfile rerun-collector.sh as-caller.sh \
        -C "$WHEELS" deps project \
        -C "$ROOT" --transform 's,^scenarios,project/scenarios,' scenarios
}
build() { docker build --network "$NETWORK" --build-arg "BASE_IMAGE=$BASE_IMAGE" "$@" - >&2; }
# the installed dependencies get a tag of their own, so `docker image prune`
# keeps them (they are the slow layer: a rebuild of the project reuses them)
DEPS_IMAGE="wavebed-deps:$(printf '%s %s' "$STAMP" "$BASE_IMAGE" | sha256sum | cut -c1-12)"
log "docker build $DEPS_IMAGE (the dependencies, network: $NETWORK)"
context | build --target deps --tag "$DEPS_IMAGE"
log "docker build $IMAGE (network: $NETWORK)"
context | build --tag "$IMAGE"
log "$IMAGE built in $((SECONDS - began)) s"
