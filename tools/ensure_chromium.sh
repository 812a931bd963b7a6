#!/usr/bin/env bash
# Make sure a `chromium` binary is on PATH, for the headless-browser tests (pytest -m browser).
# Idempotent: does nothing when chromium is already there. Installs it with apt when run as root;
# otherwise says what to run and exits non-zero. Called by `make test` before pytest.
set -euo pipefail

if command -v chromium >/dev/null 2>&1; then
    exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
    echo "ensure_chromium: 'chromium' is not on PATH and this is not root, so it cannot be installed." >&2
    echo "ensure_chromium: install it with: sudo apt-get update && sudo apt-get install -y chromium" >&2
    echo "ensure_chromium: (the browser tests are skipped without it)" >&2
    exit 1
fi

if ! command -v apt-get >/dev/null 2>&1; then
    echo "ensure_chromium: 'chromium' is not on PATH and apt-get is not available; install Chromium by hand." >&2
    exit 1
fi

export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq chromium >/dev/null

if ! command -v chromium >/dev/null 2>&1; then
    echo "ensure_chromium: apt-get installed the package but 'chromium' is still not on PATH." >&2
    exit 1
fi
