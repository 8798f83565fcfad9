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
# The full suite on the main python3 and, beside it at the lowest priority, the fast part on
# every other supported CPython the machine has (tests/other_pythons.sh; absent versions are
# skipped): the main suite leaves a core idle much of the time (emulators, subprocesses, paced
# runs), and it passes beside two `nice -n 19` busy loops, which is what the others are to it.
# The others' lines are printed after the main suite's. Both must pass; the main suite's exit
# status wins when it failed.
others_log=$(mktemp)
# ionice's idle class too where there is one: three venvs' installs write a few GB.
lowest="nice -n 19"; if command -v ionice >/dev/null 2>&1; then lowest="$lowest ionice -c 3"; fi
$lowest bash tests/other_pythons.sh >"$others_log" 2>&1 &
others_pid=$!
main=0
python3 -m pytest -q "$@" || main=$?
others=0
wait "$others_pid" || others=$?
cat "$others_log"
rm -f "$others_log"
if [ "$main" != 0 ]; then exit "$main"; fi
exit "$others"
