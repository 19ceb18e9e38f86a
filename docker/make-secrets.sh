#!/usr/bin/env bash
# Make the secrets of a secure compose run, locally, into docker/secrets/
# (gitignored; never commit it): a private certificate authority, a TLS key
# and certificate per node (netem: server, DNS name "netem"; robot and
# controller: clients, for mutual TLS), a random password per side, and each
# node's Zenoh config rendered from docker/zenoh/*.json5 (TLS, user/password
# authentication, access control). Each node's folder is mounted read-only
# at /secrets in its container, and holds only what that node needs:
#
#   secrets/netem/       ca.pem key.pem cert.pem users.txt zenoh.json5 run.key
#   secrets/robot/       ca.pem key.pem cert.pem zenoh.json5 run.key
#   secrets/controller/  ca.pem key.pem cert.pem zenoh.json5 run.key
#   secrets/public/      ca.pem (what anyone may know; the tests' intruders get it)
#
# run.key is the run key every wavebed message is authenticated with (the
# nodes' --key-file; wavebed/split/protocol/keyfile.py): the same random 32 bytes for
# the three nodes. Secrets kept from before it existed get one added.
#
# It also writes docker/.env (your user and group id, if there is none yet) so
# that a plain `docker-compose -f docker/compose.yaml up` runs the nodes as you.
#
#   docker/make-secrets.sh [--force]     # keeps existing secrets unless --force
#
# Needs openssl. The CA key is thrown away once the certificates are signed:
# to rotate, run again with --force.
set -euo pipefail

HERE="$(cd "$(dirname "$0")" && pwd)"
OUT="${SECRETS_DIR:-$HERE/secrets}"
DAYS="${CERT_DAYS:-825}"
log() { echo "make-secrets: $*" >&2; }

# plain `docker-compose -f docker/compose.yaml up` then runs the nodes as you, too
if [[ -z "${SECRETS_DIR:-}" && ! -f "$HERE/.env" ]]; then
    printf 'WAVEBED_UID=%s\nWAVEBED_GID=%s\n' "$(id -u)" "$(id -g)" >"$HERE/.env"
    chmod 644 "$HERE/.env"
    log "wrote $HERE/.env (your user and group id, for plain docker-compose)"
fi
run_key() {  # the same new run key (64 hex digits, mode 600) in each node's folder
    local key
    key="$(openssl rand -hex 32)"
    for role in netem robot controller; do
        (umask 077 && printf '%s\n' "$key" >"$OUT/$role/run.key")
    done
}
if [[ -f "$OUT/netem/zenoh.json5" && "${1:-}" != "--force" ]]; then
    if [[ ! -f "$OUT/netem/run.key" ]]; then
        run_key
        log "added a run key to $OUT"
    fi
    log "$OUT exists, kept (--force makes new secrets)"
    exit 0
fi
command -v openssl >/dev/null || { log "needs openssl"; exit 1; }
umask 077
rm -rf "$OUT"
mkdir -p "$OUT"/{netem,robot,controller,public}
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }

# the certificate authority (its key lives only in $WORK)
key "$WORK/ca.key"
openssl req -x509 -new -key "$WORK/ca.key" -sha256 -days "$DAYS" -subj "/CN=wavebed local CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -out "$WORK/ca.pem" 2>/dev/null

issue() {  # issue NAME USAGE: key and certificate with CN=NAME and DNS name NAME
    local name=$1 usage=$2
    key "$OUT/$name/key.pem"
    openssl req -new -key "$OUT/$name/key.pem" -subj "/CN=$name" -out "$WORK/$name.csr" 2>/dev/null
    printf '%s\n' "basicConstraints=critical,CA:FALSE" \
        "keyUsage=critical,digitalSignature,keyEncipherment" \
        "extendedKeyUsage=$usage" "subjectAltName=DNS:$name" >"$WORK/$name.ext"
    openssl x509 -req -in "$WORK/$name.csr" -CA "$WORK/ca.pem" -CAkey "$WORK/ca.key" \
        -CAcreateserial -days "$DAYS" -sha256 -extfile "$WORK/$name.ext" \
        -out "$OUT/$name/cert.pem" 2>/dev/null
    cp "$WORK/ca.pem" "$OUT/$name/ca.pem"
}
issue netem serverAuth
issue robot clientAuth
issue controller clientAuth
cp "$WORK/ca.pem" "$OUT/public/ca.pem"

password() { openssl rand -hex 24; }
ROBOT_PASSWORD="$(password)"
CONTROLLER_PASSWORD="$(password)"
printf 'robot:%s\ncontroller:%s\n' "$ROBOT_PASSWORD" "$CONTROLLER_PASSWORD" >"$OUT/netem/users.txt"

render() {  # render TEMPLATE ROLE PASSWORD > file
    sed -e "s/@ROLE@/$2/g" -e "s/@PASSWORD@/$3/g" "$HERE/zenoh/$1"
}
run_key
render netem.json5 netem "" >"$OUT/netem/zenoh.json5"
render side.json5 robot "$ROBOT_PASSWORD" >"$OUT/robot/zenoh.json5"
render side.json5 controller "$CONTROLLER_PASSWORD" >"$OUT/controller/zenoh.json5"
# the containers run as the caller: owner-only is enough (files 600, folders 700)
chmod 700 "$OUT" "$OUT"/*
chmod 644 "$OUT/public/ca.pem" && chmod 755 "$OUT/public"
log "wrote $OUT (certificates valid $DAYS days)"
