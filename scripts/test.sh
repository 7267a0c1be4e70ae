#!/usr/bin/env bash
# The README's test command after `pip install -e ".[dev]"`: installs what the tests need beyond
# pip (Debian's `chromium` for the browser test) when it is missing, then type-checks and runs
# the tests. Extra arguments go to pytest (`scripts/test.sh tests/test_report_browser.py`).
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v chromium >/dev/null 2>&1; then
    if [ "$(id -u)" -eq 0 ]; then
        echo "scripts/test.sh: chromium not on PATH; installing Debian's chromium package" >&2
        export DEBIAN_FRONTEND=noninteractive
        apt-get update -q
        apt-get install -y -q --no-install-recommends chromium
    elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
        echo "scripts/test.sh: chromium not on PATH; installing Debian's chromium package (sudo)" >&2
        sudo -n env DEBIAN_FRONTEND=noninteractive apt-get update -q
        sudo -n env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends chromium
    else
        echo "scripts/test.sh: chromium is not on PATH and this user cannot install it" \
            "(not root, no passwordless sudo)." >&2
        echo "  Install it as root: apt-get update && apt-get install -y --no-install-recommends chromium" >&2
        echo "  The browser test (tests/test_report_browser.py) needs it and is never skipped." >&2
        exit 1
    fi
    command -v chromium >/dev/null 2>&1 || {
        echo "scripts/test.sh: chromium still not on PATH after apt-get install" >&2
        exit 1
    }
fi

python -m mypy
python -m pytest -n 2 "$@"
