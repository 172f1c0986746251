#!/usr/bin/env bash
# Reproduces this folder from the npm registry: three.js r147 (MIT, LICENSE), the last release with the classic
# (non-module) builds the offline viewer needs: ES modules do not load from file:// pages. Checks SHA256SUMS.
set -euo pipefail
cd "$(dirname "$0")"
tmp=$(mktemp -d)
(cd "$tmp" && npm pack --silent three@0.147.0 >/dev/null && tar xzf three-0.147.0.tgz)
cp "$tmp/package/build/three.min.js" "$tmp/package/examples/js/loaders/GLTFLoader.js" \
   "$tmp/package/examples/js/controls/OrbitControls.js" "$tmp/package/LICENSE" .
rm -rf "$tmp"
sha256sum -c SHA256SUMS
