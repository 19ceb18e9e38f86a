#!/usr/bin/env bash
# Make the base image locally, with no container registry: a minimal Debian
# root filesystem from debootstrap (minbase + python3, python3-venv,
# ca-certificates, and the two runtime libraries Pinocchio's wheels expect
# from the system: libgomp1, libquadmath0), fed to `docker import`.
#
#   docker/base-image.sh            # prints the image name, e.g. wavebed-base:3f2a9c1e04b7
#
# The tag is a hash of this file (the recipe), so an image made from the same
# recipe is reused and a changed recipe makes a new one. Needs root (debootstrap
# chroots) and Debian's package archive; the mirror is the one this machine's
# apt uses (or DEBIAN_MIRROR=...). Progress goes to stderr, the name to stdout.
set -euo pipefail

SUITE=bookworm
PACKAGES=python3,python3-venv,ca-certificates,libgomp1,libquadmath0
HERE="$(cd "$(dirname "$0")" && pwd)"
HASH="$(sha256sum "$HERE/base-image.sh" | cut -c1-12)"
IMAGE="wavebed-base:$HASH"

log() { echo "base-image: $*" >&2; }

if docker image inspect "$IMAGE" >/dev/null 2>&1; then
    log "$IMAGE exists, reused"
    echo "$IMAGE"
    exit 0
fi

mirror() {  # the first Debian archive URI this machine's apt uses
    if [[ -n "${DEBIAN_MIRROR:-}" ]]; then echo "$DEBIAN_MIRROR"; return; fi
    local uri
    uri="$(cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources \
        2>/dev/null | grep -v '^\s*#' | grep -oE '(https?|file)://[^ ]*/debian/?' \
        | grep -v security | head -n1 || true)"
    echo "${uri:-http://deb.debian.org/debian}"
}

if [[ "$(id -u)" != 0 ]]; then
    log "debootstrap needs root: run with sudo"
    exit 1
fi
if ! command -v debootstrap >/dev/null; then
    log "installing debootstrap"
    apt-get install -y -qq debootstrap >&2 || { apt-get update -qq >&2 && apt-get install -y -qq debootstrap >&2; }
fi

MIRROR="$(mirror)"
ROOTFS="$HERE/rootfs/$HASH"
rm -rf "$ROOTFS"
mkdir -p "$ROOTFS"
trap 'rm -rf "$ROOTFS"' EXIT
log "debootstrap $SUITE from $MIRROR (a few minutes)"
began=$SECONDS
debootstrap --variant=minbase --include="$PACKAGES" "$SUITE" "$ROOTFS" "$MIRROR" >&2
# smaller and reproducible-ish: no package cache, lists, docs or logs
rm -rf "$ROOTFS"/var/cache/apt/archives/*.deb "$ROOTFS"/var/lib/apt/lists/* \
    "$ROOTFS"/usr/share/doc/* "$ROOTFS"/usr/share/man/* "$ROOTFS"/var/log/*.log \
    "$ROOTFS"/var/cache/debconf/*-old
log "docker import as $IMAGE"
tar -C "$ROOTFS" --numeric-owner -c . | docker import \
    --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
    --change 'ENV LANG=C.UTF-8' \
    --change 'CMD ["/bin/bash"]' \
    --message "debootstrap --variant=minbase --include=$PACKAGES $SUITE" \
    - "$IMAGE" >&2
log "done in $((SECONDS - began)) s"
echo "$IMAGE"
