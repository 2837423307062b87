#!/usr/bin/env bash
# wood3dd's control server beyond loopback: TLS only. On this machine's own
# non-loopback IPv4 address (127.0.0.0/8 is all loopback, so it is the first
# address of global scope; none: skipped, exit 77): the self-signed
# certificate made at first start (mode 0600, its SHA-256 fingerprint in
# the log, control.json and `ctl console-url`, the same after a restart),
# HTTPS with curl --cacert and --pinnedpubkey, the viewfinder stream over
# TLS, plain HTTP refused, `wood3d ctl` over TLS. Then on loopback a
# certificate the config names (RSA 2048, made by openssl(1)), and bad
# files: each a clear error naming the file.
# Usage: control_tls.sh WOOD3DD WOOD3D CONFIG
set -u
wood3dd=$1 wood3d=$2 config=$3
work=$(mktemp -d) pid=
cleanup() { if [ -n "$pid" ]; then kill -9 "$pid" 2>/dev/null; fi; rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; if [ -f "$work/log" ]; then tail -20 "$work/log"; fi; exit 1; }
ip=$(ip -4 -o addr show scope global 2>/dev/null | awk '{ split($4, a, "/"); print a[1]; exit }')
[ -n "$ip" ] || { echo "SKIP: no non-loopback IPv4 address on this machine (ip -4 addr show scope global)"; exit 77; }
command -v openssl >/dev/null || fail "openssl(1) not found: run scripts/install-deps.sh"
echo "listening on $ip"
cp "$config" "$work/c.toml"
sed -i "s/^open_at_launch = .*/open_at_launch = false/; s/^exit_when_done = .*/exit_when_done = false/; s/^port = .*/port = 0/; s/^listen = .*/listen = \"$ip\"/; s/^clock = .*/clock = \"real\"/" "$work/c.toml"
data="$work/data"
start_daemon() {  # CONFIG
  "$wood3dd" --config "$1" --data-dir "$data" >"$work/log" 2>&1 &
  pid=$!
  for _ in $(seq 100); do grep -q '"url"' "$data/control.json" 2>/dev/null && kill -0 "$pid" 2>/dev/null && break; sleep 0.1; done
  [ -f "$data/control.json" ] || fail "no control.json"
}
stop_daemon() { kill -TERM "$pid"; wait "$pid"; pid=; rm -f "$data/control.json"; }
field() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1])).get(sys.argv[2], ""))' "$data/control.json" "$1"; }

start_daemon "$work/c.toml"
url=$(field url) token=$(cat "$data/token") cert=$data/tls/certificate.pem
[[ $url == https://$ip:* ]] || fail "url $url"
[ "$(stat -c %a "$cert")" = 600 ] && [ "$(stat -c %a "$data/tls/key.pem")" = 600 ] \
  || fail "certificate/key modes $(stat -c %a "$cert" "$data/tls/key.pem")"
openssl x509 -in "$cert" -noout -text >"$work/cert.txt" || fail "the certificate does not parse"
grep -q "IP Address:$ip" "$work/cert.txt" || fail "the certificate does not name $ip: $(grep -A1 'Alternative' "$work/cert.txt")"
grep -q "ASN1 OID: prime256v1" "$work/cert.txt" || fail "not an EC P-256 key"
fp=$(openssl x509 -in "$cert" -noout -fingerprint -sha256 | cut -d= -f2)
[ "$(field tls_fingerprint)" = "$fp" ] || fail "control.json fingerprint $(field tls_fingerprint), openssl says $fp"
grep -q "TLS certificate SHA-256 fingerprint $fp" "$work/log" || fail "fingerprint not printed beside the console link"
"$wood3d" ctl console-url --data-dir "$data" >"$work/link" || fail "console-url"
[ "$(sed -n 1p "$work/link")" = "$url/#token=$token" ] || fail "console-url link: $(cat "$work/link")"
[ "$(sed -n 2p "$work/link")" = "TLS certificate SHA-256 fingerprint $fp" ] || fail "console-url fingerprint: $(cat "$work/link")"

# HTTPS: the certificate as the only authority, and pinned by its public key.
curl -sf --cacert "$cert" -H "Authorization: Bearer $token" "$url/v1/status" | grep -q '"state": "idle"' \
  || fail "status over https with --cacert"
curl -sf --cacert "$cert" "$url/" | grep -qi "<html" || fail "the page over https"
pin=sha256//$(openssl x509 -in "$cert" -noout -pubkey | openssl pkey -pubin -outform der | openssl dgst -sha256 -binary | base64)
curl -sf -k --pinnedpubkey "$pin" -H "Authorization: Bearer $token" "$url/v1/status" >/dev/null || fail "pinned public key refused"
curl -sf -k --pinnedpubkey "sha256//AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA=" "$url/" >/dev/null && fail "a wrong pin accepted"
curl -sf "$url/" >/dev/null 2>&1 && fail "the self-signed certificate passed the system's authorities"
# Plain HTTP on the same port: no HTTP answer at all (the token never goes out in clear).
plain=${url/https:/http:}
code=$(curl -s -m 5 -o /dev/null -w '%{http_code}' -H "Authorization: Bearer $token" "$plain/v1/status")
[ "$code" = 000 ] || fail "plain HTTP answered $code"
kill -0 "$pid" || fail "the daemon died on a plain HTTP request"

# wood3d ctl over TLS (the certificate from control.json), and the viewfinder.
"$wood3d" ctl start --data-dir "$data" --species walnut --specimen tls | grep -q '"accepted": "start"' || fail "ctl start over TLS"
for _ in $(seq 50); do "$wood3d" ctl status --data-dir "$data" | grep -q '"state": "armed"' && break; sleep 0.2; done
curl -s -m 6 --cacert "$cert" -H "Authorization: Bearer $token" "$url/v1/preview/stream.mjpg" -o "$work/stream" || true
frames=$(grep -ac "Content-Type: image/jpeg" "$work/stream")
[ "$frames" -ge 2 ] || fail "viewfinder over TLS: $frames frames in 6 s"
echo "viewfinder over TLS: $frames frames in 6 s"
"$wood3d" ctl finish --data-dir "$data" >/dev/null || fail "ctl finish over TLS"
out=$("$wood3d" ctl status --url "$url" --token-file "$data/token" 2>&1) && fail "ctl trusted an unknown certificate: $out"
"$wood3d" ctl status --url "$url" --token-file "$data/token" --cacert "$cert" >/dev/null || fail "ctl --url --cacert"
stop_daemon
# A restart keeps the certificate (the fingerprint the operator compared).
start_daemon "$work/c.toml"
[ "$(field tls_fingerprint)" = "$fp" ] || fail "the fingerprint changed across a restart"
stop_daemon

# On loopback: plain HTTP, unless the config names a certificate.
openssl req -x509 -newkey rsa:2048 -nodes -days 30 -subj /CN=bench -addext "subjectAltName=IP:127.0.0.1" \
  -keyout "$work/own.key" -out "$work/own.crt" 2>/dev/null || fail "openssl req"
sed "s/^listen = .*/listen = \"127.0.0.1\"/" "$work/c.toml" >"$work/lo.toml"
start_daemon "$work/lo.toml"
[[ $(field url) == http://127.0.0.1:* ]] || fail "loopback url $(field url)"
stop_daemon
sed "s|^token_file = .*|&\ntls_certificate = \"own.crt\"\ntls_key = \"own.key\"|" "$work/lo.toml" >"$work/own.toml"
start_daemon "$work/own.toml"
url=$(field url)
own_fp=$(openssl x509 -in "$work/own.crt" -noout -fingerprint -sha256 | cut -d= -f2)
[[ $url == https://127.0.0.1:* ]] && [ "$(field tls_fingerprint)" = "$own_fp" ] || fail "the named certificate: $url $(field tls_fingerprint)"
curl -sf --cacert "$work/own.crt" -H "Authorization: Bearer $token" "$url/v1/status" >/dev/null || fail "https with the named certificate"
stop_daemon

# Bad files: refused at start, the file named.
bad() {  # WHAT EXPECTED-TEXT
  "$wood3dd" --config "$work/bad.toml" --data-dir "$data" >"$work/log" 2>&1 && fail "$1: the daemon started"
  grep -q -- "$2" "$work/log" || fail "$1: $(tail -3 "$work/log")"
}
echo "not a certificate" >"$work/junk.crt"
sed "s/own.crt/junk.crt/" "$work/own.toml" >"$work/bad.toml"
bad "junk certificate" "tls_certificate $work/junk.crt: not a PEM certificate"
sed "s/own.crt/missing.crt/" "$work/own.toml" >"$work/bad.toml"
bad "missing certificate" "missing.crt"
openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$work/other.key" 2>/dev/null
sed "s/own.key/other.key/" "$work/own.toml" >"$work/bad.toml"
bad "another key" "tls_key $work/other.key: not the key of tls_certificate $work/own.crt"
grep -v "^tls_key" "$work/own.toml" >"$work/bad.toml"
bad "certificate without key" "tls_certificate = \"own.crt\": needs tls_key too"
echo "ok: https on $ip (fingerprint $fp), plain HTTP refused, ctl over TLS, named certificate, bad files"
