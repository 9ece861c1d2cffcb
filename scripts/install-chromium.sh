#!/usr/bin/env bash
# Installs Debian's Chromium and its WebDriver (chromedriver) for the browser tests
# (tests/it/browser.rs), when they are missing. Idempotent: does nothing when both are present.
set -euo pipefail
if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then
    exit 0
fi
echo "install-chromium: installing chromium and chromium-driver"
export DEBIAN_FRONTEND=noninteractive
apt-get update -q >/dev/null
apt-get install -y -q --no-install-recommends chromium chromium-driver fonts-dejavu-core >/dev/null
command -v chromium >/dev/null && command -v chromedriver >/dev/null
echo "install-chromium: $(chromium --version 2>/dev/null || echo chromium), $(chromedriver --version | head -n1)"
