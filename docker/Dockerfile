# The wavebed image: one image for every role (robot, controller, netem, and
# the Rerun collector), installed from wheels fetched on the host beforehand
# (docker/build.sh), so the build needs no network: build.sh runs it with
# --network none on the local base image. Build context (build.sh makes it):
#   deps/                the dependencies' wheels and requirements.txt (pip download)
#   project/             the project's wheel (pip wheel) and scenarios/
#   rerun-collector.sh   the `rerun` service's entry point
#   as-caller.sh         the compose services' entry point: drops root to the caller
#
# BASE_IMAGE: a Debian-like image with python3 >= 3.11 and its venv module:
# wavebed-base:<hash> from docker/base-image.sh (no registry needed), or,
# where a registry is reachable, python:3.11-slim (that one lacks libgomp1
# and libquadmath0, which Pinocchio's wheels need: they are then installed
# with apt-get, so that build needs the network).
ARG BASE_IMAGE=wavebed-base

# the dependencies, in a stage of their own: the wheels never reach the image
FROM ${BASE_IMAGE} AS deps
COPY deps /wheels
RUN python3 -m venv /opt/wavebed \
 && /opt/wavebed/bin/pip install --no-index --no-cache-dir --disable-pip-version-check \
        --find-links /wheels -r /wheels/requirements.txt

FROM ${BASE_IMAGE}
RUN if ! ldconfig -p | grep -q libgomp.so.1 || ! ldconfig -p | grep -q libquadmath.so.0; then \
        apt-get update && apt-get install -y --no-install-recommends libgomp1 libquadmath0 \
        && rm -rf /var/lib/apt/lists/*; \
    fi
COPY --from=deps /opt/wavebed /opt/wavebed
# Any user id may run it (compose passes the caller's): HOME is writable, and
# matplotlib's font cache is made once here, not in every container.
ENV PATH=/opt/wavebed/bin:$PATH \
    VIRTUAL_ENV=/opt/wavebed \
    HOME=/tmp \
    MPLBACKEND=Agg \
    MPLCONFIGDIR=/var/cache/matplotlib \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    NUMBA_CACHE_DIR=/var/cache/numba
RUN python3 -c "import matplotlib.pyplot" && chmod -R a+rwX /var/cache/matplotlib \
 && rerun analytics disable >/dev/null && chmod -R a+rwX /tmp/.config
COPY rerun-collector.sh /usr/local/bin/rerun-collector
COPY as-caller.sh /usr/local/bin/as-caller
WORKDIR /wavebed
ENTRYPOINT ["wavebed"]
CMD ["--help"]
# the project last, in two layers: a code change rebuilds only these
COPY project /wavebed
RUN pip install --no-index --no-cache-dir --disable-pip-version-check --no-deps /wavebed/*.whl \
 && rm /wavebed/*.whl \
 && pip check \
 && wavebed check scenarios/paper_fig9.toml >/dev/null \
 && rerun --version >/dev/null \
 && echo "the blocks' compiled ticks, compiled once here: no node compiles at its start" \
 && wavebed sim scenarios/paper_fig9.toml --set t_end=0.5 --out /tmp/warm --no-figure --quiet \
 && wavebed sim scenarios/paper_fig9.toml --set t_end=0.5 --out /tmp/warm --force --no-figure \
        --quiet --engine python \
 && rm -rf /tmp/warm && chmod -R a+rwX /var/cache/numba
