#!/usr/bin/env bash
# The fast part of the test suite on every other supported CPython this machine has.
# tests/run.sh runs the full suite on the main `python3`, then this script. Each supported
# version (3.10-3.13, what requires-python in pyproject.toml says) other than the main one:
#   * found as pyenv's newest 3.X.Y (`$(pyenv root)/versions/3.X.Y/bin/python`), else as
#     `python3.X` on PATH (checked by running it: a pyenv shim of a version that is not selected
#     fails and does not count);
#   * absent: one line, `python 3.X: not on this machine, skipped`, and no failure;
#   * present: its own virtual environment in ${XDG_CACHE_HOME:-$HOME/.cache}/biped-adrc/venv-3.X
#     (kept between runs; outside the repository), `pip install -e ".[$EXTRAS]"` into it (every
#     extra but Dask and Ray; done again only when the interpreter, the checkout's path or
#     pyproject.toml changed), then
#     pytest on the FAST files below. The venv's own editable install lives in the venv's
#     site-packages, so the main interpreter's editable install is untouched (checked at the end).
# Exit status: non-zero when a present version's tests fail; a present version that cannot be
# set up (venv or pip install fails) is a failure in CI (CI=true) and a warning elsewhere (a
# developer may be offline). Arguments are passed to each of these pytest runs.
# BIPED_ADRC_OTHER_PYTHONS="3.12 3.13" limits the versions tried; set it empty to try none.
#
# The fast part: pure unit tests that need nothing from Debian (no AVR toolchain, simavr,
# g++/native contact step, Chromium), no Dask/Ray, no pty/serial/CAN emulators or wall-clock
# pacing, and start no long CLI runs. They exercise what differs between Python versions and
# their wheels (numpy, scipy, cvxpy, pinocchio, example-robot-data, mujoco, hypothesis, TOML
# parsing via tomllib/tomli): observers, controllers, references, gains, tuning certificates
# (cvxpy), config/params reference and errors, metrics, perturbation, plant (pinocchio, and the
# MuJoCo twin: hence the bench extra), disturbance, the serial protocol codec, the loop, the
# paper preset and the built-in scenarios (195 tests). Measured on the 2-core machine, one
# version at a time: 110-200 s of tests per version (its first run builds the compiled contact
# step against that version's Pinocchio wheel, most of it), 60-75 s for a first install (a later
# run skips it); the versions now run side by side, as many as the machine has cores.
# Left out (run on the main python3 only): test_contact (native g++ step), test_firmware
# (simavr), test_view/test_report (Chromium, figures), test_sweep (Dask/Ray), test_can,
# test_serial_transport, test_backend_swap, test_realtime, test_logs (emulators, ptys, timing,
# subprocesses; 15-35 s each), and the CLI end-to-end files (test_cli_*, test_compare,
# test_tune_cli, test_docs_commands, test_bench, test_plugin_package).
set -uo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd -P)

FAST="observers controllers references gains tuning config_reference metrics perturbation plant
      disturbance serial_protocol loop paper_preset scenarios"
EXTRAS="tune,view,can,serial,logs,sweep,bench,test"
SUPPORTED="3.10 3.11 3.12 3.13"
VERSIONS=${BIPED_ADRC_OTHER_PYTHONS-$SUPPORTED}
CACHE="${XDG_CACHE_HOME:-$HOME/.cache}/biped-adrc"
# No time limit on a version's tests, as on the main suite's: their time is the machine's load
# (110-430 s beside the main suite; beside it and two busy loops at their own nice level, over 600).
INSTALL_TIMEOUT=600   # seconds per version's venv + pip install (about 60 the first time; the network)

fast_files=()
for f in $FAST; do fast_files+=("tests/test_$f.py"); done

main_minor=$(python3 -c 'import sys; print("%d.%d" % sys.version_info[:2])')
where_main() { python3 -c 'import os, biped_adrc; print(os.path.realpath(biped_adrc.__file__))' 2>/dev/null || echo "not importable"; }
main_before=$(where_main)

# runs_as PY X.Y: PY starts and is CPython X.Y
runs_as() { [ "$("$1" -c 'import sys, platform; print("%d.%d" % sys.version_info[:2], platform.python_implementation())' 2>/dev/null)" = "$2 CPython" ]; }

find_python() {   # find_python X.Y -> path of an interpreter, or nothing
    local minor=$1 root="" v py
    if command -v pyenv >/dev/null 2>&1; then root=$(pyenv root 2>/dev/null); fi
    [ -n "$root" ] || root=${PYENV_ROOT:-$HOME/.pyenv}
    if [ -d "$root/versions" ]; then
        for v in $(ls "$root/versions" 2>/dev/null | grep -E "^${minor//./\\.}\.[0-9]+$" | sort -rV); do
            py="$root/versions/$v/bin/python"
            if runs_as "$py" "$minor"; then echo "$py"; return; fi
        done
    fi
    while read -r py; do
        if [ -n "$py" ] && runs_as "$py" "$minor"; then echo "$py"; return; fi
    done < <(type -ap "python$minor" 2>/dev/null)
}

in_ci() { [ "${CI:-}" = "true" ] || [ "${CI:-}" = "1" ]; }

# One version: set up its venv, run the fast tests; prints its lines, writes its summary line to
# $CACHE/summary-X.Y and returns non-zero when it failed.
run_version() {
    local minor=$1 py t0 venv log interp want have setup_ok t_install t1 rc t_tests why
    shift                                  # the rest: pytest's arguments
    py=$(find_python "$minor")
    if [ -z "$py" ]; then
        echo "python $minor: not on this machine, skipped"
        echo "python $minor: absent" > "$CACHE/summary-$minor"
        return 0
    fi
    t0=$SECONDS
    venv="$CACHE/venv-$minor"
    log="$CACHE/venv-$minor.install.log"
    interp="$(readlink -f "$py") $("$py" -c 'import sys; print(sys.version.split()[0])')"
    want="$interp
$ROOT
$(sha256sum pyproject.toml | cut -d' ' -f1) [$EXTRAS]"
    have=$(cat "$venv/.biped-adrc-stamp" 2>/dev/null || true)
    setup_ok=1
    if [ "$have" != "$want" ] || ! "$venv/bin/python" -c 'import os, sys, biped_adrc
sys.exit(not os.path.realpath(biped_adrc.__file__).startswith(sys.argv[1] + "/framework/"))' "$ROOT" 2>/dev/null; then
        echo "python $minor: installing into $venv ($py)"
        if [ "${have%%$'\n'*}" != "$interp" ]; then rm -rf "$venv"; fi   # another interpreter: new venv
        rm -f "$venv/.biped-adrc-stamp"
        if timeout "$INSTALL_TIMEOUT" bash -c '
                set -e
                [ -x "$1/bin/python" ] || "$2" -m venv "$1"
                # A current pip first: the one a venv of 3.10 starts with (23.0) backtracks for
                # more than 15 min over this dependency set; pip 26 resolves it in under a minute.
                "$1/bin/python" -m pip install --quiet --disable-pip-version-check --upgrade pip
                "$1/bin/python" -m pip install --quiet --disable-pip-version-check -e ".[$3]"
            ' _ "$venv" "$py" "$EXTRAS" >"$log" 2>&1; then
            printf '%s\n' "$want" > "$venv/.biped-adrc-stamp"
        else
            setup_ok=0
            grep -v "^WARNING: Location" "$log" | tail -n 25 | sed "s/^/  [$minor install] /"
        fi
    fi
    t_install=$((SECONDS - t0))
    if [ "$setup_ok" = 0 ]; then
        if in_ci; then
            echo "python $minor: FAILED to install (${t_install}s; log $log)"
            echo "python $minor: install FAILED, ${t_install}s" > "$CACHE/summary-$minor"
            return 1
        fi
        echo "python $minor: could not install (${t_install}s; log $log); not CI, so not a failure"
        echo "python $minor: install failed (not CI), ${t_install}s" > "$CACHE/summary-$minor"
        return 0
    fi
    echo "python $minor: fast tests on $("$venv/bin/python" -c 'import sys; print(sys.version.split()[0])')"
    t1=$SECONDS
    # The venv's bin first on PATH: the tests' `cli` fixture runs the `biped-adrc` console script.
    PATH="$venv/bin:$PATH" VIRTUAL_ENV="$venv" \
        "$venv/bin/python" -m pytest -q -p no:cacheprovider "${fast_files[@]}" "$@"
    rc=$?
    t_tests=$((SECONDS - t1))
    if [ "$rc" = 0 ]; then
        echo "python $minor: passed, tests ${t_tests}s, install ${t_install}s" > "$CACHE/summary-$minor"
        return 0
    fi
    echo "python $minor: tests FAILED (pytest exit $rc), tests ${t_tests}s, install ${t_install}s" > "$CACHE/summary-$minor"
    return 1
}

# The versions run side by side, as many at once as the machine has cores (their installs wait
# on the network and their tests are single processes); each one's lines are printed whole
# when it ends.
mkdir -p "$CACHE"
JOBS=$(nproc 2>/dev/null || echo 1)
status=0
others=()
for minor in $VERSIONS; do
    [ "$minor" = "$main_minor" ] || others+=("$minor")
done
declare -A pid_of=()
finish() {   # finish X.Y: wait for that version and print its lines (its summary says how it ended)
    wait "${pid_of[$1]}" 2>/dev/null
    cat "$CACHE/run-$1.log"
    unset "pid_of[$1]"
}
for minor in "${others[@]}"; do
    while [ ${#pid_of[@]} -ge "$JOBS" ]; do
        wait -n 2>/dev/null || true
        for running in "${!pid_of[@]}"; do
            kill -0 "${pid_of[$running]}" 2>/dev/null || finish "$running"
        done
    done
    rm -f "$CACHE/summary-$minor"
    echo "python $minor: started"
    run_version "$minor" "$@" > "$CACHE/run-$minor.log" 2>&1 &
    pid_of[$minor]=$!
done
for running in "${!pid_of[@]}"; do finish "$running"; done
summary=()
for minor in "${others[@]}"; do
    line=$(cat "$CACHE/summary-$minor" 2>/dev/null || echo "python $minor: FAILED, no result")
    case "$line" in *FAILED*) status=1 ;; esac
    summary+=("$line")
done

main_after=$(where_main)
if [ "$main_after" != "$main_before" ]; then
    echo "the main python3's biped_adrc moved: $main_before -> $main_after"
    status=1
fi
echo "other Pythons (main python3 is $main_minor, full suite):"
if [ ${#summary[@]} -eq 0 ]; then echo "  none tried"; fi
for line in "${summary[@]}"; do echo "  $line"; done
exit $status
