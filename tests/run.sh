#!/usr/bin/env bash
# Install everything the tests need, then run them. This is the README's test command and
# what CI runs (.ci/run). Extra arguments go to the main pytest run.
#   Debian packages: the AVR toolchain and simavr (the real firmware on an emulated ATmega328P),
#   g++ (the compiled contact step, [contact] step = "native"), and Chromium (the meshcat page
#   looked at in a headless browser).
#   Python packages: the project with every extra (all: tune, view, can, serial, logs, sweep,
#   dask, ray, bench) and the test tools (test), and the example plugin package.
set -euo pipefail
cd "$(dirname "$0")/.."
DEBS="gcc-avr avr-libc binutils-avr simavr libsimavr-dev libelf-dev pkg-config make gcc g++ chromium"
missing=$(for p in $DEBS; do dpkg-query -W -f='${Status}\n' "$p" 2>/dev/null | grep -q "install ok installed" || echo "$p"; done)
if [ -n "$missing" ]; then
    if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
    echo "installing Debian packages: $missing"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq $missing >/dev/null
fi
python3 -m pip install --quiet --disable-pip-version-check -e ".[all,test]"
# The out-of-tree plugin example, installed on its own as a third party would (tests/test_plugin_package.py).
python3 -m pip install --quiet --disable-pip-version-check ./docs/examples/biped-adrc-leso
# The full suite on the main python3, then the fast part on every other supported CPython the
# machine has (tests/other_pythons.sh; absent versions are skipped). Both must pass; the main
# suite's exit status wins when it failed.
main=0
python3 -m pytest -q "$@" || main=$?
others=0
bash tests/other_pythons.sh || others=$?
if [ "$main" != 0 ]; then exit "$main"; fi
exit "$others"
