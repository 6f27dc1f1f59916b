#!/usr/bin/env bash
# Set up shade on a fresh Debian machine and run it. Two verbs:
#   ./bootstrap.sh render [shade render options...]   render the default scene (or what you pass) to render.png
#   ./bootstrap.sh test   [pytest options...]          lint, then run the whole test suite
# It creates .venv (Python ≥ 3.11), installs the package and its dependencies into it, and makes sure a
# Vulkan adapter exists: as root it installs Mesa's software driver (mesa-vulkan-drivers) when none is
# found; otherwise it says what to install. The test verb also installs Xvfb for the window tests and
# Chromium for the web page's browser test.
set -euo pipefail
cd "$(dirname "$0")"

say() { printf 'bootstrap: %s\n' "$*" >&2; }
die() { say "error: $*"; exit 1; }
is_root() { [ "$(id -u)" = 0 ]; }
APT_UPDATED=0
apt_install() {
    is_root || die "missing system packages: $*; install them with: sudo apt-get install $*"
    command -v apt-get >/dev/null || die "missing system packages: $* (and no apt-get here to install them)"
    if [ "$APT_UPDATED" = 0 ]; then
        say "apt-get update"
        DEBIAN_FRONTEND=noninteractive apt-get update -qq >/dev/null
        APT_UPDATED=1
    fi
    say "apt-get install $*"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}

find_python() {
    for py in python3.13 python3.12 python3.11 python3; do
        if "$py" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
            echo "$py"; return 0
        fi
    done
    return 1
}

ensure_venv() {
    local py
    py=$(find_python) || { apt_install python3 python3-venv; py=$(find_python) || die "need Python ≥ 3.11"; }
    if [ ! -x .venv/bin/python ]; then
        say "creating .venv with $py"
        if ! "$py" -m venv .venv 2>/dev/null; then
            rm -rf .venv
            apt_install python3-venv   # Debian ships venv without ensurepip
            "$py" -m venv .venv
        fi
    fi
    # Reinstall only when the dependency list changed since the last install.
    local stamp=.venv/.shade-installed want
    want=$(sha256sum pyproject.toml | cut -d' ' -f1)
    if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
        say "installing shade and its dependencies into .venv"
        .venv/bin/python -m pip install -q --disable-pip-version-check --upgrade pip
        .venv/bin/python -m pip install -q --disable-pip-version-check -e '.[dev]'
        echo "$want" >"$stamp"
    fi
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

verb=${1:-}
[ $# -gt 0 ] && shift
case "$verb" in
    render)
        ensure_venv
        ensure_vulkan
        exec .venv/bin/shade render "$@"
        ;;
    test)
        ensure_venv
        ensure_vulkan
        ensure_xvfb
        ensure_chromium
        .venv/bin/ruff check .
        .venv/bin/ruff format --check .
        exec .venv/bin/python -m pytest "$@"
        ;;
    *)
        sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'
        [ -z "$verb" ] || die "unknown verb '$verb'"
        exit 2
        ;;
esac
