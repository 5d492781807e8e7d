# Sourced by .ci/run: what `specgraph view`'s tests need. Debian's headless Chromium and its
# WebDriver (tests/view.rs drives them; never a downloaded browser), and the front end's npm
# packages for .ci/test-viewer.sh (lint + unit tests). Idempotent: a no-op when installed.
ci_apt chromium chromium-driver
if [ ! -d viewer/node_modules ] || [ viewer/package-lock.json -nt viewer/node_modules/.package-lock.json ]; then
    echo "ci: npm ci (viewer/)"
    (cd viewer && ci_quiet npm ci --no-audit --no-fund)
fi
