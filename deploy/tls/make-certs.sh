#!/usr/bin/env bash
# Makes a private CA and the certificates of a repose deployment over TLS with
# mutual authentication (zenoh's rustls: X.509 v3, SAN checked, never the CN;
# leaf certificates not CAs; PKCS#8 keys). For tests and first deployments:
# production certificates come from your own PKI with the same properties.
#
#   deploy/tls/make-certs.sh OUT_DIR
#
# OUT_DIR gets ca.pem, and for each of router, server, client, admin, intruder a .pem
# and a .key. The router's certificate names what ROUTER_SAN says, by default
# 127.0.0.1 and localhost (the host part of `tls/HOST:PORT` is what a client
# verifies): `ROUTER_SAN=IP:10.0.0.10,DNS:router.lab make-certs.sh out` for a
# router on the network. The common names are
# what the router's access control matches: `repose-server` may serve the cell,
# `repose-client` may ask it, `repose-admin` may also write grasp databases,
# `repose-intruder` is a valid certificate the ACL
# grants nothing (the tests use it).
set -euo pipefail
out=${1:?usage: make-certs.sh OUT_DIR}
mkdir -p "$out"
cd "$out"
openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days 3650 -sha256 \
  -subj "/CN=repose test CA" -addext "basicConstraints=critical,CA:TRUE" \
  -addext "keyUsage=critical,keyCertSign,cRLSign" 2>/dev/null
leaf() { # name common-name extended-key-usage subject-alt-names
  openssl req -newkey rsa:2048 -nodes -keyout "$1.key" -out "$1.csr" -subj "/CN=$2" 2>/dev/null
  printf 'basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature,keyEncipherment\nextendedKeyUsage=%s\nsubjectAltName=%s\n' \
    "$3" "$4" > "$1.ext"
  openssl x509 -req -in "$1.csr" -CA ca.pem -CAkey ca.key -CAcreateserial -out "$1.pem" -days 825 \
    -sha256 -extfile "$1.ext" 2>/dev/null
  rm -f "$1.csr" "$1.ext"
}
leaf router repose-router serverAuth,clientAuth "${ROUTER_SAN:-IP:127.0.0.1,DNS:localhost}"
leaf server repose-server clientAuth,serverAuth "DNS:repose-server"
leaf client repose-client clientAuth "DNS:repose-client"
leaf admin repose-admin clientAuth "DNS:repose-admin"
leaf intruder repose-intruder clientAuth "DNS:repose-intruder"
echo "certificates in $out"
