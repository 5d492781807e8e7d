#!/usr/bin/env bash
# The viewer's front end: type check (lint), unit tests, and a check that the committed built
# assets (viewer/dist/, embedded by the Rust binary) are what the sources build to.
set -euo pipefail
cd "$(dirname "$0")/../viewer"
npx tsc --noEmit
npx vitest run
tmp=$(mktemp -d)
npx vite build --outDir "$tmp" >/dev/null
diff -r "$tmp" dist >/dev/null || { echo "viewer/dist/ is stale: run 'npm run build' in viewer/ and commit it" >&2; rm -rf "$tmp"; exit 1; }
rm -rf "$tmp"
echo "viewer: front end checks passed"
