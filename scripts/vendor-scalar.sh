#!/usr/bin/env bash
# Vendors the API reference page's script (Scalar's standalone bundle, MIT) from the npm
# registry into server/assets/scalar/, so that /docs renders on an air-gapped robot cell.
# The tarball is checked against its registry integrity hash; the bundle is stored gzipped
# (gzip -n: no name or time stamp, so the same version gives the same bytes).
#   bash scripts/vendor-scalar.sh            # the pinned version
set -euo pipefail
cd "$(dirname "$0")/.."
version=1.82.1
integrity='sha512-rvZ3aXSrolQ6gqF8Th8agEAwb5/17ZbvEHQoYgZjPA19X35SRul8OcdWIyXsfjNCdGcDMI0mif2JgHgYJnbedw=='
out=server/assets/scalar
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$work" && npm pack -q "@scalar/api-reference@$version" >/dev/null)
tarball="$work/scalar-api-reference-$version.tgz"
got="sha512-$(openssl dgst -sha512 -binary "$tarball" | base64 -w0)"
[ "$got" = "$integrity" ] || { echo "integrity mismatch: $got" >&2; exit 1; }
tar -xzf "$tarball" -C "$work" package/dist/browser/standalone.js package/package.json
mkdir -p "$out"
# The bundle's styles name Scalar's font host in @font-face rules, which the browser asks
# for even with `withDefaultFonts: false` (the page's CSP refuses them, and the console
# fills with errors): the rules name the fonts installed locally instead.
sed -e 's#url(https://fonts\.scalar\.com/inter-[a-z-]*\.woff2) format("woff2")#local("Inter")#g' \
    -e 's#url(https://fonts\.scalar\.com/mono-[a-z-]*\.woff2) format("woff2")#local("JetBrains Mono")#g' \
    "$work/package/dist/browser/standalone.js" >"$work/standalone.js"
if grep -q "fonts\.scalar\.com" "$work/standalone.js"; then
  echo "the bundle still names fonts.scalar.com: update the rewrite above" >&2; exit 1
fi
gzip -n -9 -c "$work/standalone.js" >"$out/standalone.js.gz"
echo "vendored @scalar/api-reference $version: $(sha256sum "$work/package/dist/browser/standalone.js" | cut -d' ' -f1) (standalone.js), $(sha256sum "$work/standalone.js" | cut -d' ' -f1) (with the font rewrite)"
