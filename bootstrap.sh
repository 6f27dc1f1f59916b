#!/usr/bin/env bash
# Set up shade on a fresh Debian machine and run it. Two verbs:
#   ./bootstrap.sh render [shade render options...]   render the default scene (or what you pass) to render.png
#   ./bootstrap.sh test   [pytest options...]          lint, then run the whole test suite
# It creates .venv (Python ≥ 3.11), installs the package into it (render: what rendering needs; test: also
# the dev tools and the batch extra), and makes sure a Vulkan adapter exists: as root it installs Mesa's
# software driver (mesa-vulkan-drivers) when none is found; otherwise it says what to install. The test
# verb also installs Xvfb for the window tests and Chromium for the web page's browser test. When another
# apt or dpkg holds the package lock, it says so and waits (up to SHADE_APT_WAIT seconds, default 600).
set -euo pipefail
cd "$(dirname "$0")"

say() { printf 'bootstrap: %s\n' "$*" >&2; }
die() { say "error: $*"; exit 1; }
is_root() { [ "$(id -u)" = 0 ]; }
APT_UPDATED=0
APT_WAIT=${SHADE_APT_WAIT:-600}
# The locks apt and dpkg take (fcntl locks: a probe with the same kind of lock sees them).
read -r -a APT_LOCKS <<<"${SHADE_APT_LOCKS:-/var/lib/dpkg/lock-frontend /var/lib/dpkg/lock /var/lib/apt/lists/lock /var/cache/apt/archives/lock}"

# Succeeds when every apt/dpkg lock is free now. Python's fcntl.lockf is the lock apt itself takes; without
# a Python (a bare machine about to get one) apt's own DPkg::Lock::Timeout below still waits.
locks_free() {
    command -v python3 >/dev/null || return 0
    python3 - "${APT_LOCKS[@]}" <<'PY'
import fcntl, os, sys
for path in sys.argv[1:]:
    if not os.path.exists(path):
        continue
    with open(path, "a") as f:
        try:
            fcntl.lockf(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            sys.exit(1)
PY
}

wait_for_apt() {
    locks_free && return 0
    say "another apt or dpkg is running (the package lock is held); waiting up to ${APT_WAIT}s for it"
    local waited=0
    while ! locks_free; do
        [ "$waited" -ge "$APT_WAIT" ] && die "the package lock is still held after ${APT_WAIT}s by another \
apt or dpkg; let it finish (or set SHADE_APT_WAIT) and run this again"
        sleep 2
        waited=$((waited + 2))
    done
    say "the package lock is free after ${waited}s"
}

apt_get() {
    wait_for_apt
    local log
    log=$(mktemp)
    if ! DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout="$APT_WAIT" -qq "$@" >"$log" 2>&1; then
        if grep -q "Could not get lock\|Unable to acquire the dpkg frontend lock\|Unable to lock" "$log"; then
            rm -f "$log"
            die "apt-get $1: another apt or dpkg holds the package lock; let it finish and run this again"
        fi
        cat "$log" >&2
        rm -f "$log"
        die "apt-get $* failed (its output is above)"
    fi
    rm -f "$log"
}

apt_install() {
    is_root || die "missing system packages: $*; install them with: sudo apt-get install $*"
    command -v apt-get >/dev/null || die "missing system packages: $* (and no apt-get here to install them)"
    if [ "$APT_UPDATED" = 0 ]; then
        say "apt-get update"
        apt_get update
        APT_UPDATED=1
    fi
    say "apt-get install $*"
    apt_get install -y --no-install-recommends "$@"
}

find_python() {
    for py in python3.13 python3.12 python3.11 python3; do
        if "$py" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
            echo "$py"; return 0
        fi
    done
    return 1
}

# ensure_venv EXTRAS: .venv with shade installed (editable) with those extras ("" for what rendering
# needs). Reinstalls only when pyproject.toml changed since, or when the extras asked for are not all in.
ensure_venv() {
    local extras=$1 py
    py=$(find_python) || { apt_install python3 python3-venv; py=$(find_python) || die "need Python ≥ 3.11"; }
    if [ ! -x .venv/bin/python ]; then
        say "creating .venv with $py"
        if ! "$py" -m venv .venv 2>/dev/null; then
            rm -rf .venv
            apt_install python3-venv   # Debian ships venv without ensurepip
            "$py" -m venv .venv
        fi
    fi
    # The stamp holds the hash of pyproject.toml and the extras installed with it.
    local stamp=.venv/.shade-installed hash have_hash="" have_extras=""
    hash=$(sha256sum pyproject.toml | cut -d' ' -f1)
    if [ -f "$stamp" ]; then read -r have_hash have_extras <"$stamp" || true; fi
    if [ "$have_hash" = "$hash" ] && [ -z "$extras" ]; then
        return 0  # anything installed for this pyproject.toml renders
    fi
    if [ "$have_hash" = "$hash" ] && [ "$have_extras" = "$extras" ]; then
        return 0
    fi
    local spec=.
    [ -n "$extras" ] && spec=".[$extras]"
    say "installing shade${extras:+ with $extras} into .venv (pip install -e '$spec')"
    .venv/bin/python -m pip install -q --disable-pip-version-check --upgrade pip
    .venv/bin/python -m pip install -q --disable-pip-version-check -e "$spec"
    echo "$hash $extras" >"$stamp"
}

ensure_vulkan() {
    if ! .venv/bin/python -c 'from renderer.gpu.device import get_device; get_device()' 2>/dev/null; then
        say "no Vulkan adapter found"
        apt_install mesa-vulkan-drivers libvulkan1
        .venv/bin/python -c 'from renderer.gpu.device import get_device; get_device()' \
            || die "still no Vulkan adapter after installing mesa-vulkan-drivers"
    fi
}

ensure_xvfb() {
    command -v Xvfb >/dev/null || apt_install xvfb
}

# The web page's browser test drives Debian's Chromium (WebGPU on SwiftShader) through Playwright; it
# is skipped, saying why, where Chromium cannot be installed.
ensure_chromium() {
    [ -x /usr/bin/chromium ] && return 0
    if is_root && command -v apt-get >/dev/null; then
        apt_install chromium
    else
        say "no /usr/bin/chromium: the browser tests will be skipped (sudo apt-get install chromium)"
    fi
}

# Sourced (the tests do, to call one function): define the functions only.
[[ "${BASH_SOURCE[0]}" != "$0" ]] && return 0

verb=${1:-}
[ $# -gt 0 ] && shift
case "$verb" in
    render)
        ensure_venv ""
        ensure_vulkan
        exec .venv/bin/shade render "$@"
        ;;
    test)
        ensure_venv dev,batch
        ensure_vulkan
        ensure_xvfb
        ensure_chromium
        .venv/bin/ruff check .
        .venv/bin/ruff format --check .
        exec .venv/bin/python -m pytest "$@"
        ;;
    *)
        sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'
        [ -z "$verb" ] || die "unknown verb '$verb'"
        exit 2
        ;;
esac
