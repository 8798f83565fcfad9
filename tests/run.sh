#!/usr/bin/env bash
# Install everything the tests need, then run them. This is the README's test command and
# what CI runs (.ci/run). Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install --quiet --disable-pip-version-check -e ".[test,bench]"
exec python3 -m pytest -q "$@"
