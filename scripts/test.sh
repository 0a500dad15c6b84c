#!/usr/bin/env bash
# The whole test run on a fresh machine that has only Python: a venv in .venv, the project with
# its test extra, Chromium for the browser replay tests (Debian's package, installed when missing
# and we are root), the linter (ruff, configured in pyproject.toml), then pytest. Arguments are
# passed on to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/python -m pip install -q -e '.[test]'
if ! command -v chromium >/dev/null 2>&1 && ! command -v chromium-browser >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "scripts/test.sh: installing Debian's chromium for the browser replay tests" >&2
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  else
    echo "scripts/test.sh: the browser replay tests need Chromium, which is not installed;" \
         "install it (for example 'sudo apt-get install chromium') and run this again" >&2
    exit 1
  fi
fi
.venv/bin/ruff check .
exec .venv/bin/python -m pytest -q "$@"
