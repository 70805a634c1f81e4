#!/usr/bin/env bash
# Make sure the system libraries for headless MuJoCo rendering (EGL + Mesa) are present,
# plus any extra Debian packages named as arguments (e.g. `chromium` for the browser tests).
# Installs them with apt-get when running as root on Debian/Ubuntu; otherwise says what to install.
set -euo pipefail
pkgs=(libegl1 libgl1-mesa-dri libegl-mesa0 "$@")
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ! command -v dpkg-query >/dev/null 2>&1; then
  # Not Debian: just check the library loads.
  if [ $# -gt 0 ] && ! command -v "$1" >/dev/null 2>&1; then
    echo "The tests need: $*; install it with your package manager." >&2
    exit 1
  fi
  if ! ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1'; then
    echo "Headless rendering needs EGL and Mesa (libEGL.so.1, Mesa DRI drivers); install them with your package manager." >&2
    exit 1
  fi
  exit 0
fi
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "Installing system packages: ${missing[*]}"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
else
  echo "Missing system packages: ${missing[*]} (headless MuJoCo rendering, browser tests)" >&2
  echo "Install them with: sudo apt-get install ${missing[*]}" >&2
  exit 1
fi
